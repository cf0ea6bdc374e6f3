"""Running concurrences: branches in threads, the outcome map in document order, preemption on
decision, run-level preemption at every depth, errors that end the run after the others joined.

Concurrency is made deterministic by fakes that wait on events set by other fakes or by
preemption (never by sleeping); every wait has a timeout, so a bug fails instead of hanging.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path

import jsonschema
import pytest

from smdl.cli.common import check
from smdl.runtime import ERROR, FINISHED, PREEMPTED, Machine
from smdl.validate.pipeline import validate_text

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "composition" / "move_while_scanning.toml"
SCHEMA = json.loads((ROOT / "schemas" / "smdl-events.schema.json").read_text(encoding="utf-8"))
WAIT = 10  # seconds: only reached when something is wrong


class Returns:
    """Returns its outcomes in order; may set events before returning."""

    def __init__(self, *outcomes, release=()):
        self.outcomes = list(outcomes)
        self.release = release

    def execute(self, userdata):
        for event in self.release:
            event.set()
        return self.outcomes.pop(0)


class Gate:
    """Blocks until released or asked to preempt; then returns ``outcome`` (or ``preempted_outcome``)."""

    def __init__(self, outcome, preempted_outcome=None, started=None):
        self.open = threading.Event()
        self.outcome = outcome
        self.preempted_outcome = preempted_outcome if preempted_outcome is not None else outcome
        self.asked = False
        self.started = started

    def execute(self, userdata):
        if self.started is not None:
            self.started.set()
        assert self.open.wait(WAIT), "never released"
        return self.preempted_outcome if self.asked else self.outcome

    def request_preempt(self):
        self.asked = True
        self.open.set()


def run(machine, **options):
    """Run in a thread with a timeout on the join: a hang fails the test."""
    found = {}
    thread = threading.Thread(target=lambda: found.update(result=machine.run(**options)), daemon=True)
    thread.start()
    thread.join(WAIT)
    assert not thread.is_alive(), "the run hangs"
    return found["result"]


def valid(events):
    for event in events:
        jsonschema.validate(event, SCHEMA)
    assert [e["seq"] for e in events] == list(range(len(events)))
    return events


def example(**states):
    spec = check(str(EXAMPLE)).result.spec
    base = {"PICK": Returns("PICKED"), "SEARCH_AT_GOAL": Returns("FAILED")}
    base.update({key.replace("__", "/"): value for key, value in states.items()})
    return Machine(spec, states=base)


def decided(events):
    [event] = [e for e in events if e["event"] == "concurrence_decided"]
    return event


def test_the_scan_finds_the_cup_first_and_the_move_is_preempted():
    move = Gate("succeeded")  # returns `succeeded` even when preempted: recorded, but decides nothing
    machine = example(MOVE_WHILE_SCANNING__MOVE=move, MOVE_WHILE_SCANNING__SCAN__LOOK=Returns("succeeded"),
                      MOVE_WHILE_SCANNING__SCAN__DETECT=Returns("found"))
    events = []
    result = run(machine, on_event=events.append)
    assert (result.result, result.outcome, result.trace) == (FINISHED, "DONE", ["MOVE_WHILE_SCANNING", "PICK"])
    assert move.asked
    decision = decided(valid(events))
    assert (decision["outcome"], decision["entry"], decision["preempted"]) == ("found", "found", ["MOVE"])
    assert decision["branch_outcomes"] == {"MOVE": "succeeded", "SCAN": "OBJECT_FOUND"}
    assert decision["path"] == ["MOVE_WHILE_SCANNING"] and decision["machine"] == "fetch_cup_on_the_way"
    entered = [(e["path"], e["kind"], e["machine"]) for e in events if e["event"] == "state_entered"]
    assert entered == [(["MOVE_WHILE_SCANNING"], "concurrence", "fetch_cup_on_the_way"),
                       (["MOVE_WHILE_SCANNING", "SCAN"], "machine", "fetch_cup_on_the_way")]
    # the concurrence's events are bracketed, and its own transition follows
    kinds = [e["event"] for e in events]
    assert kinds.index("concurrence_decided") < kinds.index("state_exited", kinds.index("concurrence_decided"))
    assert ("MOVE_WHILE_SCANNING", "SCAN", "DETECT") in result.path_trace


def test_the_move_arrives_first_and_the_scan_is_preempted_inside_its_machine():
    look = Gate("succeeded")
    detect = Returns()
    machine = example(MOVE_WHILE_SCANNING__MOVE=Returns("succeeded"), MOVE_WHILE_SCANNING__SCAN__LOOK=look,
                      MOVE_WHILE_SCANNING__SCAN__DETECT=detect)
    events = []
    result = run(machine, on_event=events.append)
    assert (result.outcome, result.trace) == ("FAILED", ["MOVE_WHILE_SCANNING", "SEARCH_AT_GOAL"])
    assert look.asked
    decision = decided(valid(events))
    assert (decision["entry"], decision["preempted"]) == ("arrived", ["SCAN"])
    assert decision["branch_outcomes"] == {"MOVE": "succeeded", "SCAN": None}
    exited = [e for e in events if e["event"] == "state_exited" and e["state"] == "SCAN"]
    assert [(e["outcome"], e["result"]) for e in exited] == [(None, PREEMPTED)]


def test_no_entry_satisfied_gives_the_default_outcome():
    machine = example(MOVE_WHILE_SCANNING__MOVE=Returns("preempted"),
                      MOVE_WHILE_SCANNING__SCAN__LOOK=Returns("failed"), MOVE_WHILE_SCANNING__SCAN__DETECT=Returns())
    events = []
    result = run(machine, on_event=events.append)
    assert result.outcome == "FAILED"  # `failed` (the default) leads to FAILED
    decision = decided(valid(events))
    assert (decision["outcome"], decision["entry"], decision["preempted"]) == ("failed", None, [])
    assert decision["branch_outcomes"] == {"MOVE": "preempted", "SCAN": "FAILED"}


TWO = """
sm_id = "two"
states = ["BOTH"]
outcomes = ["A_FIRST", "B_FIRST", "NEITHER"]

