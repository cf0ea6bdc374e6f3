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


# A YAML state described twice (mas_execution_manager's loader merged the later description
# into the first), and a transition and an argument given twice (the loader kept the later).
TWICE = """\
sm_id: demo
states: [A, B]
outcomes: [DONE, FAILED]
state_descriptions:
    - state:
        name: A
        state_module_name: states.a
        state_class_name: First
        transitions:
            - transition:
                name: done
                state: B
            - transition:
                name: failed
                state: FAILED
        arguments:
            - argument:
                name: speed
                value: 1
            - argument:
                name: kept
                value: yes
    - state:
        name: B
        state_module_name: states.b
        state_class_name: B
        transitions:
            - transition:
                name: done
                state: DONE
            - transition:
                name: done
                state: FAILED
    - state:
        name: A
        state_class_name: Second
        transitions:
            - transition:
                name: failed
                state: B
        arguments:
            - argument:
                name: speed
                value: 2
            - argument:
                name: speed
                value: 3
"""


def test_a_state_described_twice_is_merged_as_the_loader_did(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(TWICE, encoding="utf-8")
    result = validate_path(str(path))
    twice = sorted((d.line, d.message) for d in result.diagnostics if d.code == "SM110")
    assert [line for line, _ in twice] == [32, 35, 46]
    assert twice[1][1].startswith("State `A` is described twice (first at line 6); this description is merged into the first")
    assert twice[0][1] == "Transition `done` of state `B` is given twice; this one is used, as the original loader did"
    a, b = result.spec.descriptions["A"], result.spec.descriptions["B"]
    assert (a.module, a.class_name, a.initial) == ("states.a", "Second", True)
    assert a.transitions == {"done": "B", "failed": "B"}
    assert a.arguments == {"speed": 3, "kept": True}
    assert b.transitions == {"done": "FAILED"}
    assert list(result.spec.descriptions) == ["A", "B"]
    spec, warnings, errors = legacy_spec(result)
    assert errors == [] and spec.descriptions["A"].class_name == "Second"
    assert [w.split(":")[0] for w in warnings] == ["line 32", "line 35", "line 46"]


def test_a_state_described_twice_points_where_the_used_value_is(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(TWICE.replace("name: failed\n                state: B", "name: failed\n                state: NOWHERE"),
                    encoding="utf-8")
    (undefined,) = [d for d in validate_path(str(path)).diagnostics if d.code == "SM101"]
    assert (undefined.line, undefined.column) == (40, 24)  # in the later description, whose target is used


def test_legacy_runs_the_merged_description(tmp_path):
    import subprocess
    import sys

    (tmp_path / "states").mkdir()
    (tmp_path / "states" / "a.py").write_text(
        "from smdl import State\n\n"
        "class First(State):\n    outcomes = ('done', 'failed')\n"
        "    def __init__(self, speed=0, **kwargs):\n        self.speed = speed\n"
        "    def execute(self, userdata):\n        return 'failed'\n\n"
        "class Second(State):\n    outcomes = ('done', 'failed')\n"
        "    def __init__(self, speed=0, kept=False, **kwargs):\n        self.speed, self.kept = speed, kept\n"
        "    def execute(self, userdata):\n        return 'done' if (self.speed, self.kept) == (3, True) else 'failed'\n",
        encoding="utf-8")
    (tmp_path / "states" / "b.py").write_text(
        "from smdl import State\n\nclass B(State):\n    outcomes = ('done',)\n"
        "    def execute(self, userdata):\n        return 'done'\n", encoding="utf-8")
    (tmp_path / "twice.yaml").write_text(TWICE, encoding="utf-8")
    plain = subprocess.run([sys.executable, "-m", "smdl", "run", "twice.yaml"], cwd=tmp_path, capture_output=True, text=True)
    assert plain.returncode == 2 and "SM110" in plain.stderr + plain.stdout
    legacy = subprocess.run([sys.executable, "-m", "smdl", "run", "--legacy", "twice.yaml"], cwd=tmp_path,
                            capture_output=True, text=True)
    # B's `done` given twice: the later, FAILED, is what the loader used
    assert legacy.returncode == 1, legacy.stderr
    assert "demo: FAILED with outcome `FAILED` after 2 state(s)" in legacy.stderr
    assert "smdl: warning: line 35: state `A` is described twice" in legacy.stderr
