"""``smdl run``: exit codes, output streams, options, events file, Ctrl-C, live progress."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from runtime_support.specs import single_state, spec_text

from smdl.cli import cli
from smdl.runtime.terminal import Progress

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "examples" / "demo"
TESTS = ROOT / "tests"


def invoke(*args):
    return CliRunner().invoke(cli, ["run", *map(str, args)], catch_exceptions=False)


def write(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def read_events(path):
    return [json.loads(line) for line in Path(path).read_text(encoding="utf-8").splitlines()]


FAST = ["--set", "GO_TO_TABLE.duration_s=0", "--set", "SCAN_TABLE.duration_s=0",
        "--set", "PICK.duration_s=0", "--set", "PLACE.duration_s=0"]


def test_demo_runs_from_a_fresh_clone_layout():
    result = invoke(DEMO / "pick_and_place.toml", *FAST)
    assert result.exit_code == 0
    assert result.stdout == ""
    assert result.stderr.strip().startswith("simple_pick_and_place: FINISHED with outcome `DONE` after 7 state(s)")


def test_other_outcome_exits_1_and_quiet_prints_nothing():
    result = invoke(DEMO / "pick_and_place_unlucky.toml", "--quiet", *FAST)
    assert result.exit_code == 1
    assert result.stdout == "" and result.stderr == ""


def test_success_option_changes_the_exit_code():
    result = invoke(DEMO / "pick_and_place_unlucky.toml", "--success", "FAILED", *FAST)
    assert result.exit_code == 0 and "FINISHED with outcome `FAILED`" in result.stderr


def test_set_overrides_arguments_and_events_go_to_stdout():
    result = invoke(DEMO / "pick_and_place.toml", "--events", "-", "--set", "PICK.failures=0",
                    "--set", "SCAN_TABLE.failures=0", *FAST, "--quiet")
    assert result.exit_code == 0 and result.stderr == ""
    events = [json.loads(line) for line in result.stdout.splitlines()]
    entered = [e["state"] for e in events if e["event"] == "transition"]
    assert entered == ["GO_TO_TABLE", "SCAN_TABLE", "PICK", "PLACE"]


def test_userdata_seeds_the_blackboard(tmp_path):
    events = tmp_path / "e.jsonl"
    result = invoke(DEMO / "pick_and_place.toml", *FAST, "--events", events,
                    "--userdata", '{"log": ["from the caller"], "operator": "ana"}')
    assert result.exit_code == 0
    final = read_events(events)[-1]["userdata"]
    assert final["operator"] == "ana" and final["log"][0] == "from the caller"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--userdata", "{nope"], "--userdata is not valid JSON"),
        (["--userdata", "[1]"], "--userdata must be a JSON object"),
        (["--set", "PICK"], "expected STATE.ARGUMENT=VALUE"),
        (["--set", "NOPE.x=1"], "no state `NOPE`"),
        (["--success", "MAYBE"], "success outcome `MAYBE` is not declared"),
    ],
)
def test_usage_errors_exit_2(options, message):
    result = invoke(DEMO / "pick_and_place.toml", *options)
    assert result.exit_code == 2
    assert message in result.stderr and result.stdout == ""


def test_invalid_spec_is_not_run(tmp_path):
    text = (DEMO / "pick_and_place.toml").read_text(encoding="utf-8").replace('succeeded = "DONE"', 'succeeded = "DOEN"')
    result = invoke(write(tmp_path, text))
    assert result.exit_code == 2
    assert "SM101" in result.stderr and "has errors" in result.stderr and result.stdout == ""


def test_missing_spec_file_exits_2(tmp_path):
    result = invoke(tmp_path / "absent.toml")
    assert result.exit_code == 2 and result.stdout == ""


def test_events_file_in_missing_folder_exits_2_before_running(tmp_path):
    result = invoke(DEMO / "pick_and_place.toml", "--events", tmp_path / "no" / "e.jsonl")
    assert result.exit_code == 2
    assert "cannot write events to" in result.stderr and "No such file or directory" in result.stderr


def test_an_empty_events_file_name_is_a_usage_error_naming_the_option(tmp_path):
    result = invoke(DEMO / "pick_and_place.toml", "--events", "", *FAST)
    assert result.exit_code == 2
    assert result.stderr == "smdl: --events needs a file name (or - for standard output), not an empty one\n"


def test_the_executor_refuses_an_empty_events_file_name_too(tmp_path, capsys):
    from runtime_support.executors import build_executor

    from smdl.validate.pipeline import validate_text

    module = build_executor(validate_text(single_state("Returns"), "s.toml").spec, tmp_path)
    assert module.main(["--path", str(TESTS), "--events", ""]) == 2
    assert "--events needs a file name" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("class_name", "message"),
    [
        ("Raises", "state `ONLY` raised RuntimeError: gripper jammed"),
        ("UnknownOutcome", "state `ONLY` returned `no_such_outcome`, which has no transition"),
        ("NonString", "state `ONLY` returned 42 (int) instead of an outcome name"),
        ("ConstructorRaises", "constructing `runtime_support.faults.ConstructorRaises` raised ValueError"),
    ],
)
def test_faults_exit_3_with_every_event_written(tmp_path, class_name, message):
    events = tmp_path / "e.jsonl"
    result = invoke(write(tmp_path, single_state(class_name)), "--path", TESTS, "--events", events)
    assert result.exit_code == 3
    assert message in result.stderr and "Traceback" not in result.stderr
    written = read_events(events)
    assert [e["event"] for e in written][-2:] == ["error", "finished"]
    assert written[-1]["result"] == "ERROR" and message in written[-1]["message"]


def test_module_that_fails_to_import_exits_3(tmp_path):
    text = single_state("Thing", module="runtime_support.broken_module")
    result = invoke(write(tmp_path, text), "--path", TESTS)
    assert result.exit_code == 3
    assert "cannot import module `runtime_support.broken_module`" in result.stderr
    assert "simulated missing dependency" in result.stderr


def test_unserialisable_userdata_is_still_written(tmp_path):
    events = tmp_path / "e.jsonl"
    result = invoke(write(tmp_path, single_state("StoresUnserialisable")), "--path", TESTS, "--events", events)
    assert result.exit_code == 0
    final = read_events(events)[-1]
    assert final["event"] == "finished" and final["userdata"]["tags"] == ["a"]
    assert final["userdata"]["pose"].startswith("<object object at")


def test_spec_folder_is_on_the_path(tmp_path, monkeypatch):
    (tmp_path / "local_states.py").write_text(
        "class Here:\n    def execute(self, userdata):\n        return 'done'\n", encoding="utf-8"
    )
    monkeypatch.chdir(ROOT)
    result = invoke(write(tmp_path, single_state("Here", module="local_states")))
    assert result.exit_code == 0, result.stderr


# -- Ctrl-C (a real process, a real signal) -------------------------------------------------------


def start(tmp_path, class_name, arguments=None):
    marker = tmp_path / "running"
    spec = write(tmp_path, spec_text(
        "ctrl_c",
        [("ONLY", "runtime_support.faults", class_name, {"done": "DONE"}, {**(arguments or {}), "marker": str(marker)})],
        ["DONE"],
    ))
    events = tmp_path / "e.jsonl"
    command = [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--events", str(events)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 20
    while not marker.exists():
        assert time.monotonic() < deadline, "the state never started"
        time.sleep(0.02)
    time.sleep(0.1)
    return proc, events


def test_first_ctrl_c_preempts_the_running_state(tmp_path):
    proc, events = start(tmp_path, "SleepsUntilPreempted")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 130, err
    assert "preempting" in err and "PREEMPTED" in err
    final = read_events(events)[-1]
    assert final["event"] == "finished" and final["result"] == "PREEMPTED"
    assert final["userdata"]["was_preempted"] is True


def test_second_ctrl_c_stops_at_once_after_the_final_event(tmp_path):
    proc, events = start(tmp_path, "IgnoresPreemption", {"duration_s": 60})
    proc.send_signal(signal.SIGINT)
    time.sleep(0.3)
    began = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert time.monotonic() - began < 10
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    final = read_events(events)[-1]
    assert final["event"] == "finished" and final["result"] == "PREEMPTED"
    assert final["message"] == "interrupted in state `ONLY`"


# -- live progress -----------------------------------------------------------------------------------


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_shows_state_time_and_transitions():
    screen = Terminal()
    progress = Progress(screen, interval=0.01)
    progress({"event": "started", "initial": "GO_TO_TABLE"})
    progress({"event": "transition", "state": "GO_TO_TABLE", "target": "PICK"})
    progress({"event": "transition", "state": "PICK", "target": None})
    time.sleep(0.05)
    progress.close()
    text = screen.getvalue()
    assert "> GO_TO_TABLE" in text and "> PICK" in text and "1 transition(s)" in text
    assert text.endswith("\r\x1b[K")


def test_events_file_must_not_be_the_spec(tmp_path):
    spec = write(tmp_path, single_state("Returns"))
    original = spec.read_text(encoding="utf-8")
    result = invoke(spec, "--path", TESTS, "--events", spec)
    assert result.exit_code == 2
    assert "would overwrite" in result.stderr and "refusing" in result.stderr
    assert spec.read_text(encoding="utf-8") == original


def test_executor_events_file_must_not_be_the_executor(tmp_path):
    from runtime_support.executors import build_executor

    from smdl.validate.pipeline import validate_text

    module = build_executor(validate_text(single_state("Returns"), "s.toml").spec, tmp_path)
    before = Path(module.__file__).read_text(encoding="utf-8")
    assert module.main(["--path", str(TESTS), "--events", module.__file__]) == 2
    assert Path(module.__file__).read_text(encoding="utf-8") == before
