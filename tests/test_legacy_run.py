"""``--legacy``: which errors are forgiven, what replaces them, and what is said."""

from __future__ import annotations

import pytest
from test_run_context import NO_INITIAL

from smdl.validate.legacy import legacy_spec
from smdl.validate.pipeline import validate_path, validate_text


def test_no_initial_state_starts_at_the_first_description_and_the_original_is_unchanged():
    result = validate_text(NO_INITIAL)
    spec, warnings, errors = legacy_spec(result)
    assert errors == [] and spec.initial_state == "A"
    assert result.spec.initial_state is None
    assert warnings == [
        "no state is marked `initial_state`; starting at `A`, the first described, as the original loaders did",
        "state `GHOST` is listed in `states` but never described; the run fails if it is reached",
    ]


def test_other_errors_still_stop_the_run():
    text = NO_INITIAL.replace('transitions = {done = "DONE"}', 'transitions = {done = "NOWHERE"}')
    spec, warnings, errors = legacy_spec(validate_text(text))
    assert spec is None and warnings == []
    assert "SM101" in {d.code for d in errors}


def test_a_valid_spec_has_no_deviation():
    text = NO_INITIAL.replace('transitions = {done = "B"}', 'transitions = {done = "B"}\ninitial_state = true')
    text = text.replace('states = ["A", "B", "GHOST"]', 'states = ["A", "B"]')
    spec, warnings, errors = legacy_spec(validate_text(text))
    assert (spec.initial_state, warnings, errors) == ("A", [], [])


@pytest.mark.parametrize(("name", "initial", "said"), [
    ("nav_dock_ride_undock.toml", "GET_PATH_PLAN_TO_DOCKING_STATION", ["several states are marked"]),
    ("nav_dock_undock.toml", "GET_PATH_PLAN_TO_DOCKING_STATION",
     ["state `GET_PATH_PLAN_TO_HOME` is listed", "state `GO_TO_HOME` is listed"]),
    ("hbrs/elevator_entering.toml.c022", "ENTER_ELEVATOR", ["no state is marked"]),
])
def test_corpus_specs_the_loaders_accepted(corpus_dir, name, initial, said):
    path = corpus_dir / "ropod_experiment_executor" / "config" / "experiment_definitions" / name
    spec, warnings, errors = legacy_spec(validate_path(str(path)))
    assert errors == [] and spec.initial_state == initial
    assert [w[: len(s)] for w, s in zip(warnings, said, strict=True)] == said
