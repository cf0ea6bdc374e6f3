"""An output option never writes over a file a composed spec is read from (found by outside testing).

`-o`/`--events` already refused the spec itself; a nested machine's file or an `extends`
parent is as much the user's source, and writing a diagram or events over it lost it.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

LEAF = ('[state_descriptions.A]\nstate_module_name = "st"\nstate_class_name = "Ret"\ninitial_state = true\n'
        'transitions = { done = "DONE", failed = "FAILED" }\n')
SUB = 'sm_id = "sub"\nstates = ["A"]\noutcomes = ["DONE", "FAILED"]\n\n[parameters]\nn = 1\n\n' + LEAF.replace(
    'transitions', 'arguments = { n = { param = "n" } }\ntransitions')
BASE = 'sm_id = "base"\nstates = ["P"]\noutcomes = ["DONE", "FAILED"]\n\n[state_descriptions.P]\nmachine = "sub.toml"\n' \
       'initial_state = true\ntransitions = { DONE = "DONE", FAILED = "FAILED" }\n'
MAIN = 'extends = "base.toml"\nsm_id = "main"\n'
STATES = 'class Ret:\n    outcomes = ["done", "failed"]\n    def __init__(self, **kw):\n        pass\n' \
         '    def execute(self, userdata):\n        return "done"\n'


def smdl(*args, cwd):
    return subprocess.run([sys.executable, "-m", "smdl", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture
def folder(tmp_path):
    for name, text in {"sub.toml": SUB, "base.toml": BASE, "main.toml": MAIN, "st.py": STATES}.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    return tmp_path


COMMANDS = {
    "render": ("render", "diagram", "main.toml", "-f", "dot", "-o"),
    "executor": ("generate", "executor", "main.toml", "-o"),
    "scxml": ("export", "scxml", "main.toml", "-o"),
    "run": ("run", "-q", "main.toml", "--events"),
    "run-param": ("run", "-q", "main.toml", "--param", "x=1", "--events"),
}


@pytest.mark.parametrize("target", ["sub.toml", "base.toml"])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_output_over_a_file_of_the_tree_is_refused(folder, command, target):
    if command == "run-param":  # the root declares no parameters; bind one it does
        (folder / "main.toml").write_text(MAIN + '\n[parameters]\nx = 0\n\n[arguments]\nx = { param = "x" }\n',
                                          encoding="utf-8")
    before = (folder / target).read_bytes()
    done = smdl(*COMMANDS[command], target, cwd=folder)
    assert (folder / target).read_bytes() == before
    assert done.returncode == 2, done.stderr
    assert target in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("command", sorted(set(COMMANDS) - {"run-param"}))
def test_an_output_beside_the_tree_is_still_written(folder, command):
    done = smdl(*COMMANDS[command], "out.txt", cwd=folder)
    assert done.returncode == 0, done.stderr
    assert (folder / "out.txt").stat().st_size > 0


BROKEN_SUB = SUB.replace('failed = "FAILED"', 'failed = "NOWHERE"')


@pytest.mark.parametrize("command", [
    ("run", "-q", "main.toml"),
    ("run", "-q", "--legacy", "main.toml"),
    ("run", "-q", "main.toml", "--param", "x=1"),
    ("generate", "executor", "main.toml", "-o", "out.py"),
    ("generate", "tests", "main.toml", "-o", "out"),
    ("export", "scxml", "main.toml", "-o", "out.scxml"),
])
def test_an_error_in_a_referenced_file_stops_the_command(folder, command):
    """`validate` fails such a spec (exit 1), so no command may run or compile it: it did, exit 0."""
    (folder / "sub.toml").write_text(BROKEN_SUB, encoding="utf-8")
    (folder / "main.toml").write_text(MAIN + '\n[parameters]\nx = 0\n\n[arguments]\nx = { param = "x" }\n',
                                      encoding="utf-8")
    assert smdl("validate", "main.toml", cwd=folder).returncode == 1
    done = smdl(*command, cwd=folder)
    assert done.returncode == 2, done.stderr
    assert "sub.toml:" in done.stderr and "SM101" in done.stderr and "Traceback" not in done.stderr
    assert not [p.name for p in folder.iterdir() if p.name.startswith("out")]


CYCLE = {
    "main.toml": 'extends = "b.toml"\nsm_id = "a"\n',
    "b.toml": 'sm_id = "b"\nstates = ["P"]\noutcomes = ["DONE", "FAILED"]\n[state_descriptions.P]\nmachine = "c.toml"\n'
              'initial_state = true\ntransitions = { DONE = "DONE", FAILED = "FAILED" }\n',
    "c.toml": 'sm_id = "c"\nstates = ["C"]\noutcomes = ["DONE", "FAILED"]\n[state_descriptions.C]\ninitial_state = true\n'
              'transitions = { done = "DONE", failed = "FAILED" }\n[state_descriptions.C.concurrence]\n'
              'default_outcome = "failed"\noutcome_map = { done = { X = "DONE" } }\n'
              '[state_descriptions.C.concurrence.branches.X]\nmachine = "main.toml"\n',
}


@pytest.mark.parametrize("command", [
    ("run", "-q", "main.toml"),
    ("run", "-q", "--legacy", "main.toml"),
    ("generate", "executor", "main.toml", "-o", "out.py"),
    ("generate", "tests", "main.toml", "-o", "out"),
    ("export", "scxml", "main.toml", "-o", "out.scxml"),
])
def test_a_cycle_through_extends_machine_and_branch_is_refused(tmp_path, command):
    """The SM114 lands in `c.toml`, not the root: the commands crashed on the missing machine."""
    for name, text in CYCLE.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    done = smdl(*command, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "SM114" in done.stderr and "Traceback" not in done.stderr


def _use(tmp_path, reference):
    (tmp_path / "main.toml").write_text(
        f'sm_id = "m"\nstates = ["P"]\noutcomes = ["DONE", "FAILED"]\n[state_descriptions.P]\nmachine = "{reference}"\n'
        'initial_state = true\ntransitions = { DONE = "DONE", FAILED = "FAILED" }\n', encoding="utf-8")


@pytest.mark.parametrize("make, reason", [
    (lambda p: p.symlink_to("loop.toml"), "`loop.toml` cannot be read: Too many levels of symbolic links"),
    (lambda p: __import__("os").mkfifo(p), "`loop.toml` cannot be read: not a regular file but a named pipe (FIFO)"),
])
def test_an_unreadable_reference_says_why_without_stdin_advice(tmp_path, make, reason):
    """A reference cannot be `-`: the reader's advice to use it read as nonsense in SM113."""
    _use(tmp_path, "loop.toml")
    make(tmp_path / "loop.toml")
    done = smdl("validate", "main.toml", cwd=tmp_path)
    (line,) = [line for line in done.stdout.splitlines() if "SM113" in line]
    assert done.returncode == 1 and line.endswith(f"cannot be resolved: {reason}"), line
