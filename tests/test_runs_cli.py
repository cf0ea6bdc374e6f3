"""``smdl runs list|show|import|prune|coverage`` (issue 14): real commands on tmp stores."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from store_support import SPEC

from smdl.store import open_store

TESTS = Path(__file__).parent


def smdl(*args):
    return subprocess.run([sys.executable, "-m", "smdl", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def as_stored(url, lines):
    """Lines as a store gives them back: SQLite keeps the text, PostgreSQL's JSONB the JSON object."""
    return [json.loads(text) for text in lines] if str(url).startswith("postgresql") else lines


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "counter.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture
def events(spec, tmp_path):
    """An events file of one whole run (no store)."""
    path = tmp_path / "run.jsonl"
    done = smdl("run", spec, "--path", TESTS, "--events", path, "-q")
    assert done.returncode == 0, done.stderr
    return path


def test_import_is_idempotent(events, tmp_path, store_url):
    db = store_url
    first = smdl("runs", "import", events, "--store", db, "--robot", "bot")
    assert first.returncode == 0, first.stderr
    assert first.stdout == f"{events}: 9 stored, 0 already stored, 0 conflicting, 0 rejected\n"
    again = smdl("runs", "import", events, "--store", db, "--robot", "bot", "--format", "json")
    assert again.returncode == 0
    assert json.loads(again.stdout) == [{"file": str(events), "stored": 0, "duplicates": 9, "conflicts": 0,
                                         "rejected": []}]
    with open_store(str(db)) as store:
        (row,) = store.runs()
        assert as_stored(db, [body for _, body in store.events(row.run_id)]) == as_stored(db, events.read_text().splitlines())


def test_import_reports_bad_lines_and_keeps_the_good_ones(events, tmp_path, store_url):
    lines = events.read_text().splitlines()
    damaged = tmp_path / "damaged.jsonl"
    damaged.write_text("\n".join([lines[0], "{not json", *lines[1:4], '{"event": "x"}']) + "\n")
    done = smdl("runs", "import", damaged, "--store", store_url)
    assert done.returncode == 1
    assert f"{damaged}:2: rejected: not JSON" in done.stdout
    assert f"{damaged}:6: rejected: no `seq`" in done.stdout
    assert "4 stored" in done.stdout


def test_import_of_a_missing_file_is_exit_2(tmp_path):
    done = smdl("runs", "import", tmp_path / "nope.jsonl", "--store", tmp_path / "runs.db")
    assert done.returncode == 2 and "cannot read" in done.stderr and "Traceback" not in done.stderr


def test_list_and_show(events, spec, tmp_path, store_url):
    db = store_url
    smdl("runs", "import", events, "--store", db, "--robot", "bot")
    listed = smdl("runs", "list", "--store", db, "--format", "json")
    (row,) = json.loads(listed.stdout)
    assert (row["robot"], row["sm_id"], row["result"], row["outcome"], row["last_seq"]) == (
        "bot", "counter", "FINISHED", "DONE", 8)
    text = smdl("runs", "list", "--store", db)
    assert text.stdout.startswith(row["run_id"]) and "bot  counter  FINISHED `DONE`" in text.stdout
    assert smdl("runs", "list", "--store", db, "--robot", "other").stdout == "no runs stored\n"
    shown = json.loads(smdl("runs", "show", row["run_id"], "--store", db, "--format", "json").stdout)
    assert shown["trace"] == ["A", "A", "A", "GATE", "C", "C", "C"]
    assert set(shown["seconds_per_state"]) == {"A", "GATE", "C"} and shown["missing"] == []
    printed = smdl("runs", "show", "last", "--store", db, "--events").stdout
    assert printed.endswith("\n") and as_stored(db, printed.splitlines()) == as_stored(db, events.read_text().splitlines())
    told = smdl("runs", "show", "last", "--store", db).stdout
    assert "result    FINISHED with outcome `DONE`" in told and "trace: A -> A -> A -> GATE -> C -> C -> C" in told


