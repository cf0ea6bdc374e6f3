"""A concurrence's branches that misbehave around preemption end as a flat machine's states do:
a ``request_preempt()`` that blocks holds nothing up, and a KeyboardInterrupt raised in a
branch ends the run PREEMPTED (final event, then it propagates), as in a flat spec."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from runtime_support.specs import single_state

import smdl
from smdl.generate.codegen.executor import generate_executor
from smdl.validate.pipeline import validate_text

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)])}


def concurrence(second, inner=False, early=True):
    """BOTH runs A (returns at once) and B (``second``); with ``early`` A's ``done`` decides and B is
    asked to stop, else both must end. With ``inner`` B is itself a concurrence whose one branch is
    ``second``."""
    if inner:
        b = f"""[state_descriptions.BOTH.concurrence.branches.B.concurrence]
default_outcome = "done"
[state_descriptions.BOTH.concurrence.branches.B.concurrence.branches.DEEP]
state_module_name = "runtime_support.hostile"
state_class_name = "{second}"
"""
    else:
        b = f"""[state_descriptions.BOTH.concurrence.branches.B]
state_module_name = "runtime_support.hostile"
state_class_name = "{second}"
"""
    return f"""sm_id = "both"
states = ["BOTH"]
outcomes = ["DONE", "FAILED"]
[state_descriptions.BOTH]
initial_state = true
transitions = {{ ok = "DONE", failed = "FAILED" }}
[state_descriptions.BOTH.concurrence]
default_outcome = "failed"
preempt = "on_decision"
[state_descriptions.BOTH.concurrence.outcome_map]
ok = {{ A = "done"{"" if early else ', B = "done"'} }}
[state_descriptions.BOTH.concurrence.branches.A]
state_module_name = "runtime_support.faults"
state_class_name = "Returns"
{b}"""


def run_process(tmp_path, kind, text):
    spec = tmp_path / "m.toml"
    spec.write_text(text, encoding="utf-8")
    events = tmp_path / "e.jsonl"
    if kind == "smdl run":
        command = [sys.executable, "-m", "smdl", "run", str(spec)]
    else:
        executor = tmp_path / "executor.py"
        executor.write_text(generate_executor(validate_text(text, "m.toml").spec, "m.toml"), encoding="utf-8")
        command = [sys.executable, str(executor)]
    proc = subprocess.run([*command, "--path", str(TESTS), "--events", str(events)], capture_output=True, text=True,
                          env=ENV, timeout=120)
    lines = events.read_text(encoding="utf-8").splitlines()
    return proc, [json.loads(line) for line in lines]


@pytest.mark.parametrize("kind", ["smdl run", "executor"])
def test_a_blocking_request_preempt_does_not_hang_the_concurrence(tmp_path, kind):
    proc, events = run_process(tmp_path, kind, concurrence("BlocksWhenPreempted"))
    assert proc.returncode == 0, proc.stderr
    assert (events[-1]["event"], events[-1]["result"]) == ("finished", "FINISHED")


def test_a_blocking_request_preempt_does_not_hold_up_the_caller():
    machine = smdl.runtime.Machine(smdl.loads(single_state("BlocksWhenPreempted", module="runtime_support.hostile"))
                                   .spec)
    results = []
    runner = threading.Thread(target=lambda: results.append(machine.run()), daemon=True)
    runner.start()
    while not machine.preemption.running or not machine.preemption.running[0]:
        runner.join(0.01)
    asker = threading.Thread(target=machine.request_preempt, daemon=True)
    asker.start()
    asker.join(60)
    runner.join(60)
    assert not asker.is_alive() and not runner.is_alive()
    assert results[0].result == "PREEMPTED"


SHAPES = {
    "flat": single_state("Interrupts", module="runtime_support.hostile"),
    "branch": concurrence("Interrupts", early=False),
    "branch of a branch": concurrence("Interrupts", inner=True, early=False),
}


@pytest.mark.parametrize("shape", SHAPES)
def test_a_keyboard_interrupt_in_a_state_ends_preempted_at_every_depth(shape):
    machine = smdl.loads(SHAPES[shape])
    events = []
    with pytest.raises(KeyboardInterrupt):
        machine.run(on_event=events.append)
    assert (events[-1]["event"], events[-1]["result"]) == ("finished", "PREEMPTED")
    assert events[-1]["message"].startswith("interrupted in state ")
    assert not [e for e in events if e["event"] == "error"]


@pytest.mark.parametrize("kind", ["smdl run", "executor"])
@pytest.mark.parametrize("shape", SHAPES)
def test_a_keyboard_interrupt_in_a_state_exits_130(tmp_path, kind, shape):
    proc, events = run_process(tmp_path, kind, SHAPES[shape])
    assert proc.returncode == 130, proc.stderr
    assert "PREEMPTED" in proc.stderr and "Traceback" not in proc.stderr
    assert events[-1]["result"] == "PREEMPTED"
