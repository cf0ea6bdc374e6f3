"""``--preempt follow`` inside nested machines and concurrences, through the API and a real Ctrl-C.

The rule (docs/runtime.md, "Preemption that follows the transitions"), as SMACH has it: the
request reaches the running leaf at every depth; each preempted state's outcome is followed
in its own machine and the machines around it go on. A state that serviced the request ends
it: everything after runs as usual. One that did not leaves it standing: the next state to
run, at whatever depth, is asked to stop before it executes. In a concurrence every branch
is asked, the outcome map decides from what they returned, and the request ends only when
every branch that saw it serviced it. Every wait has a deadline: a bug fails, never hangs.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from runtime_support.trees import leaf_fallbacks

from smdl.cli.common import check
from smdl.runtime import FAILED, FINISHED, PREEMPTED, Machine

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
COMPOSITION = ROOT / "examples" / "composition"
WAIT = 10  # seconds: only reached when something is wrong


class Fake:
    """A leaf that logs what happens to it; ``hold``: waits until asked to stop. ``services``: when
    asked, it services the request (its ``preempt_requested()`` is false again) before returning."""

    def __init__(self, log, key, outcome, hold=False, services=False, on_start=None):
        self.log, self.key, self.outcome = log, key, outcome
        self.hold, self.services, self.on_start = hold, services, on_start
        self.asked = threading.Event()
        self.pending = False
        self.started = threading.Event()

    def execute(self, userdata):
        self.log.append(("ran", self.key, self.asked.is_set()))
        self.started.set()
        if self.on_start is not None:
            self.on_start()
        if self.hold:
            assert self.asked.wait(WAIT), f"{self.key} was never asked to stop"
        if self.services and self.pending:
            self.pending = False
        return self.outcome

    def request_preempt(self):
        self.log.append(("asked", self.key))
        self.pending = True
        self.asked.set()

    def preempt_requested(self):
        return self.pending


def spec_of(name):
    result = check(str(COMPOSITION / name)).result
    assert not result.errors, result.diagnostics
    return result.spec


def every_leaf(spec, log, states):
    """``states``, and for every other leaf a fake that returns its way out."""
    return {**{key: Fake(log, key, outcome) for key, outcome in leaf_fallbacks(spec).items()}, **states}


def run(machine, **options):
    """Run in a thread with a deadline on the join."""
    found = {}
    thread = threading.Thread(target=lambda: found.update(result=machine.run(**options)), daemon=True)
    thread.start()
    thread.join(WAIT)
    assert not thread.is_alive(), "the run hangs"
    return found["result"]


# -- a nested machine: Ctrl-C in PICK/GRASP ----------------------------------------------------------


def pick_and_place(log, grasp_services, preempt):
    keys = {"GO_TO_TABLE": "succeeded", "PICK/LOOK_AT_SURFACE": "succeeded", "PICK/FIND_OBJECTS": "succeeded",
            "PICK/GRASP": "succeeded", "PLACE/PLACE_OBJECT": "succeeded", "PLACE/RETREAT": "succeeded"}
    states = {key: Fake(log, key, outcome) for key, outcome in keys.items()}
    machine = Machine(spec_of("pick_and_place.toml"), states=states, preempt=preempt)
    grasp = states["PICK/GRASP"]
    grasp.services, grasp.on_start = grasp_services, machine.request_preempt  # "Ctrl-C" while GRASP runs
    return machine


def asked(log):
    return [entry[1] for entry in log if entry[0] == "asked"]


def test_follow_in_a_sub_machine_a_serviced_request_lets_the_run_go_on_as_usual():
    log = []
    result = run(pick_and_place(log, grasp_services=True, preempt="follow"))
    assert (result.result, result.outcome) == (FINISHED, "DONE")
    assert asked(log) == ["PICK/GRASP"]  # GRASP's `succeeded` ends PICK as PICKED; PLACE runs unasked
    assert [key for kind, key, *_ in log if kind == "ran"][-2:] == ["PLACE/PLACE_OBJECT", "PLACE/RETREAT"]


def test_follow_in_a_sub_machine_an_unserviced_request_reaches_the_next_state_at_any_depth():
    log = []
    result = run(pick_and_place(log, grasp_services=False, preempt="follow"))
    assert (result.result, result.outcome) == (FINISHED, "DONE")  # the fakes return their outcome when asked
    # PICK ends, PLACE starts: its first state is asked to stop before it runs, and so is the next one
    assert asked(log) == ["PICK/GRASP", "PLACE/PLACE_OBJECT", "PLACE/RETREAT"]
    assert ("ran", "PLACE/PLACE_OBJECT", True) in log


def test_without_follow_the_run_ends_preempted_in_the_sub_machine():
    result = run(pick_and_place([], grasp_services=True, preempt="end"))
    assert (result.result, result.message) == (PREEMPTED, "preempted in state `PICK/GRASP`")


# -- a concurrence: Ctrl-C while MOVE and SCAN/LOOK run ------------------------------------------------


def move_while_scanning(log, move_services, look_services, preempt):
    """MOVE and SCAN/LOOK run until asked; asked, MOVE says `succeeded` and LOOK `failed`, so the map says
    `arrived` and SEARCH_AT_GOAL runs next (its LOOK fails: the run ends FAILED)."""
    states = {
        "MOVE_WHILE_SCANNING/MOVE": Fake(log, "MOVE", "succeeded", hold=True, services=move_services),
        "MOVE_WHILE_SCANNING/SCAN/LOOK": Fake(log, "SCAN/LOOK", "failed", hold=True, services=look_services),
        "SEARCH_AT_GOAL/LOOK": Fake(log, "SEARCH_AT_GOAL/LOOK", "failed"),
        "PICK": Fake(log, "PICK", "PICKED"),
    }
    spec = spec_of("move_while_scanning.toml")
    return Machine(spec, states=every_leaf(spec, log, states), preempt=preempt), states


def preempt_both(machine, states):
    """Run; request preemption once MOVE and SCAN/LOOK both run; (result, events)."""
    found: dict = {}
    events: list = []
    thread = threading.Thread(target=lambda: found.update(result=machine.run(on_event=events.append)), daemon=True)
    thread.start()
    for key in ("MOVE_WHILE_SCANNING/MOVE", "MOVE_WHILE_SCANNING/SCAN/LOOK"):
        assert states[key].started.wait(WAIT), f"{key} never started"
    machine.request_preempt()
    thread.join(WAIT)
    assert not thread.is_alive(), "the run hangs"
    return found["result"], events


@pytest.mark.parametrize(("move", "look", "search_asked"), [
    (True, True, False),  # every branch serviced the request: it is over
    (True, False, True),  # one did not: the next state (SEARCH_AT_GOAL's first) is asked before it runs
    (False, False, True),
])
def test_follow_in_a_concurrence_the_outcome_map_decides_from_what_the_branches_returned(move, look, search_asked):
    log: list = []
    machine, states = move_while_scanning(log, move, look, "follow")
    result, events = preempt_both(machine, states)
    assert (result.result, result.outcome) == (FAILED, "FAILED")
    decision = next(e for e in events if e["event"] == "concurrence_decided")
    assert (decision["outcome"], decision["branch_outcomes"]) == ("arrived", {"MOVE": "succeeded", "SCAN": "FAILED"})
    assert sorted(asked(log)[:2]) == ["MOVE", "SCAN/LOOK"]
    assert ("SEARCH_AT_GOAL/LOOK" in asked(log)) is search_asked
    assert ("ran", "SEARCH_AT_GOAL/LOOK", search_asked) in log


def test_without_follow_a_preempted_concurrence_ends_the_run_preempted():
    machine, states = move_while_scanning([], True, True, "end")
    result, _ = preempt_both(machine, states)
    assert (result.result, result.message) == (PREEMPTED, "preempted in state `MOVE_WHILE_SCANNING`")


def test_a_leaf_branch_entered_while_a_request_stands_runs_after_being_asked():
    """``follow``: a branch is a state like any other, asked to stop before it runs (not skipped)."""
    log: list = []
    states = {
        "MOVE_WHILE_SCANNING/MOVE": Fake(log, "MOVE", "succeeded"),
        "MOVE_WHILE_SCANNING/SCAN/LOOK": Fake(log, "SCAN/LOOK", "failed"),
        "SEARCH_AT_GOAL/LOOK": Fake(log, "SEARCH_AT_GOAL/LOOK", "failed"),
    }
    spec = spec_of("move_while_scanning.toml")
    machine = Machine(spec, states=every_leaf(spec, log, states), preempt="follow")
    machine.request_preempt()  # made before the run: it applies to the run's first states
    result = run(machine)
    assert ("ran", "MOVE", True) in log and ("ran", "SCAN/LOOK", True) in log
    assert result.result == FAILED


LOOPING = """
sm_id = "looping"
states = ["BOTH"]
outcomes = ["B_FIRST", "NEITHER"]