def test_show_names_missing_events(events, tmp_path, store_url):
    lines = events.read_text().splitlines()
    holed = tmp_path / "holed.jsonl"
    holed.write_text("\n".join(lines[:3] + lines[5:]) + "\n")
    db = store_url
    smdl("runs", "import", holed, "--store", db)
    assert "events 3-4 missing" in smdl("runs", "show", "last", "--store", db).stdout


def test_show_of_an_unknown_run_is_exit_2(tmp_path, store_url):
    done = smdl("runs", "show", "nope", "--store", store_url)
    assert done.returncode == 2 and "no run 'nope'" in done.stderr


def test_list_of_a_damaged_store_is_a_clear_error(tmp_path):
    db = tmp_path / "runs.db"
    db.write_bytes(b"\x00garbage" * 300)
    done = smdl("runs", "list", "--store", db)
    assert done.returncode == 2 and "not a SQLite database" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize(("since", "count"), [("2000-01-01", 1), ("2999-01-01", 0), ("0", 1)])
def test_list_since(events, tmp_path, since, count, store_url):
    db = store_url
    smdl("runs", "import", events, "--store", db)
    assert len(json.loads(smdl("runs", "list", "--store", db, "--since", since, "--format", "json").stdout)) == count


def test_a_bad_since_is_a_usage_error(tmp_path):
    done = smdl("runs", "list", "--store", tmp_path / "runs.db", "--since", "last tuesday")
    assert done.returncode == 2 and "ISO 8601" in done.stderr


def test_prune(events, tmp_path, store_url):
    db = store_url
    smdl("runs", "import", events, "--store", db)
    assert smdl("runs", "prune", "--store", db).returncode == 2
    assert smdl("runs", "prune", "--store", db, "--older-than", "1").stdout == "deleted 0 run(s)\n"
    assert smdl("runs", "prune", "--store", db, "--older-than", "0", "--keep-runs", "1").stdout == "deleted 0 run(s)\n"
    assert smdl("runs", "prune", "--store", db, "--older-than", "0").stdout == "deleted 1 run(s)\n"
    assert smdl("runs", "list", "--store", db).stdout == "no runs stored\n"


def test_coverage(events, spec, tmp_path, store_url):
    db = store_url
    smdl("runs", "import", events, "--store", db)
    text = smdl("runs", "coverage", spec, "--store", db)
    assert text.returncode == 0, text.stderr
    assert text.stdout.splitlines() == [
        "counter: 5 of 5 transition(s) taken in 1 stored run(s)",
        "     2  A --again--> A", "     1  A --next--> GATE", "     1  GATE --next--> C",
        "     2  C --again--> C", "     1  C --next--> DONE"]
    data = json.loads(smdl("runs", "coverage", spec, "--store", db, "--format", "json").stdout)
    assert {(e["source"], e["name"]): e["taken"] for e in data["edges"]} == {
        ("A", "again"): 2, ("A", "next"): 1, ("GATE", "next"): 1, ("C", "again"): 2, ("C", "next"): 1}


def test_coverage_names_transitions_never_taken(spec, tmp_path, store_url):
    db = store_url
    text = smdl("runs", "coverage", spec, "--store", db).stdout
    assert text.splitlines()[0] == "counter: 0 of 5 transition(s) taken in 0 stored run(s)"
    assert "never  GATE --next--> C" in text


def test_runs_list_help_shows_the_default_store(tmp_path):
    done = subprocess.run([sys.executable, "-m", "smdl", "runs", "list", "--help"], capture_output=True, text=True,
                          env={**os.environ, "XDG_DATA_HOME": str(tmp_path / "data")}, timeout=60)
    flat = "".join(done.stdout.split())  # the help text is wrapped: compare without white space
    assert "".join(str(tmp_path / "data" / "smdl" / "runs.db").split()) in flat