[state_descriptions.BOTH]
initial_state = true
transitions = {{ first = "A_FIRST", second = "B_FIRST", none = "NEITHER" }}

[state_descriptions.BOTH.concurrence]
default_outcome = "none"
preempt = "{preempt}"

[state_descriptions.BOTH.concurrence.branches.A]
state_module_name = "nowhere"
state_class_name = "A"

[state_descriptions.BOTH.concurrence.branches.B]
state_module_name = "nowhere"
state_class_name = "B"

[state_descriptions.BOTH.concurrence.outcome_map]
first = {{ A = "x" }}
second = {{ B = "y" }}
"""


def two(preempt, a, b):
    result = validate_text(TWO.format(preempt=preempt), "two.toml")
    assert not result.errors, result.diagnostics
    return Machine(result.spec, states={"BOTH/A": a, ("BOTH", "B"): b})


def test_never_waits_for_every_branch_and_takes_the_first_entry_in_document_order():
    a = Gate("x")
    b = Returns("y", release=[a.open])  # B ends first and only then lets A end
    events = []
    result = run(two("never", a, b), on_event=events.append)
    assert result.outcome == "A_FIRST" and not a.asked
    assert decided(valid(events))["preempted"] == []


def test_on_decision_takes_the_first_termination_that_satisfies_an_entry():
    a = Gate("x", preempted_outcome="x")  # when preempted A still says `x`: the decision stands
    b = Returns("y")
    events = []
    result = run(two("on_decision", a, b), on_event=events.append)
    assert result.outcome == "B_FIRST" and a.asked
    decision = decided(valid(events))
    assert (decision["entry"], decision["preempted"], decision["branch_outcomes"]) == ("second", ["A"],
                                                                                       {"A": "x", "B": "y"})


@pytest.mark.parametrize("preempt", ["never", "on_decision"])
def test_a_branch_that_raises_ends_the_run_error_after_the_other_was_preempted_and_joined(preempt):
    class Raises:
        def execute(self, userdata):
            raise RuntimeError("arm fault")

    a = Gate("x")
    events = []
    result = run(two(preempt, a, Raises()), on_event=events.append)
    assert result.result == ERROR and "state `BOTH/B` raised RuntimeError: arm fault" in result.message
    assert a.asked  # preempted, and the run returned: joined
    valid(events)
    errors = [e for e in events if e["event"] == "error"]
    assert [e["path"] for e in errors] == [["BOTH", "B"]]
    assert not [e for e in events if e["event"] == "concurrence_decided"]
    exited = [e for e in events if e["event"] == "state_exited"]
    assert [(e["state"], e["result"]) for e in exited] == [("BOTH", ERROR)]


def test_a_branch_returning_a_non_string_is_an_error():
    result = run(two("on_decision", Gate("x"), Returns(42)))
    assert result.result == ERROR and "`BOTH/B` returned 42 (int) instead of an outcome name" in result.message


def test_run_level_preemption_reaches_every_running_leaf_and_ends_preempted():
    started = [threading.Event(), threading.Event()]
    move = Gate("succeeded", started=started[0])
    look = Gate("succeeded", started=started[1])
    machine = example(MOVE_WHILE_SCANNING__MOVE=move, MOVE_WHILE_SCANNING__SCAN__LOOK=look,
                      MOVE_WHILE_SCANNING__SCAN__DETECT=Returns("found"))
    found = {}
    events = []
    thread = threading.Thread(target=lambda: found.update(r=machine.run(on_event=events.append)), daemon=True)
    thread.start()
    assert all(event.wait(WAIT) for event in started)
    machine.request_preempt()
    thread.join(WAIT)
    assert not thread.is_alive()
    result = found["r"]
    assert (result.result, result.message) == (PREEMPTED, "preempted in state `MOVE_WHILE_SCANNING`")
    assert move.asked and look.asked
    assert ("MOVE_WHILE_SCANNING", "SCAN", "DETECT") not in result.path_trace  # stopped at the next state
    valid(events)
    assert not [e for e in events if e["event"] == "concurrence_decided"]  # the map is not consulted
    assert events[-1]["result"] == PREEMPTED


def test_branches_share_one_blackboard():
    class Writes:
        def __init__(self, key, outcome):
            self.key, self.outcome = key, outcome

        def execute(self, userdata):
            userdata[self.key] = True
            return self.outcome

    result = run(two("never", Writes("a", "x"), Writes("b", "y")), userdata={"given": 1})
    assert result.userdata.as_dict() == {"given": 1, "a": True, "b": True}


def test_re_entering_a_concurrence_reuses_its_branch_objects_and_eager_builds_them(tmp_path, monkeypatch):
    (tmp_path / "conc_fakes.py").write_text(
        "BUILT = []\n"
        "class Step:\n"
        "    def __init__(self, name, outcomes):\n"
        "        BUILT.append(name)\n"
        "        self.outcomes = list(outcomes)\n"
        "    def execute(self, userdata):\n"
        "        return self.outcomes.pop(0)\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    text = TWO.format(preempt="never").replace('"nowhere"', '"conc_fakes"').replace('"A"', '"Step"')
    text = text.replace('state_class_name = "B"', 'state_class_name = "Step"')
    text = text.replace('none = "NEITHER"', 'none = "BOTH"')
    text += ('\n[state_descriptions.BOTH.concurrence.branches.A.arguments]\noutcomes = ["z", "x"]\n'
             '[state_descriptions.BOTH.concurrence.branches.B.arguments]\noutcomes = ["z", "z"]\n')
    spec = validate_text(text, str(tmp_path / "two.toml")).spec
    import importlib
    import sys

    sys.modules.pop("conc_fakes", None)
    fakes = importlib.import_module("conc_fakes")
    try:
        for construct in ("lazy", "eager"):
            fakes.BUILT.clear()
            result = run(Machine(spec, construct=construct))
            assert (result.outcome, result.trace) == ("A_FIRST", ["BOTH", "BOTH"])
            assert sorted(fakes.BUILT) == ["A", "B"]  # built once, reused on re-entry
    finally:
        sys.modules.pop("conc_fakes", None)


def test_a_state_raising_inside_a_machine_branch_ends_the_run_error_after_the_move_was_preempted():
    class Raises:
        def execute(self, userdata):
            raise KeyError("camera")

    move = Gate("succeeded")
    machine = example(MOVE_WHILE_SCANNING__MOVE=move, MOVE_WHILE_SCANNING__SCAN__LOOK=Raises(),
                      MOVE_WHILE_SCANNING__SCAN__DETECT=Returns())
    events = []
    result = run(machine, on_event=events.append)
    assert result.result == ERROR and "state `MOVE_WHILE_SCANNING/SCAN/LOOK` raised KeyError" in result.message
    assert move.asked
    errors = [e for e in valid(events) if e["event"] == "error"]
    assert [(e["path"], e["machine"]) for e in errors] == [(["MOVE_WHILE_SCANNING", "SCAN", "LOOK"], "scan_for_object")]


DEEP = """
sm_id = "deep"
states = ["OUTER"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.OUTER]
initial_state = true
machine = "#middle"
transitions = { OK = "DONE", BAD = "FAILED" }

