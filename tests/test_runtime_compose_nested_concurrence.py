"""A concurrence as a branch of a concurrence: its own threads, its own map, its outcome the branch's;
an outer decision preempts every leaf inside it, run-level preemption reaches every depth, a fault
anywhere ends the run ERROR after everything was joined; and the same machine in a generated executor.

Concurrency is made deterministic by fakes that wait for other fakes to have started, for an event
to have been written or for preemption (never by sleeping); every wait has a timeout, so a bug fails
instead of hanging.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import jsonschema
import pytest
from runtime_support.executors import build_executor, comparable
from runtime_support.trees import tree_states, unordered

import smdl
from smdl.runtime import ERROR, FAILED, FINISHED, PREEMPTED, Machine
from smdl.validate.pipeline import validate_text

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "composition" / "nested_concurrence.toml"
SCHEMA = json.loads((ROOT / "schemas" / "smdl-events.schema.json").read_text(encoding="utf-8"))
WAIT = 10  # seconds: only reached when something is wrong
HOLD = object()  # a call that blocks until the state is asked to preempt
OUTER, WATCH = "APPROACH_AND_WATCH", "APPROACH_AND_WATCH/WATCH"


class Fake:
    """A leaf whose calls are scripted: an outcome (returned once every event in ``after`` is set),
    ``(outcome, events)`` (once those are set), HOLD (blocks until preempted, then returns
    ``preempted``) or an exception to raise."""

    def __init__(self, *calls, after=()):
        self.calls = list(calls)
        self.after = after
        self.entered = threading.Event()
        self.asked = 0
        self._preempt = threading.Event()

    def execute(self, userdata):
        call = self.calls.pop(0)
        self.entered.set()
        if call is HOLD:
            assert self._preempt.wait(WAIT), "never preempted"
            self._preempt.clear()
            return "preempted"
        call, after = call if isinstance(call, tuple) else (call, self.after)
        for event in after:
            assert event.wait(WAIT), "what it waits for never happened"
        if isinstance(call, BaseException):
            raise call
        return call

    def request_preempt(self):
        self.asked += 1
        self._preempt.set()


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


def decisions(events):
    return {"/".join(e["path"]): (e["outcome"], e["entry"], e["branch_outcomes"], e["preempted"])
            for e in events if e["event"] == "concurrence_decided"}


def brackets(events, kind="concurrence"):
    return [(e["event"], "/".join(e["path"]), e.get("outcome"), e.get("result"))
            for e in events if e["event"] in ("state_entered", "state_exited") and e["kind"] == kind]


def example(**states):
    spec = smdl.load(str(EXAMPLE)).spec
    base = {"PICK": Fake("PICKED"), "BACK_OFF": Fake("failed"), "APPROACH_AND_WATCH/WATCH/SCAN/DETECT": Fake()}
    base.update({key.replace("__", "/"): value for key, value in states.items()})
    return Machine(spec, states=base)


# -- the example: guarded_approach -------------------------------------------------------------------


def test_the_inner_concurrence_decides_first_and_its_outcome_decides_the_outer_one():
    drive, obstacles = Fake(HOLD), Fake(HOLD)
    look = Fake("succeeded", after=[drive.entered, obstacles.entered])
    events = []
    result = run(example(APPROACH_AND_WATCH__DRIVE=drive, APPROACH_AND_WATCH__WATCH__OBSTACLES=obstacles,
                         APPROACH_AND_WATCH__WATCH__SCAN__LOOK=look,
                         APPROACH_AND_WATCH__WATCH__SCAN__DETECT=Fake("found")), on_event=events.append)
    assert (result.result, result.outcome, result.trace) == (FINISHED, "DONE", [OUTER, "PICK"])
    assert (drive.asked, obstacles.asked) == (1, 1)
    assert decisions(valid(events)) == {
        WATCH: ("cup_seen", "cup_seen", {"OBSTACLES": "preempted", "SCAN": "OBJECT_FOUND"}, ["OBSTACLES"]),
        OUTER: ("found", "found", {"DRIVE": "preempted", "WATCH": "cup_seen"}, ["DRIVE"]),
    }
    assert brackets(events) == [("state_entered", OUTER, None, None), ("state_entered", WATCH, None, None),
                                ("state_exited", WATCH, "cup_seen", None), ("state_exited", OUTER, "found", None)]
    inner = next(e for e in events if e["event"] == "state_entered" and e["path"] == [OUTER, "WATCH"])
    assert inner["machine"] == "guarded_approach" and inner["state"] == "WATCH"
    assert {(OUTER, "WATCH"), (OUTER, "WATCH", "SCAN", "DETECT"), (OUTER, "DRIVE")} <= set(result.path_trace)


def test_an_outer_decision_preempts_every_leaf_inside_the_inner_concurrence():
    obstacles, look = Fake(HOLD), Fake(HOLD)
    drive = Fake("succeeded", after=[obstacles.entered, look.entered])
    events = []
    result = run(example(APPROACH_AND_WATCH__DRIVE=drive, APPROACH_AND_WATCH__WATCH__OBSTACLES=obstacles,
                         APPROACH_AND_WATCH__WATCH__SCAN__LOOK=look), on_event=events.append)
    assert (result.result, result.outcome, result.trace) == (FINISHED, "DONE", [OUTER, "PICK"])
    assert (obstacles.asked, look.asked) == (1, 1)  # one machine and one leaf down, both reached
    assert decisions(valid(events)) == {OUTER: ("arrived", "arrived", {"DRIVE": "succeeded", "WATCH": None}, ["WATCH"])}
    assert ("state_exited", WATCH, None, PREEMPTED) in brackets(events)
    assert ("state_exited", f"{WATCH}/SCAN", None, PREEMPTED) in brackets(events, "machine")


def test_the_inner_default_is_an_outcome_the_outer_map_does_not_name_so_the_outer_waits():
    written = threading.Event()

    def on_event(event):
        events.append(event)
        if event["event"] == "concurrence_decided" and event["path"] == [OUTER, "WATCH"]:
            written.set()

    events = []
    drive = Fake("succeeded", after=[written])  # ends only after WATCH has decided
    result = run(example(APPROACH_AND_WATCH__DRIVE=drive, APPROACH_AND_WATCH__WATCH__OBSTACLES=Fake("clear"),
                         APPROACH_AND_WATCH__WATCH__SCAN__LOOK=Fake("failed")), on_event=on_event)
    assert result.outcome == "DONE"
    assert decisions(valid(events)) == {
        WATCH: ("nothing", None, {"OBSTACLES": "clear", "SCAN": "FAILED"}, []),
        OUTER: ("arrived", "arrived", {"DRIVE": "succeeded", "WATCH": "nothing"}, []),
    }


def test_re_entering_runs_the_inner_concurrence_again_with_the_same_objects():
    second = threading.Event()
    events = []

    def on_event(event):
        events.append(event)
        if event["event"] == "concurrence_decided" and len([e for e in events if e.get("path") == event["path"]
                                                            and e["event"] == "concurrence_decided"]) == 2:
            second.set()

    drive, look = Fake(HOLD, ("failed", [second])), Fake(HOLD, "failed")
    obstacles = Fake(("obstacle", [drive.entered, look.entered]), "clear")
    back_off = Fake("succeeded")
    result = run(example(APPROACH_AND_WATCH__DRIVE=drive, APPROACH_AND_WATCH__WATCH__OBSTACLES=obstacles,
                         APPROACH_AND_WATCH__WATCH__SCAN__LOOK=look, BACK_OFF=back_off), on_event=on_event)
    # first entry: an obstacle (SCAN, then DRIVE preempted), BACK_OFF; second: WATCH ends with its
    # default, then DRIVE fails
    assert (result.result, result.outcome, result.trace) == (FAILED, "FAILED", [OUTER, "BACK_OFF", OUTER])
    assert not (drive.calls or obstacles.calls or look.calls or back_off.calls)  # the same objects, called again
    assert (drive.asked, look.asked) == (1, 1)
    found = [(e["path"][-1], e["outcome"], e["entry"]) for e in valid(events) if e["event"] == "concurrence_decided"]
    assert found == [("WATCH", "obstacle", "obstacle"), (OUTER, "blocked", "blocked"),
                     ("WATCH", "nothing", None), (OUTER, "failed", "failed")]


@pytest.mark.parametrize("fault", [KeyError("laser"), 42])
def test_a_fault_inside_the_inner_concurrence_ends_the_run_error_after_everything_was_joined(fault):
    drive, look = Fake(HOLD), Fake(HOLD)
    obstacles = Fake(fault, after=[drive.entered, look.entered])
    events = []
    result = run(example(APPROACH_AND_WATCH__DRIVE=drive, APPROACH_AND_WATCH__WATCH__OBSTACLES=obstacles,
                         APPROACH_AND_WATCH__WATCH__SCAN__LOOK=look), on_event=events.append)
    assert result.result == ERROR and result.outcome is None
    expected = "raised KeyError: 'laser'" if isinstance(fault, KeyError) else "returned 42 (int) instead of an outcome name"
    assert f"state `{WATCH}/OBSTACLES` {expected}" in result.message
    assert (drive.asked, look.asked) == (1, 1)  # both preempted, and the run returned: joined
    errors = [e for e in valid(events) if e["event"] == "error"]
    assert [e["path"] for e in errors] == [[OUTER, "WATCH", "OBSTACLES"]]  # reported once, where it happened
    assert not decisions(events)  # no map is consulted
    assert [b for b in brackets(events) if b[0] == "state_exited"] == [("state_exited", WATCH, None, ERROR),
                                                                       ("state_exited", OUTER, None, ERROR)]
    assert events[-1]["result"] == ERROR


def test_run_level_preemption_reaches_every_leaf_at_every_depth_and_ends_preempted():
    drive, obstacles, look = Fake(HOLD), Fake(HOLD), Fake(HOLD)
    machine = example(APPROACH_AND_WATCH__DRIVE=drive, APPROACH_AND_WATCH__WATCH__OBSTACLES=obstacles,
                      APPROACH_AND_WATCH__WATCH__SCAN__LOOK=look)
    found, events = {}, []
    thread = threading.Thread(target=lambda: found.update(r=machine.run(on_event=events.append)), daemon=True)
    thread.start()
    assert all(fake.entered.wait(WAIT) for fake in (drive, obstacles, look))
    machine.request_preempt()
    thread.join(WAIT)
    assert not thread.is_alive(), "the run hangs"
    result = found["r"]
    assert (result.result, result.message) == (PREEMPTED, f"preempted in state `{OUTER}`")
    assert (drive.asked, obstacles.asked, look.asked) == (1, 1, 1)
    assert not decisions(valid(events))
    assert ("state_exited", WATCH, None, PREEMPTED) in brackets(events)
    assert (OUTER, "WATCH", "SCAN", "DETECT") not in result.path_trace
    assert events[-1]["result"] == PREEMPTED


def test_a_ready_object_replaces_the_whole_inner_concurrence_or_a_machine_branch():
    watch = Fake("cup_seen", after=[])
    result = run(example(APPROACH_AND_WATCH__DRIVE=Fake(HOLD), APPROACH_AND_WATCH__WATCH=watch))
    assert (result.result, result.outcome) == (FINISHED, "DONE")
    assert (OUTER, "WATCH", "SCAN") not in result.path_trace
    scan = Fake("OBJECT_FOUND")  # was refused as `KeyError: 'LOOK'`: the branch was still run as a machine
    result = run(example(APPROACH_AND_WATCH__DRIVE=Fake(HOLD), APPROACH_AND_WATCH__WATCH__OBSTACLES=Fake(HOLD),
                         APPROACH_AND_WATCH__WATCH__SCAN=scan))
    assert (result.result, result.outcome) == (FINISHED, "DONE") and not scan.calls


# -- deeper: a concurrence inside a machine branch, with a concurrence as one of its branches ---------


DEEP = """
sm_id = "deep"
states = ["P"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.P]
initial_state = true
transitions = { by_a = "DONE", by_m = "DONE", none = "FAILED" }

