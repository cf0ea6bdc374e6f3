"""Signals during ``smdl run`` and a generated executor (real processes, real signals): SIGTERM and
SIGHUP end a run as Ctrl-C does, with a final ``finished`` event, a message and exit 128 + the
signal's number; Ctrl-C before the run starts exits 130, not click's "Aborted!" (exit 1)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from runtime_support.specs import single_state, spec_text

from smdl.generate.codegen.executor import generate_executor
from smdl.validate.pipeline import validate_text

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)])}

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals to a child process")

SIGNALS = [(signal.SIGTERM, 143, "SIGTERM"), (signal.SIGHUP, 129, "SIGHUP"), (signal.SIGINT, 130, "preempting")]


def spec_for(tmp_path, class_name, arguments=None):
    marker = tmp_path / "running"
    text = spec_text("signals", [("ONLY", "runtime_support.faults", class_name, {"done": "DONE"},
                                  {**(arguments or {}), "marker": str(marker)})], ["DONE"])
    path = tmp_path / "m.toml"
    path.write_text(text, encoding="utf-8")
    return path, marker


def command(tmp_path, kind, spec):
    if kind == "smdl run":
        return [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS)]
    executor = tmp_path / "executor.py"
    executor.write_text(generate_executor(validate_text(spec.read_text(encoding="utf-8"), "m.toml").spec, "m.toml"),
                        encoding="utf-8")
    return [sys.executable, str(executor), "--path", str(TESTS)]


def start(tmp_path, kind, class_name, arguments=None):
    spec, marker = spec_for(tmp_path, class_name, arguments)
    events = tmp_path / "e.jsonl"
    proc = subprocess.Popen([*command(tmp_path, kind, spec), "--events", str(events)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV)
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the state never started"
        time.sleep(0.02)
    return proc, events


def final(events):
    return [json.loads(line) for line in events.read_text(encoding="utf-8").splitlines()][-1]


@pytest.mark.parametrize("kind", ["smdl run", "executor"])
@pytest.mark.parametrize(("signum", "code", "said"), SIGNALS, ids=[s[2] for s in SIGNALS])
def test_a_signal_preempts_the_run_with_a_final_event(tmp_path, kind, signum, code, said):
    proc, events = start(tmp_path, kind, "SleepsUntilPreempted")
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert said in err and "preempting" in err and "signals: PREEMPTED" in err and "Traceback" not in err
    last = final(events)
    assert (last["event"], last["result"]) == ("finished", "PREEMPTED")
    assert last["userdata"]["was_preempted"] is True


@pytest.mark.parametrize("kind", ["smdl run", "executor"])
def test_a_second_signal_stops_at_once_after_the_final_event(tmp_path, kind):
    proc, events = start(tmp_path, kind, "IgnoresPreemption", {"duration_s": 120})
    proc.send_signal(signal.SIGTERM)
    said = ""
    while "preempting" not in said:  # the first signal was handled: the second one is counted after it
        line = proc.stderr.readline()
        assert line, "the process ended before it said it was preempting"
        said += line
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    err = said + err
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    last = final(events)
    assert (last["event"], last["result"], last["message"]) == ("finished", "PREEMPTED", "interrupted in state `ONLY`")


def test_ctrl_c_before_the_run_starts_exits_130(tmp_path):
    """A real SIGINT while the spec is being loaded (before any state runs)."""
    spec = tmp_path / "m.toml"
    spec.write_text(single_state("Returns"), encoding="utf-8")
    script = (
        "import os, signal, sys\n"
        "import smdl.cli.common as common\n"
        "loading = common.load_valid\n"
        "def interrupted(*args, **kwargs):\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    return loading(*args, **kwargs)\n"
        "common.load_valid = interrupted\n"
        "from smdl.entry import main\n"
        "main(sys.argv[1:])\n"
    )
    # the child acts on SIGINT as in a terminal even when this suite was started with it ignored
    # (in the background by a shell without job control), which every child would inherit
    proc = subprocess.run([sys.executable, "-c", script, "run", str(spec), "--path", str(TESTS)],
                          capture_output=True, text=True, env=ENV, timeout=60,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.returncode == 130, proc.stderr
    assert "Aborted!" not in proc.stderr and "Traceback" not in proc.stderr
    assert "interrupted" in proc.stderr


@pytest.mark.slow  # waits out the 5 s a process gives the threads its states left running
@pytest.mark.parametrize("kind", ["smdl run", "executor"])
def test_a_thread_left_running_does_not_keep_the_process_alive(tmp_path, kind):
    spec, _ = spec_for(tmp_path, "LeavesThread")
    events = tmp_path / "e.jsonl"
    proc = subprocess.run([*command(tmp_path, kind, spec), "--events", str(events)], capture_output=True, text=True,
                          env=ENV, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "FINISHED" in proc.stderr
    assert "1 thread(s) a state started still run (`left-running`)" in proc.stderr
    assert final(events)["result"] == "FINISHED"


@pytest.mark.parametrize("kind", ["smdl run", "executor"])
def test_a_thread_that_ends_soon_is_waited_for(tmp_path, kind):
    spec, _ = spec_for(tmp_path, "LeavesThread", {"hold_s": 0.2})
    proc = subprocess.run(command(tmp_path, kind, spec), capture_output=True, text=True, env=ENV, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "thread(s)" not in proc.stderr


def test_threads_running_before_the_run_are_not_its_own(tmp_path):
    """In a process that already runs threads (an application embedding smdl, a test runner),
    ``smdl run`` waits only for the threads its run started."""
    import threading

    from click.testing import CliRunner

    from smdl.cli import cli
    from smdl.runtime.driver import leftover_threads, running_threads

    release = threading.Event()
    other = threading.Thread(target=release.wait, name="started-before", daemon=False)
    other.start()
    try:
        before = running_threads()
        assert other in leftover_threads() and other not in leftover_threads(before)
        spec = tmp_path / "m.toml"
        spec.write_text(single_state("Returns"), encoding="utf-8")
        result = CliRunner().invoke(cli, ["run", str(spec), "--path", str(TESTS)], catch_exceptions=False)
        assert result.exit_code == 0, result.stderr
        assert "thread(s)" not in result.stderr
    finally:
        release.set()
        other.join()


@pytest.mark.parametrize("argv", [["render", "diagram", "-f", "dot"], ["export", "scxml"], ["validate", "-f", "json"]])
def test_ctrl_c_in_any_other_command_exits_130_with_one_line(tmp_path, argv):
    """A real SIGINT while another command loads its spec: one line and 130, not "Aborted!" and exit 1."""
    spec = tmp_path / "m.toml"
    spec.write_text(single_state("Returns"), encoding="utf-8")
    script = (
        "import os, signal, sys\n"
        "import smdl.validate as service\n"
        "validate = service.Session.validate\n"
        "def interrupted(*args, **kwargs):\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    return validate(*args, **kwargs)\n"
        "service.Session.validate = interrupted\n"
        "from smdl.entry import main\n"
        "main(sys.argv[1:])\n"
    )
    # as above: Ctrl-C acts as in a terminal even when this suite runs with SIGINT ignored
    proc = subprocess.run([sys.executable, "-c", script, *argv, str(spec)],
                          capture_output=True, text=True, env=ENV, timeout=60,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.returncode == 130, proc.stderr
    assert "Aborted!" not in proc.stderr and "Traceback" not in proc.stderr
    assert re.fullmatch(r"smdl( [a-z]+)?: interrupted", proc.stderr.strip().splitlines()[-1]), proc.stderr
