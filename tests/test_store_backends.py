"""The two store backends agree (issue 14): the same batches of event lines, ingested into a SQLite
and a PostgreSQL store, give the same reports, runs rows, events (as JSON) and gaps.

A differential property test over random batches of a small world (two runs, two robots, a
few states, seqs that repeat, arrive late or leave gaps, lines without `run_id`, bodies that
differ for one seq, junk), so the set-based PostgreSQL ingest is held to the SQLite store's
line-by-line rules. Slow: a cluster (tests/store_support/postgres.py).
"""

from __future__ import annotations

import json

import pytest
from conftest import examples
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from smdl.store import open_store

pytestmark = pytest.mark.slow

RUNS = ["a", "b"]
STATES = ["A", "B", "C"]


def event_line(kind, seq, run_id, state, target, note, stamp):
    event: dict = {"event": kind, "seq": seq, "stamp": stamp}
    if run_id is not None:
        event["run_id"] = run_id
    if kind == "started":
        event.update(sm_id="M" if note else "N", initial=state, transitions=[])
    elif kind == "transition":
        event.update(state=state, outcome="ok", target=target, duration_s=0.1)
    elif kind == "finished":
        event.update(sm_id="M" if stamp < 500 else "N", outcome="DONE" if note else "FAIL", result="FINISHED" if note else "FAILED",
                     duration_s=1.0, message=None, userdata={})
        if state != "C":  # a finished event may name no state
            event["state"] = state
    else:
        event.update(state=state, data={"note": note})
    return json.dumps(event)


events = st.builds(event_line, st.sampled_from(["started", "transition", "transition", "transition", "finished",
                                                "feedback"]),
                   st.integers(0, 7), st.sampled_from(["a", "a", "b", None]), st.sampled_from(STATES),
                   st.sampled_from([*STATES, None]), st.booleans(),
                   st.floats(0, 1000, allow_nan=False, allow_infinity=False))
junk = st.sampled_from(["{", "[1]", '{"event": "x"}', "", "   "])
lines = st.one_of(events, events, events, junk)
batches = st.lists(st.tuples(st.sampled_from(["bot", "bot", "bot", "other"]), st.lists(lines, max_size=10)),
                   min_size=1, max_size=8)


def picture(store):
    """Everything a reader can see of a store: its runs rows, their events as JSON, their gaps."""
    rows = []
    for row in store.runs():
        facts = row.as_json()
        facts["started_event"] = json.loads(row.started_event)
        rows.append(facts)
    return {"runs": sorted(rows, key=lambda facts: facts["run_id"]),
            "events": {run_id: [(seq, json.loads(body)) for seq, body in store.events(run_id)] for run_id in RUNS},
            "gaps": {run_id: store.gaps(run_id) for run_id in RUNS}}


LATE_STEP = [("bot", [event_line("started", 0, "a", "A", None, True, 1.0), event_line("transition", 5, "a", "A", "B",
                                                                                    True, 2.0)]),
             ("bot", [event_line("transition", 3, "a", "B", "C", True, 3.0)])]  # behind a later step: no move


@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(batches)
@example(LATE_STEP)
def test_sqlite_and_postgresql_stores_agree_on_every_batch(tmp_path_factory, postgres_url, sent):
    folder = tmp_path_factory.mktemp("differential")
    with open_store(str(folder / "runs.db")) as sqlite, open_store(postgres_url) as postgres:
        postgres.conn.execute("TRUNCATE runs, events, checkpoints")
        for robot, batch in sent:
            one, other = sqlite.ingest(batch, robot), postgres.ingest(batch, robot)
            assert one.as_json() == other.as_json(), batch
            assert {run: sorted(seqs) for run, seqs in one.keys.items()} == {
                run: sorted(seqs) for run, seqs in other.keys.items()}, batch
        assert picture(sqlite) == picture(postgres)
