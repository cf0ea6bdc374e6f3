"""Statistics per machine (issue 14): the numbers of ``GET /api/machines/{sm_id}/stats`` and of
``smdl runs coverage``, computed once in :mod:`smdl.store.stats` from stored events."""

from __future__ import annotations

import json
import statistics

import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.store import open_store
from smdl.store.stats import machine_stats, quantile, spread, structure

STRUCTURE = [{"source": "A", "target": "A", "name": "again"}, {"source": "A", "target": "B", "name": "next"},
             {"source": "B", "target": "DONE", "name": "next"}, {"source": "B", "target": "FAILED", "name": "lost"}]


def run_lines(run_id: str, steps, result="FINISHED", sm_id="m", machines=None):
    """The JSON lines of one run taking ``steps`` ``(state or path, outcome, target, seconds)``."""
    started = {"event": "started", "seq": 0, "stamp": 100.0, "run_id": run_id, "sm_id": sm_id, "initial": "A",
               "transitions": STRUCTURE}
    if machines is not None:
        started["machines"] = machines
    lines = [started]
    for number, (where, outcome, target, seconds) in enumerate(steps, 1):
        event = {"event": "transition", "seq": number, "stamp": 100.0 + number, "outcome": outcome,
                 "target": target, "duration_s": seconds}
        if isinstance(where, list):
            event.update(state=where[-1], path=where, machine="inner")
        else:
            event["state"] = where
        lines.append(event)
    lines.append({"event": "finished", "seq": len(lines), "stamp": 200.0, "run_id": run_id, "sm_id": sm_id,
                  "state": "B", "outcome": "DONE", "result": result, "duration_s": 1.0, "message": "",
                  "userdata": {}})
    return [json.dumps(line) for line in lines]


@pytest.fixture
def store(tmp_path):
    with open_store(str(tmp_path / "runs.db")) as opened:
        yield opened


def test_per_state_entries_outcomes_and_durations(store):
    store.ingest(run_lines("r1", [("A", "again", "A", 1.0), ("A", "again", "A", 3.0), ("A", "next", "B", 2.0),
                                  ("B", "next", "DONE", 0.5)]), "bot")
    store.ingest(run_lines("r2", [("A", "next", "B", 4.0), ("B", "lost", "FAILED", 0.25)], result="FAILED"), "bot")
    told = machine_stats(store, "m").as_json()
    assert told["runs"] == 2
    assert told["results"] == {"FINISHED": 1, "FAILED": 1}
    states = {state["name"]: state for state in told["states"]}
    assert states["A"]["entries"] == 4
    assert states["A"]["outcomes"] == [{"outcome": "again", "count": 2}, {"outcome": "next", "count": 2}]
    assert states["A"]["duration_s"] == {"count": 4, "min": 1.0, "q1": 1.75, "median": 2.5, "q3": 3.25,
                                         "p90": 3.7, "max": 4.0}
    assert states["B"]["duration_s"]["max"] == 0.5
    assert {(t["source"], t["name"]): t["taken"] for t in told["transitions"]} == {
        ("A", "again"): 2, ("A", "next"): 2, ("B", "next"): 1, ("B", "lost"): 1}


def test_transitions_never_taken_are_listed_with_zero(store):
    store.ingest(run_lines("r1", [("A", "next", "B", 1.0), ("B", "next", "DONE", 1.0)]), "bot")
    taken = {(t["source"], t["name"]): t["taken"] for t in machine_stats(store, "m").transitions()}
    assert taken == {("A", "again"): 0, ("A", "next"): 1, ("B", "next"): 1, ("B", "lost"): 0}


def test_other_machines_and_odd_values_do_not_count(store):
    store.ingest(run_lines("r1", [("A", "next", "B", 1.0)], sm_id="other"), "bot")
    store.ingest(run_lines("r2", [("A", None, None, True), ("A", "next", "B", "slow")]), "bot")
    told = machine_stats(store, "m").as_json()
    assert told["runs"] == 1
    (state,) = told["states"]
    assert state["outcomes"] == [{"outcome": None, "count": 1}, {"outcome": "next", "count": 1}]
    assert state["duration_s"] is None  # neither True nor a text is a duration


def test_nested_states_are_counted_by_path(store):
    machines = {"": STRUCTURE, "A": [{"source": "IN", "target": "OK", "name": "done"}]}
    store.ingest(run_lines("r1", [(["A", "IN"], "done", "OK", 1.0), ("A", "next", "B", 2.0)], machines=machines),
                 "bot")
    told = machine_stats(store, "m").as_json()
    assert [state["name"] for state in told["states"]] == ["A/IN", "A"]
    nested = [t for t in told["transitions"] if t["machine"] == "A"]
    assert nested == [{"machine": "A", "source": "IN", "name": "done", "target": "OK", "path": ["A", "IN"],
                       "taken": 1}]


def test_structure_of_a_damaged_started_event_is_empty():
    assert structure("{not json") == {(): []}
    assert structure(json.dumps({"transitions": [{"source": 1}], "machines": {"": "x"}})) == {(): []}


@settings(max_examples=examples(200), deadline=None)
@given(st.lists(st.floats(min_value=0, max_value=1e6, allow_nan=False), min_size=1, max_size=50))
def test_spread_agrees_with_the_standard_library(values):
    told = spread(values)
    assert told["min"] == min(values) and told["max"] == max(values)
    assert told["median"] == pytest.approx(statistics.median(values), rel=1e-9, abs=1e-9)
    if len(values) > 1:
        q1, _, q3 = statistics.quantiles(values, n=4, method="inclusive")
        assert told["q1"] == pytest.approx(q1, rel=1e-9, abs=1e-6)
        assert told["q3"] == pytest.approx(q3, rel=1e-9, abs=1e-6)
    assert told["min"] <= told["q1"] <= told["median"] <= told["q3"] <= told["p90"] <= told["max"]


def test_quantile_of_one_value_is_that_value():
    assert quantile([2.5], 0.9) == 2.5
    assert spread([]) is None