[machines.middle]
states = ["BOTH"]
outcomes = ["OK", "BAD"]

[machines.middle.state_descriptions.BOTH]
initial_state = true
transitions = { ok = "OK", bad = "BAD" }

[machines.middle.state_descriptions.BOTH.concurrence]
default_outcome = "bad"

[machines.middle.state_descriptions.BOTH.concurrence.branches.A]
state_module_name = "nowhere"
state_class_name = "A"

[machines.middle.state_descriptions.BOTH.concurrence.branches.B]
machine = "#inner"

[machines.middle.state_descriptions.BOTH.concurrence.outcome_map]
ok = { A = "x", B = "DONE_INNER" }

[machines.inner]
states = ["LEAF"]
outcomes = ["DONE_INNER"]

[machines.inner.state_descriptions.LEAF]
state_module_name = "nowhere"
state_class_name = "Leaf"
initial_state = true
transitions = { go = "DONE_INNER" }
"""


def deep(**states):
    result = validate_text(DEEP, "deep.toml")
    assert not result.errors, result.diagnostics
    return Machine(result.spec, states={key.replace("__", "/"): value for key, value in states.items()})


def test_a_concurrence_inside_a_nested_machine_decides_by_its_map():
    events = []
    result = run(deep(OUTER__BOTH__A=Returns("x"), OUTER__BOTH__B__LEAF=Returns("go")), on_event=events.append)
    assert result.outcome == "DONE"
    valid(events)
    leaf = [e for e in events if e["event"] == "transition" and e["state"] == "LEAF"]
    assert [(e["path"], e["machine"]) for e in leaf] == [(["OUTER", "BOTH", "B", "LEAF"], "inner")]
    assert decided(events)["path"] == ["OUTER", "BOTH"] and decided(events)["machine"] == "middle"
    assert ("OUTER", "BOTH", "B", "LEAF") in result.path_trace


def test_run_level_preemption_reaches_a_leaf_three_machines_down():
    started = [threading.Event(), threading.Event()]
    a, leaf = Gate("x", started=started[0]), Gate("go", started=started[1])
    machine = deep(OUTER__BOTH__A=a, OUTER__BOTH__B__LEAF=leaf)
    found = {}
    thread = threading.Thread(target=lambda: found.update(r=machine.run()), daemon=True)
    thread.start()
    assert all(event.wait(WAIT) for event in started)
    machine.request_preempt()
    thread.join(WAIT)
    assert not thread.is_alive()
    assert found["r"].result == PREEMPTED and a.asked and leaf.asked


def test_smdl_run_runs_a_concurrence_and_writes_valid_events(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from smdl.cli import cli

    (tmp_path / "deep_fakes.py").write_text(
        "class A:\n    def execute(self, userdata):\n        return 'x'\n"
        "class Leaf:\n    def execute(self, userdata):\n        return 'go'\n", encoding="utf-8")
    spec = tmp_path / "deep.toml"
    spec.write_text(DEEP.replace('"nowhere"', '"deep_fakes"'), encoding="utf-8")
    out = tmp_path / "events.jsonl"
    import sys

    monkeypatch.setattr(sys, "path", list(sys.path))
    sys.modules.pop("deep_fakes", None)
    done = CliRunner().invoke(cli, ["run", str(spec), "--events", str(out)], catch_exceptions=False)
    sys.modules.pop("deep_fakes", None)
    assert done.exit_code == 0, done.output
    assert "deep: FINISHED with outcome `DONE`" in done.output
    events = valid([json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()])
    assert decided(events)["entry"] == "ok"
