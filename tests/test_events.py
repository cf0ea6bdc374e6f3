"""Monitoring events: every event of the example runs validates against the shipped schema."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import jsonschema
import pytest
from runtime_support.specs import scripted_states, single_state, spec_text

import smdl
from smdl.resources import data_dir
from smdl.runtime import Machine, event_json

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "examples" / "demo"
FIELDS = {"event", "run_id", "stamp", "sm_id", "state", "outcome", "target", "result", "duration_s",
          "transitions", "initial", "message"}
# Beyond the list: the error's traceback text and the blackboard at the end.
EXTRA = {"traceback", "userdata"}


@pytest.fixture(scope="module")
def validator():
    schema = json.loads((data_dir("schemas") / "smdl-events.schema.json").read_text(encoding="utf-8"))
    jsonschema.Draft7Validator.check_schema(schema)
    return jsonschema.Draft7Validator(schema)


def check_all(validator, events):
    assert events, "a run always emits events"
    run_ids = {e["run_id"] for e in events}
    assert len(run_ids) == 1
    for event in events:
        as_written = json.loads(event_json(event))
        errors = sorted(validator.iter_errors(as_written), key=str)
        assert not errors, (event, [e.message for e in errors])
        assert set(event) <= FIELDS | EXTRA
    assert events[0]["event"] == "started" and events[-1]["event"] == "finished"
    stamps = [e["stamp"] for e in events]
    assert stamps == sorted(stamps)


def collect(machine, **kwargs):
    events = []
    machine.run(on_event=events.append, **kwargs)
    return events


@pytest.mark.parametrize("path", sorted(DEMO.glob("*.toml")), ids=lambda p: p.stem)
def test_demo_events_validate(validator, path, monkeypatch):
    monkeypatch.syspath_prepend(str(DEMO))
    spec = smdl.load(path).spec
    events = collect(Machine(spec, arguments={name: {"duration_s": 0} for name in spec.descriptions}))
    check_all(validator, events)
    started = events[0]
    assert started["initial"] == "GO_TO_TABLE"
    assert {"source": "PICK", "target": "SCAN_TABLE", "name": "find_objects_before_picking"} in started["transitions"]
    exited = [e for e in events if e["event"] == "state_exited"]
    assert all(e["duration_s"] >= 0 and e["target"] for e in exited)


@pytest.mark.parametrize("path", [ROOT / "examples" / "pick_and_place.toml", ROOT / "examples" / "dock_and_enter_elevator.toml"],
                         ids=lambda p: p.stem)
def test_poster_examples_events_validate(validator, path):
    machine = smdl.load(path)
    check_all(validator, collect(machine))  # the robot modules are absent: started, error, finished
    check_all(validator, collect(Machine(machine.spec, states=scripted_states(machine.spec, {}))))


@pytest.mark.parametrize("class_name", ["Raises", "UnknownOutcome", "NonString", "ReturnsNone", "ConstructorRaises",
                                        "StoresUnserialisable", "Missing"])
def test_fault_events_validate(validator, class_name):
    check_all(validator, collect(smdl.loads(single_state(class_name))))


def test_preempted_events_validate(validator):
    text = spec_text("p", [("A", "runtime_support.faults", "SleepsUntilPreempted", {"done": "DONE"}, {})], ["DONE"])
    machine = smdl.loads(text)
    events = []
    thread = threading.Thread(target=lambda: machine.run(on_event=events.append))
    thread.start()
    while len(events) < 2:
        time.sleep(0.01)
    machine.request_preempt()
    thread.join(5)
    check_all(validator, events)
    assert events[-1]["result"] == "PREEMPTED"


def test_schema_rejects_a_wrong_event(validator):
    good = {"event": "state_entered", "run_id": "r", "stamp": 1.0, "sm_id": "m", "state": "A"}
    assert validator.is_valid(good)
    assert not validator.is_valid({**good, "event": "state_entred"})
    assert not validator.is_valid({**good, "extra": 1})
    assert not validator.is_valid({k: v for k, v in good.items() if k != "run_id"})