[state_descriptions.P.concurrence]
default_outcome = "none"
preempt = "on_decision"

[state_descriptions.P.concurrence.branches.A]
state_module_name = "deep_fakes"
state_class_name = "Says"
arguments = { word = "x" }

[state_descriptions.P.concurrence.branches.M]
machine = "#middle"

[state_descriptions.P.concurrence.outcome_map]
by_a = { A = "x" }
by_m = { M = "OK" }

[machines.middle]
states = ["C"]
outcomes = ["OK", "BAD"]

[machines.middle.state_descriptions.C]
initial_state = true
transitions = { both = "OK", not_both = "BAD" }

[machines.middle.state_descriptions.C.concurrence]
default_outcome = "not_both"

[machines.middle.state_descriptions.C.concurrence.branches.X]
state_module_name = "deep_fakes"
state_class_name = "Says"
arguments = { word = "x" }

[machines.middle.state_descriptions.C.concurrence.branches.Q.concurrence]
default_outcome = "q_bad"

[machines.middle.state_descriptions.C.concurrence.branches.Q.concurrence.branches.Z]
state_module_name = "deep_fakes"
state_class_name = "Says"
arguments = { word = "z" }

[machines.middle.state_descriptions.C.concurrence.branches.Q.concurrence.outcome_map]
q_ok = { Z = "z" }
q_also = { Z = ["z", "w"] }

