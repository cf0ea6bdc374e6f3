"""Monitoring events: every event of the example runs validates against the shipped schema."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import jsonschema
import pytest
from runtime_support.specs import scripted_states, single_state, spec_text

import smdl
from smdl.resources import data_dir
from smdl.runtime import Machine, event_json

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "examples" / "demo"
FIELDS = {"event", "seq", "run_id", "stamp", "sm_id", "state", "outcome", "target", "result", "duration_s",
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
    assert [e["seq"] for e in events] == list(range(len(events)))
    bookends = [e for e in events if "run_id" in e]
    assert [e["event"] for e in bookends] == ["started", "finished"]
    assert len({e["run_id"] for e in bookends}) == 1 and len({e["sm_id"] for e in bookends}) == 1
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
    steps = [e for e in events if e["event"] == "transition"]
    assert steps and all(e["duration_s"] >= 0 and e["target"] for e in steps)
    # One event per step: the states entered are the initial one and every target that is a state.
    entered = [started["initial"]] + [e["target"] for e in steps if e["target"] in spec.descriptions]
    result_trace = [e["state"] for e in steps]
    assert entered == result_trace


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
    from runtime_support.faults import SleepsUntilPreempted

    sleeper = SleepsUntilPreempted()
    machine = Machine(smdl.loads(text).spec, states={"A": sleeper})
    events = []
    thread = threading.Thread(target=lambda: machine.run(on_event=events.append))
    thread.start()
    assert sleeper.started.wait(5)
    machine.request_preempt()
    thread.join(5)
    check_all(validator, events)
    assert events[-1]["result"] == "PREEMPTED"


def test_schema_rejects_a_wrong_event(validator):
    good = {"event": "transition", "seq": 3, "stamp": 1.0, "state": "A", "outcome": "done", "target": "B",
            "duration_s": 0.5}
    assert validator.is_valid(good)
    assert not validator.is_valid({**good, "event": "transitoin"})
    assert not validator.is_valid({**good, "extra": 1})
    assert not validator.is_valid({**good, "seq": -1})
    assert not validator.is_valid({**good, "run_id": "r"})  # only started and finished carry the run id
    assert not validator.is_valid({k: v for k, v in good.items() if k != "seq"})
    started = {"event": "started", "seq": 0, "stamp": 1.0, "run_id": "r", "sm_id": "m", "initial": "A",
               "transitions": []}
    assert validator.is_valid(started)
    assert not validator.is_valid({k: v for k, v in started.items() if k != "run_id"})


def test_a_watched_step_is_one_event_with_state_outcome_target_and_duration():
    text = spec_text("two", [("A", "runtime_support.faults", "Returns", {"done": "B"}, {}),
                             ("B", "runtime_support.faults", "Returns", {"done": "DONE"}, {})], ["DONE"])
    events = collect(smdl.loads(text))
    assert [e["event"] for e in events] == ["started", "transition", "transition", "finished"]
    first = events[1]
    assert list(first) == ["event", "seq", "stamp", "state", "outcome", "target", "duration_s"]
    assert (first["seq"], first["state"], first["outcome"], first["target"]) == (1, "A", "done", "B")
    assert events[2]["stamp"] - events[2]["duration_s"] == pytest.approx(first["stamp"])
    assert events[1] is not events[2]  # every event is a fresh dict a callback may keep


def test_transition_events_are_fresh_dicts_on_every_run():
    text = single_state("Returns")
    machine = smdl.loads(text)
    first, second = collect(machine), collect(machine)
    assert first[1] is not second[1] and first[1]["seq"] == second[1]["seq"] == 1
    first[1]["state"] = "tampered"
    assert collect(machine)[1]["state"] == "ONLY"
