"""A real ``smdl monitor`` process and real ``smdl run --monitor`` processes (issue 14).

The robots run scripted fake states (tests/store_support); nothing here depends on timing:
each wait has a deadline far above what it needs.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
httpx = pytest.importorskip("httpx")

from monitor_support import MonitorProcess, get_json, wait_for  # noqa: E402
from store_support import SPEC  # noqa: E402

from smdl.store import open_store  # noqa: E402

TESTS = Path(__file__).parent
TOKEN = "a-token-long-enough-for-the-monitor"


def smdl(*args, env=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "smdl", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def robot(spec, url, name, *more, env=None):
    return smdl("run", spec, "--path", TESTS, "--monitor", url, "--robot", name, "-q", *more, env=env)


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "counter.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def monitor(tmp_path_factory):
    folder = tmp_path_factory.mktemp("monitor")
    with MonitorProcess("--store", str(folder / "runs.db")) as process:
        yield process


def stored_lines(url, run_id, headers=None):
    return [json.dumps(e, ensure_ascii=False) for e in get_json(f"{url}/api/runs/{run_id}/events", headers)]


def file_events(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines()]


def test_a_run_sent_to_a_real_monitor_is_stored_whole(monitor, spec, tmp_path):
    events = tmp_path / "run.jsonl"
    done = robot(spec, monitor.url, "r-smoke", "--events", events)
    assert done.returncode == 0 and done.stderr == ""
    run_id = file_events(events)[0]["run_id"]
    run = wait_for(lambda: next((r for r in get_json(f"{monitor.url}/api/runs?robot=r-smoke")
                                 if r["finished"] is not None), None), what="the finished run")
    assert (run["run_id"], run["result"], run["outcome"]) == (run_id, "FINISHED", "DONE")
    stored = get_json(f"{monitor.url}/api/runs/{run_id}/events")
    assert stored == file_events(events)  # every event, once, as the file has it


def test_a_run_without_an_events_file_is_sent_whole_too(monitor, spec):
    done = robot(spec, monitor.url, "r-nofile")
    assert done.returncode == 0 and done.stderr == ""
    (run,) = get_json(f"{monitor.url}/api/runs?robot=r-nofile")
    events = get_json(f"{monitor.url}/api/runs/{run['run_id']}/events")
    assert [e["seq"] for e in events] == list(range(run["last_seq"] + 1))
    assert events[-1]["event"] == "finished" and run["result"] == "FINISHED"


def test_smdl_monitor_in_the_environment_is_the_default(monitor, spec):
    done = smdl("run", spec, "--path", TESTS, "--robot", "r-env", "-q", env={"SMDL_MONITOR": monitor.url})
    assert done.returncode == 0, done.stderr
    assert [r["robot"] for r in get_json(f"{monitor.url}/api/runs?robot=r-env")] == ["r-env"]


def test_a_generated_executor_sends_to_the_monitor_too(monitor, spec, tmp_path):
    executor = tmp_path / "counter_executor.py"
    made = smdl("generate", "executor", spec, "-o", executor)
    assert made.returncode == 0, made.stderr
    done = subprocess.run([sys.executable, str(executor), "--path", str(TESTS), "--monitor", monitor.url,
                           "--robot", "r-exec", "-q"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stderr == ""
    (run,) = get_json(f"{monitor.url}/api/runs?robot=r-exec")
    assert run["result"] == "FINISHED" and run["sm_id"] == "counter"


def test_a_monitor_down_at_the_start_changes_nothing_and_is_said_once(spec, tmp_path):
    with socket.socket() as sock:  # a port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    events = tmp_path / "run.jsonl"
    alone = smdl("run", spec, "--path", TESTS, "-q", "--events", tmp_path / "alone.jsonl")
    done = robot(spec, f"http://127.0.0.1:{port}", "r-down", "--events", events)
    assert done.returncode == alone.returncode == 0
    assert done.stderr.count("could not be sent") == 1 and done.stderr.count("\n") == 1
    assert f"smdl runs import {events}" in done.stderr
    assert len(file_events(events)) == len(file_events(tmp_path / "alone.jsonl"))  # the file is whole
    db = tmp_path / "later.db"
    imported = smdl("runs", "import", events, "--store", db, "--robot", "r-down")
    assert imported.returncode == 0, imported.stderr
    with open_store(str(db)) as store:
        (row,) = store.runs()
        assert [json.loads(b) for _, b in store.events(row.run_id)] == file_events(events)


def test_a_run_that_errs_keeps_its_exit_code_with_a_monitor_down(spec, tmp_path):
    alone = smdl("run", spec, "--path", TESTS, "-q", "--set", "A.every=\"x\"")  # n % "x": the state raises
    down = robot(spec, "http://127.0.0.1:9", "r-fail", "--set", "A.every=\"x\"")
    assert alone.returncode == down.returncode == 3


def test_a_refused_token_changes_nothing_and_is_said_once(tmp_path, spec):
    token = tmp_path / "token"
    token.write_text(TOKEN + "\n")
    token.chmod(0o600)
    wrong = tmp_path / "wrong"
    wrong.write_text("not-the-token\n")
    with MonitorProcess("--store", str(tmp_path / "runs.db"), "--token-file", str(token)) as process:
        refused = robot(spec, process.url, "r-token", "--token-file", wrong, "--events", tmp_path / "e.jsonl")
        assert refused.returncode == 0
        assert refused.stderr.count("refused the token") == 1 and refused.stderr.count("\n") == 1
        headers = {"Authorization": f"Bearer {TOKEN}"}
        assert get_json(f"{process.url}/api/runs", headers) == []
        accepted = robot(spec, process.url, "r-token", env={"SMDL_TOKEN_FILE": str(token)})
        assert accepted.returncode == 0 and accepted.stderr == ""
        assert [r["result"] for r in get_json(f"{process.url}/api/runs", headers)] == ["FINISHED"]


@pytest.mark.parametrize("url, why", [
    ("localhost:8765", "expected the monitor's address"),
    ("ftp://host", "expected the monitor's address"),
    ("http://host:99999", "port"),
    ("http://user:pw@host:1", "token goes in --token-file"),
])
def test_a_monitor_url_that_is_not_one_is_a_usage_error(spec, url, why):
    done = robot(spec, url, "r")
    assert done.returncode == 2 and why in done.stderr and "Traceback" not in done.stderr


def test_an_unreadable_token_file_is_a_usage_error(spec, tmp_path):
    done = robot(spec, "http://127.0.0.1:9", "r", "--token-file", tmp_path / "absent")
    assert done.returncode == 2 and "--token-file" in done.stderr and "cannot read it" in done.stderr


# -- the monitor's own command line ------------------------------------------------------------------


def test_a_non_loopback_host_without_a_token_is_refused(tmp_path):
    done = smdl("monitor", "--store", tmp_path / "runs.db", "--host", "0.0.0.0", "--port", "0")
    assert done.returncode == 2 and "needs --token-file" in done.stderr


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1"])
def test_loopback_hosts_need_no_token(host):
    from smdl.cli.monitor import is_loopback

    assert is_loopback(host)


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.5", "::", "robot.lab", "example.com"])
def test_other_hosts_are_not_loopback(host):
    from smdl.cli.monitor import is_loopback

    assert not is_loopback(host)


def test_the_missing_extra_is_named_with_how_to_install_it(tmp_path):
    fake = tmp_path / "hide" / "starlette"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('hidden by the test')\n")
    done = smdl("monitor", "--store", tmp_path / "runs.db", "--port", "0",
                env={"PYTHONPATH": os.pathsep.join([str(tmp_path / "hide"), os.environ.get("PYTHONPATH", "")])})
    assert done.returncode == 2
    assert "pip install 'smdl-robot[monitor]'" in done.stderr and "starlette" in done.stderr


@pytest.mark.parametrize("content, why", [("", "is empty"), ("two words\n", "no space")])
def test_a_bad_token_file_stops_the_monitor(tmp_path, content, why):
    token = tmp_path / "token"
    token.write_text(content)
    done = smdl("monitor", "--store", tmp_path / "runs.db", "--port", "0", "--token-file", token)
    assert done.returncode == 2 and why in done.stderr


def test_a_port_in_use_is_a_usage_error(tmp_path, monitor):
    done = smdl("monitor", "--store", tmp_path / "runs.db", "--port", monitor.port)
    assert done.returncode == 2 and "cannot listen" in done.stderr


def test_a_store_that_cannot_be_opened_is_a_usage_error(tmp_path):
    bad = tmp_path / "not.db"
    bad.write_text("this is no database" * 100)
    done = smdl("monitor", "--store", bad, "--port", "0")
    assert done.returncode == 2 and "not a SQLite database" in done.stderr


def test_keep_runs_needs_retention(tmp_path):
    done = smdl("monitor", "--store", tmp_path / "runs.db", "--keep-runs", "3")
    assert done.returncode == 2 and "--retention-days" in done.stderr


def test_watch_of_a_path_whose_folder_is_absent_is_a_usage_error(tmp_path):
    done = smdl("monitor", "--store", tmp_path / "runs.db", "--watch", tmp_path / "no" / "such.jsonl")
    assert done.returncode == 2 and "--watch" in done.stderr


def test_the_monitor_tails_a_watched_folder(tmp_path, spec):
    folder = tmp_path / "events"
    folder.mkdir()
    with MonitorProcess("--store", str(tmp_path / "runs.db"), "--watch", str(folder),
                        "--watch-robot", "lab-pc") as process:
        done = smdl("run", spec, "--path", TESTS, "-q", "--events", folder / "run.jsonl")
        assert done.returncode == 0
        run = wait_for(lambda: next((r for r in get_json(f"{process.url}/api/runs") if r["finished"]), None),
                       what="the watched run")
        assert run["robot"] == "lab-pc"
        assert get_json(f"{process.url}/api/runs/{run['run_id']}/events") == file_events(folder / "run.jsonl")


def test_retention_prunes_at_start(tmp_path):
    db = tmp_path / "runs.db"
    with open_store(str(db)) as store:
        store.ingest([json.dumps({"event": "started", "seq": 0, "stamp": 1000.0, "run_id": "old", "sm_id": "M",
                                  "initial": "A", "transitions": []}),
                      json.dumps({"event": "finished", "seq": 1, "stamp": 1001.0, "run_id": "old", "sm_id": "M",
                                  "result": "FINISHED", "outcome": "DONE"})], "bot")
    with MonitorProcess("--store", str(db), "--retention-days", "1") as process:
        wait_for(lambda: get_json(f"{process.url}/api/runs") == [], what="the old run pruned")


@pytest.mark.slow
def test_kill_9_of_the_monitor_while_8_robots_send_then_import_stores_every_event_once(tmp_path, spec):
    from store_support.states import fifo

    db = tmp_path / "runs.db"
    robots = 8
    first = MonitorProcess("--store", str(db))
    port = first.port
    procs, files, gates = [], [], []
    try:
        for index in range(robots):
            signal_path, wait_path = fifo(tmp_path / f"in{index}"), fifo(tmp_path / f"go{index}")
            events = tmp_path / f"robot{index}.jsonl"
            files.append(events)
            gates.append((signal_path, wait_path))
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "-q", "--robot", f"r{index}",
                 "--monitor", first.url, "--events", str(events), "--set", "A.every=3000", "--set", "C.every=3000",
                 "--set", f'GATE.signal="{signal_path}"', "--set", f'GATE.wait="{wait_path}"'],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
        for signal_path, _ in gates:  # every robot is in GATE: its first 3,000 steps are behind it
            with open(signal_path) as pipe:
                assert pipe.read().startswith("in ")
        wait_for(lambda: get_json(f"{first.url}/healthz")["stored"] > 0, what="the first events stored")
        for _, wait_path in gates:  # the robots go on sending their next 3,000 steps ...
            with open(wait_path, "w"):
                pass
        first.kill()  # ... to a monitor killed with SIGKILL
        with MonitorProcess("--store", str(db), "--port", str(port)) as second:  # restarted on the same port
            assert second.port == port
            for proc in procs:
                proc.wait(300)
                assert proc.returncode == 0, proc.stderr.read()
            said = [proc.stderr.read() for proc in procs]
            assert all(text.count("\n") <= 1 for text in said)  # at most one line each: what was not sent
        for index, events in enumerate(files):  # what the queues could not deliver comes from the files
            imported = smdl("runs", "import", events, "--store", db, "--robot", f"r{index}")
            assert imported.returncode == 0, imported.stderr
        with open_store(str(db)) as store:
            runs = store.runs()
            assert len(runs) == robots
            for index, events in enumerate(files):
                written = file_events(events)
                (row,) = [r for r in runs if r.run_id == written[0]["run_id"]]
                assert row.robot == f"r{index}" and row.result == "FINISHED"
                assert [json.loads(b) for _, b in store.events(row.run_id)] == written  # every event, once
                assert store.gaps(row.run_id) == []
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait(30)
        first.stop()