[machines.middle.state_descriptions.C.concurrence.outcome_map]
both = { X = "x", Q = "q_ok" }
"""
Z, X = "P/M/C/Q/Z", "P/M/C/X"


def deep(**states):
    result = validate_text(DEEP, "deep.toml")
    assert not result.errors, result.diagnostics
    return Machine(result.spec, states=states)


def test_a_machine_branch_whose_concurrence_has_a_concurrence_branch_decides_by_each_map():
    a = Fake(HOLD)
    z = Fake("z", after=[a.entered])
    events = []
    result = run(deep(**{"P/A": a, X: Fake("x"), Z: z}), on_event=events.append)
    assert (result.result, result.outcome) == (FINISHED, "DONE") and a.asked == 1
    assert decisions(valid(events)) == {
        "P/M/C/Q": ("q_ok", "q_ok", {"Z": "z"}, []),
        "P/M/C": ("both", "both", {"X": "x", "Q": "q_ok"}, []),
        "P": ("by_m", "by_m", {"A": "preempted", "M": "OK"}, ["A"]),
    }
    inner = [e for e in events if e["event"] == "concurrence_decided" and e["state"] == "Q"]
    assert inner[0]["machine"] == "middle"  # the machine the inner concurrence is written in
    assert ("P", "M", "C", "Q", "Z") in result.path_trace


@pytest.mark.parametrize(("word", "inner", "middle", "outcome"), [
    ("z", "q_ok", "both", "DONE"),  # q_ok and q_also are both satisfied: the first in document order wins
    ("w", "q_also", "not_both", "FAILED"),  # `both` needs X and Q: X alone is not enough
])
def test_every_branch_an_entry_names_must_match_and_entries_are_tried_in_document_order(word, inner, middle, outcome):
    events = []
    result = run(deep(**{"P/A": Fake("y"), X: Fake("x"), Z: Fake(word)}), on_event=events.append)
    assert result.outcome == outcome
    found = decisions(valid(events))
    assert (found["P/M/C/Q"][0], found["P/M/C"][0]) == (inner, middle)


def test_the_outer_decision_reaches_leaves_inside_a_concurrence_inside_a_machine_branch():
    x, z = Fake(HOLD), Fake(HOLD)
    a = Fake("x", after=[x.entered, z.entered])
    events = []
    result = run(deep(**{"P/A": a, X: x, Z: z}), on_event=events.append)
    assert (result.result, result.outcome) == (FINISHED, "DONE") and (x.asked, z.asked) == (1, 1)
    assert decisions(valid(events)) == {"P": ("by_a", "by_a", {"A": "x", "M": None}, ["M"])}
    assert [b for b in brackets(events) if b[0] == "state_exited"] == [
        ("state_exited", "P/M/C/Q", None, PREEMPTED), ("state_exited", "P/M/C", None, PREEMPTED),
        ("state_exited", "P", "by_a", None)]


def test_run_level_preemption_and_a_fault_reach_four_levels_down():
    a, x, z = Fake(HOLD), Fake(HOLD), Fake(HOLD)
    machine = deep(**{"P/A": a, X: x, Z: z})
    found = {}
    thread = threading.Thread(target=lambda: found.update(r=machine.run()), daemon=True)
    thread.start()
    assert all(fake.entered.wait(WAIT) for fake in (a, x, z))
    machine.request_preempt()
    thread.join(WAIT)
    assert not thread.is_alive(), "the run hangs"
    assert found["r"].result == PREEMPTED and (a.asked, x.asked, z.asked) == (1, 1, 1)
    a, x = Fake(HOLD), Fake(HOLD)
    result = run(deep(**{"P/A": a, X: x, Z: Fake(RuntimeError("arm"), after=[a.entered, x.entered])}))
    assert result.result == ERROR and f"state `{Z}` raised RuntimeError: arm" in result.message
    assert (a.asked, x.asked) == (1, 1)


@pytest.mark.parametrize("construct", ["lazy", "eager"])
def test_smdl_run_runs_nested_concurrences_with_real_classes(tmp_path, construct):
    (tmp_path / "deep_fakes.py").write_text(
        "BUILT = []\n\n\nclass Says:\n    def __init__(self, word):\n        self.word = word\n\n"
        "    def execute(self, userdata):\n        return self.word\n", encoding="utf-8")
    spec = tmp_path / "deep.toml"
    spec.write_text(DEEP, encoding="utf-8")
    out = tmp_path / "events.jsonl"
    done = subprocess.run([sys.executable, "-m", "smdl", "run", str(spec), "--path", str(tmp_path), "--events",
                           str(out), "--construct", construct, "--set", "P/A.word=y"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert "deep: FINISHED with outcome `DONE`" in done.stdout + done.stderr
    events = valid([json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()])
    assert decisions(events)["P"][:3] == ("by_m", "by_m", {"A": "y", "M": "OK"})


# -- the generated executor runs it the same way ------------------------------------------------------


@pytest.fixture(scope="module")
def executor(tmp_path_factory):
    spec = smdl.load(str(EXAMPLE)).spec
    return spec, build_executor(spec, tmp_path_factory.mktemp("nested"), "nested_concurrence.toml")


def test_the_executor_embeds_the_inner_concurrence_as_data(executor):
    _, module = executor
    assert module.CONCURRENCES[WATCH]["branches"] == {"OBSTACLES": "leaf", "SCAN": "machine"}
    assert module.CONCURRENCES[OUTER]["branches"] == {"DRIVE": "leaf", "WATCH": "concurrence"}
    assert f"{WATCH}/SCAN" in module.MACHINES and f"{WATCH}/OBSTACLES" in module.PLAN


G = {"drive": f"{OUTER}/DRIVE", "obstacles": f"{WATCH}/OBSTACLES", "look": f"{WATCH}/SCAN/LOOK",
     "detect": f"{WATCH}/SCAN/DETECT"}


@pytest.mark.parametrize(("order", "hold", "script", "result", "decided"), [
    # the scan decides WATCH, WATCH decides the outer concurrence: OBSTACLES and DRIVE are preempted
    (["look", "detect"], ["drive", "obstacles"], {"look": ["succeeded"]}, FAILED, [("cup_seen", ["OBSTACLES"]),
                                                                                    ("found", ["DRIVE"])]),
    # an obstacle: SCAN (a machine inside WATCH) is preempted, then DRIVE
    (["obstacles"], ["drive", "look"], {}, FAILED, [("obstacle", ["SCAN"]), ("blocked", ["DRIVE"])]),
    # DRIVE arrives: all of WATCH is preempted, WATCH decides nothing
    (["drive"], ["obstacles", "look"], {}, FAILED, [("arrived", ["WATCH"])]),
    # a leaf inside WATCH raises: ERROR after everything is joined, no map consulted
    (["obstacles"], ["drive", "look"], {"obstacles": [None]}, ERROR, []),
])
def test_differential_runtime_and_executor_on_nested_concurrences(executor, order, hold, script, result, decided):
    spec, module = executor
    order, hold = [G[name] for name in order], [G[name] for name in hold]
    script = {G[name]: outcomes for name, outcomes in script.items()}
    runtime_events, executor_events = [], []
    runtime_states, executor_states = tree_states(spec, script, order, hold), tree_states(spec, script, order, hold)
    runtime = Machine(spec, states=runtime_states).run(userdata={"seed": 1}, on_event=runtime_events.append)
    ran = module.execute({"seed": 1}, on_event=executor_events.append, states=executor_states)
    assert unordered(comparable(runtime_events)) == unordered(comparable(executor_events))
    assert (ran.outcome, ran.result, sorted(ran.path_trace)) == (runtime.outcome, runtime.result,
                                                               sorted(runtime.path_trace))
    assert runtime.result == result
    assert [(e["outcome"], e["preempted"]) for e in runtime_events if e["event"] == "concurrence_decided"] == decided
    for states in (runtime_states, executor_states):  # every held leaf was asked to stop, in both
        assert all(states[key].preempted for key in hold)