[state_descriptions.BOTH]
initial_state = true
transitions = { first = "BOTH", second = "B_FIRST", none = "NEITHER" }

[state_descriptions.BOTH.concurrence]
default_outcome = "none"
preempt = "on_decision"

[state_descriptions.BOTH.concurrence.branches.A]
state_module_name = "nowhere"
state_class_name = "A"

[state_descriptions.BOTH.concurrence.branches.B]
state_module_name = "nowhere"
state_class_name = "B"

[state_descriptions.BOTH.concurrence.outcome_map]
first = { A = "x" }
second = { B = "y" }
"""


def test_a_reentered_concurrence_does_not_keep_the_stop_its_decision_asked_last_time():
    """``on_decision``: A decides at once and B is stopped; entered again, B runs again and decides
    (it used to be skipped, its stop still standing, and the default was taken)."""
    log: list = []
    a_outcomes = iter(["x", "w"])

    class A(Fake):
        def execute(self, userdata):
            super().execute(userdata)
            return next(a_outcomes)

    class B(Fake):
        def execute(self, userdata):
            self.hold = len([entry for entry in log if entry[:2] == ("ran", "B")]) == 0
            return super().execute(userdata)

    b = B(log, "B", "y")
    a = A(log, "A", None, on_start=lambda: b.started.wait(WAIT) and None)
    result = run(Machine(spec_from_text(LOOPING), states={"BOTH/A": a, "BOTH/B": b}))
    assert [key for kind, key, *_ in log if kind == "ran"].count("B") == 2
    assert (result.result, result.outcome) == (FINISHED, "B_FIRST")


def spec_from_text(text):
    from smdl.validate.pipeline import validate_text

    result = validate_text(text, "looping.toml")
    assert not result.errors, result.diagnostics
    return result.spec


# -- a real Ctrl-C ------------------------------------------------------------------------------------

INNER = """sm_id = "inner"
states = ["WAIT"]
outcomes = ["OVER"]

