"""Generated executors run existing classes as ``smdl run`` does: run context, experiment
server, userdata keys, outcome checks; and the real ROPOD Dock through an executor's main()."""

from __future__ import annotations

import json
import subprocess
import sys

from robot_support.fixtures import SPECS, require_corpus, robot_env, robot_paths
from runtime_support.executors import build_executor
from runtime_support.specs import spec_text

import smdl
from smdl.generate.codegen.executor import generate_executor
from smdl.validate.pipeline import validate_path

M = "robot_support.conventions"


def executor(tmp_path, states, outcomes=("DONE", "FAILED")):
    return build_executor(smdl.loads(spec_text("ex", states, outcomes)).spec, tmp_path)


def test_executor_fills_the_run_context_and_takes_the_users_entries(tmp_path):
    ropod = executor(tmp_path, [("DOCK", M, "Ropod", {"done": "GO"}, {}), ("GO", M, "NeedsRobot", {"done": "DONE"}, {})])
    missing = ropod.execute()
    assert missing.result == "ERROR" and "`robot`" in missing.message
    events = []
    result = ropod.execute(context={"robot": "frank"}, on_event=events.append)
    assert result.result == "FINISHED", result.message
    assert result.userdata["made"] == ["frank", 1.0]
    assert [e["feedback"] for e in events if e["event"] == "feedback"] == [{"command_name": "DOCK", "state": "FINISHED"}]


def test_executor_gives_declaring_states_their_keys_only(tmp_path):
    module = executor(tmp_path, [("R", M, "Keys", {"done": "DONE"}, {"inputs": ["a"], "reads": ["b"]})])
    result = module.execute({"a": 1, "b": 2})
    assert result.result == "ERROR" and "state `R` read userdata key `b`" in result.message


def test_executor_checks_declared_outcomes_before_the_first_state(tmp_path):
    module = executor(tmp_path, [("A", M, "Declared", {"done": "DONE"}, {})])
    result = module.execute()
    assert result.result == "ERROR" and result.trace == []
    assert "`failed`" in result.message


def test_executor_main_has_the_run_options(tmp_path):
    text = spec_text("ex", [("A", M, "NeedsRobot", {"done": "DONE"}, {})], ["DONE"])
    path = tmp_path / "ex.py"
    path.write_text(generate_executor(smdl.loads(text).spec, "ex.toml"), encoding="utf-8")
    tests = str(__import__("pathlib").Path(__file__).parent)
    done = subprocess.run(
        [sys.executable, str(path), "--path", tests, "--context", "robot=frank", "--construct", "eager",
         "--preempt", "follow", "--events", "-", "-q"],
        capture_output=True, text=True, timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[-1])["userdata"]["made"] == ["frank", 1.0]
    bad = subprocess.run([sys.executable, str(path), "--construct", "sometimes"], capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 2


def test_executor_of_the_real_dock_spec_reaches_done(tmp_path):
    require_corpus()
    path = tmp_path / "dock_executor.py"
    path.write_text(generate_executor(validate_path(str(SPECS / "dock.toml")).spec, "dock.toml"), encoding="utf-8")
    events = tmp_path / "events.jsonl"
    paths = [option for folder in robot_paths() for option in ("--path", folder)]
    done = subprocess.run([sys.executable, str(path), *paths, "--events", str(events)],
                          capture_output=True, text=True, env=robot_env(), timeout=60)
    assert done.returncode == 0, done.stderr
    written = [json.loads(line) for line in events.read_text(encoding="utf-8").splitlines()]
    assert written[-1]["outcome"] == "DONE"
    assert {e["feedback"]["state"] for e in written if e["event"] == "feedback"} == {"ONGOING", "FINISHED"}
