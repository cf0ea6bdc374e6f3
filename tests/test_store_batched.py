"""The SQLite store ingests a batch with a few statements per run (issue 14: ingest over HTTP >= 0.3x a raw
``executemany``); whatever the lines, the outcome is the one of storing them one line at a time."""

from __future__ import annotations

import json

from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.store import open_store

RUN_IDS = ["r1", "r2", "r3"]


def event_line(kind: str, run_id: str | None, seq: int, target: str, variant: int) -> str:
    event: dict = {"event": kind, "seq": seq, "stamp": 100.0 + seq + variant / 10}
    if kind == "started":
        event.update(run_id=run_id, sm_id="M", initial="A", transitions=[])
    elif kind == "finished":
        event.update(run_id=run_id, sm_id="M", state=target, outcome="DONE", result="FINISHED" if variant else "FAILED")
    elif kind == "transition":
        event.update(state="A", outcome="ok", target=target)
        if run_id is not None:
            event["run_id"] = run_id
    else:
        event.update(state=target, message="m")
        if run_id is not None:
            event["run_id"] = run_id
    return json.dumps(event)


lines_strategy = st.lists(
    st.one_of(
        st.builds(event_line, st.sampled_from(["started", "transition", "finished", "warning"]),
                  st.sampled_from([*RUN_IDS, None]), st.integers(0, 6), st.sampled_from(["A", "B", "C"]),
                  st.integers(0, 1)),
        st.sampled_from(["{bad", "[]", ""]),
    ),
    max_size=25,
)


def snapshot(store) -> tuple:
    runs = [row.as_json() | {"started_event": row.started_event} for row in store.runs()]
    events = {row.run_id: store.events(row.run_id) for row in store.runs()}
    return runs, events


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(batches=st.lists(st.tuples(lines_strategy, st.sampled_from(["bot", "other"]), st.sampled_from([None, "r1"])),
                        min_size=1, max_size=4))
def test_a_batch_stores_what_one_line_at_a_time_stores(tmp_path_factory, batches):
    folder = tmp_path_factory.mktemp("batched")
    with open_store(str(folder / "batch.db")) as batched, open_store(str(folder / "lines.db")) as single:
        for lines, robot, run_id in batches:
            together = batched.ingest(lines, robot, run_id=run_id)
            counts = [0, 0, 0]
            rejected = []
            current = run_id
            for number, line in enumerate(lines, 1):  # one line at a time, its run carried as the store would
                try:
                    event = json.loads(line)
                except ValueError:
                    event = None
                owner = event.get("run_id") if isinstance(event, dict) and event.get("run_id") else current
                if isinstance(event, dict) and event.get("event") == "started":
                    current = owner
                report = single.ingest([line], robot, run_id=owner)
                counts[0] += report.stored
                counts[1] += report.duplicates
                counts[2] += report.conflicts
                rejected += [(number, why) for _, why in report.rejected]
            assert (together.stored, together.duplicates, together.conflicts) == tuple(counts)
            assert together.rejected == rejected
            assert sum(len(seqs) for seqs in together.keys.values()) == together.stored
        assert snapshot(batched) == snapshot(single)