[state_descriptions.WAIT]
state_module_name = "runtime_support.faults"
state_class_name = "SleepsUntilPreempted"
initial_state = true
transitions = {{ done = "OVER" }}
arguments = {{ marker = {marker} }}
"""

NESTED = """sm_id = "outer"
states = ["INNER", "AFTER"]
outcomes = ["DONE"]

[state_descriptions.INNER]
machine = "inner.toml"
initial_state = true
transitions = {{ OVER = "AFTER" }}

[state_descriptions.AFTER]
state_module_name = "runtime_support.faults"
state_class_name = "Returns"
transitions = {{ done = "DONE" }}
"""

CONCURRENT = """sm_id = "both"
states = ["BOTH"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.BOTH]
initial_state = true
transitions = {{ ok = "DONE", other = "FAILED" }}

[state_descriptions.BOTH.concurrence]
default_outcome = "other"

[state_descriptions.BOTH.concurrence.branches.LEAF]
state_module_name = "runtime_support.faults"
state_class_name = "SleepsUntilPreempted"
arguments = {{ marker = {marker} }}

[state_descriptions.BOTH.concurrence.branches.MACHINE]
machine = "inner.toml"

[state_descriptions.BOTH.concurrence.outcome_map]
ok = {{ LEAF = "done", MACHINE = "OVER" }}
"""


def ctrl_c(tmp_path, root_text, *options, markers=("inner",)):
    """``smdl run`` of ``root.toml`` (next to ``inner.toml``) in a child process, one SIGINT once every
    marked state runs; (exit code, stderr)."""
    paths = {name: tmp_path / f"{name}.running" for name in ("inner", "leaf")}
    (tmp_path / "inner.toml").write_text(INNER.format(marker=f"'{paths['inner']}'"), encoding="utf-8")
    (tmp_path / "root.toml").write_text(root_text.format(marker=f"'{paths['leaf']}'"), encoding="utf-8")
    command = [sys.executable, "-m", "smdl", "run", str(tmp_path / "root.toml"), "--path", str(TESTS), *options]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 20
        while not all(paths[name].exists() for name in markers):
            assert time.monotonic() < deadline and process.poll() is None, "the states never started"
            time.sleep(0.02)
        time.sleep(0.1)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
    return process.returncode, err


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_ctrl_c_in_a_sub_machine_ends_preempted_with_its_path(tmp_path):
    code, err = ctrl_c(tmp_path, NESTED)
    assert code == 130, err
    assert "outer: PREEMPTED" in err and "preempted in state `INNER/WAIT`" in err and "Traceback" not in err


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_ctrl_c_in_a_sub_machine_with_follow_goes_where_the_outcome_leads(tmp_path):
    code, err = ctrl_c(tmp_path, NESTED, "--preempt", "follow")
    assert code == 0, err
    assert "outer: FINISHED with outcome `DONE` after 2 state(s)" in err


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
@pytest.mark.parametrize(("options", "code", "said"), [
    ((), 130, "both: PREEMPTED"),
    (("--preempt", "follow"), 0, "both: FINISHED with outcome `DONE`"),  # the map: LEAF done and MACHINE OVER
])
def test_ctrl_c_in_a_concurrence(tmp_path, options, code, said):
    returned, err = ctrl_c(tmp_path, CONCURRENT, *options, markers=("inner", "leaf"))
    assert returned == code, err
    assert said in err and "Traceback" not in err
