"""The test generator: covering runs, generated suites that pass, fail when the machine changes."""

from __future__ import annotations

import re
import shutil

import networkx as nx
import pytest
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.generate.testgen import composed, files
from smdl.generate.testgen.paths import cover, lower_bounds, outcome_runs
from smdl.validate.pipeline import validate_path, validate_text
from tests.testgen_support.run import counts, pytest_in, taken_transitions
from tests.testgen_support.specs import EXAMPLES, POSTERS, chain_spec, corpus_files, spec_toml


def valid_specs():
    paths = EXAMPLES + corpus_files()
    return [p for p in paths if (r := validate_path(str(p))).errors == 0 and r.spec is not None]


def generate(spec_path, outdir, target="runtime"):
    spec = validate_path(str(spec_path)).spec
    return spec, files.write(composed.plan(spec, str(spec_path), outdir, target))


def coverable(spec):
    return {(s, o, t) for s, o, t in cover(spec).transitions} - set(cover(spec).uncoverable)


def check_runs(spec, result):
    """Every run is a real path from the initial state that ends at its first outcome, or is preempted."""
    for run in result.runs:
        assert run.steps[0].state == spec.initial_state
        for step, nxt in zip(run.steps, run.steps[1:], strict=False):
            assert step.target == nxt.state
        for step in run.steps:
            assert spec.descriptions[step.state].transitions[step.outcome] == step.target
        assert all(step.target in spec.descriptions for step in run.steps[:-1])
        if run.stop is None:
            assert run.outcome in spec.outcomes and run.outcome not in spec.descriptions
        else:  # preempted where no outcome can be reached: right after its last transition
            assert run.outcome is None and run.stop == run.steps[-1].target
            assert not _reaches_an_outcome(spec, run.stop)


def _reaches_an_outcome(spec, state):
    reach = nx.descendants(_graph(spec), state) | {state}
    return any(t not in spec.descriptions for s, _, t in spec.transitions() if s in reach)


@pytest.mark.parametrize("path", valid_specs(), ids=lambda p: p.name)
def test_cover_takes_every_transition(path):
    spec = validate_path(str(path)).spec
    result = cover(spec)
    check_runs(spec, result)
    taken = {tuple(step) for run in result.runs for step in run.steps}
    assert taken == coverable(spec)
    reach = nx.descendants(_graph(spec), spec.initial_state) | {spec.initial_state}
    assert {s.state for s in result.uncoverable} == set(spec.descriptions) - reach
    bounds = lower_bounds(spec)
    assert result.length >= max(bounds.values())


def test_outcome_runs_are_shortest():
    spec = validate_path(str(POSTERS[0])).spec
    runs = outcome_runs(spec)
    assert list(runs) == ["DONE", "FAILED"]
    assert runs["DONE"].trace == ["GO_TO_TABLE", "SCAN_TABLE", "PICK", "PLACE"]
    assert runs["FAILED"].trace == ["GO_TO_TABLE"] and runs["FAILED"].steps[0].outcome == "failed_after_retrying"


@st.composite
def machines(draw):
    """Random valid machines: every state can reach an outcome; some states may be unreachable."""
    n = draw(st.integers(1, 7))
    states = [f"S{i}" for i in range(n)]
    outcomes = ["DONE", "FAILED"][: draw(st.integers(1, 2))]
    transitions = {}
    for i, state in enumerate(states):
        row = {"exit": draw(st.sampled_from(outcomes))} if i == n - 1 or draw(st.booleans()) else {"next": states[i + 1]}
        for k in range(draw(st.integers(0, 3))):
            row[f"o{k}"] = draw(st.sampled_from(states + outcomes))
        if "next" not in row and "exit" not in row:
            row["exit"] = outcomes[0]
        transitions[state] = row
    return spec_toml("random", states, outcomes, transitions)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_cover_of_random_machines(text):
    result = validate_text(text)
    spec = result.spec
    if result.errors:  # a state that only loops among others is a trap (SM108): not our input
        return
    covered = cover(spec)
    check_runs(spec, covered)
    assert {tuple(s) for r in covered.runs for s in r.steps} == coverable(spec)
    reach = nx.descendants(_graph(spec), spec.initial_state) | {spec.initial_state}
    assert {s.state for s in covered.uncoverable} == set(spec.descriptions) - reach
    dist = nx.single_source_shortest_path_length(_graph(spec), spec.initial_state)
    for outcome, run in outcome_runs(spec).items():
        best = min(dist[s] + 1 for s, _, t in spec.transitions() if t == outcome and s in dist)
        assert len(run.steps) == best and run.outcome == outcome


def _graph(spec):
    graph = nx.DiGraph()
    graph.add_nodes_from(spec.descriptions)
    graph.add_edges_from((s, t) for s, _, t in spec.transitions() if t in spec.descriptions)
    return graph


@pytest.mark.slow  # a generated suite per example and corpus spec; pick_and_place's runs by default
def test_generated_suites_of_examples_and_corpus_pass(tmp_path):
    expected = 0
    for i, path in enumerate(valid_specs()):
        folder = tmp_path / f"s{i}"
        folder.mkdir()
        shutil.copy(path, folder / "spec.toml")
        spec, _ = generate(folder / "spec.toml", folder / "tests")
        expected += len(cover(spec).runs) + len(outcome_runs(spec))
    code, output = pytest_in(tmp_path)
    assert code == 0, output
    assert counts(output)["passed"] == expected, output
    assert "failed" not in counts(output)


@pytest.mark.parametrize("path", POSTERS, ids=lambda p: p.stem)
def test_generated_suite_passes_against_generated_executor(tmp_path, path):
    shutil.copy(path, tmp_path / "spec.toml")
    spec, _ = generate(tmp_path / "spec.toml", tmp_path / "tests", target="executor")
    text = files.machine_file(spec, tmp_path / "tests").read_text()
    assert "TARGET = 'executor'" in text and "generated executor" in text
    code, output = pytest_in(tmp_path / "tests")
    assert code == 0, output
    assert counts(output)["passed"] == len(cover(spec).runs) + len(outcome_runs(spec))


def mutants(text):
    """Valid specs that differ from ``text`` in one transition's target."""
    spec = validate_text(text).spec
    names = list(spec.descriptions) + list(spec.outcomes)
    for state, outcome, target in spec.transitions():
        for other in names:
            if other == target:
                continue
            pattern = re.compile(rf'(\[state_descriptions\.{state}\.transitions\][^\[]*?\b{outcome}\s*=\s*)"{target}"', re.DOTALL)
            mutated, n = pattern.subn(rf'\1"{other}"', text, count=1)
            if n and validate_text(mutated).errors == 0:
                yield f"{state}.{outcome}->{other}", mutated
                break


@pytest.mark.slow
@pytest.mark.parametrize("path", POSTERS, ids=lambda p: p.stem)
def test_generated_suite_fails_for_every_changed_transition(tmp_path, path):
    text = path.read_text()
    made = list(mutants(text))
    assert len(made) == len(list(validate_text(text).spec.transitions()))
    for i, (_name, mutated) in enumerate(made):
        folder = tmp_path / f"m{i}"
        (folder / "tests").mkdir(parents=True)
        (folder / "spec.toml").write_text(text)
        generate(folder / "spec.toml", folder / "tests")
        (folder / "spec.toml").write_text(mutated)  # the machine changes after its tests were generated
    code, output = pytest_in(tmp_path)
    assert code == 1, output
    failed_dirs = set(re.findall(r"FAILED (m\d+)[/\\]", output))
    assert failed_dirs == {f"m{i}" for i in range(len(made))}, output


def test_suite_against_executor_fails_when_machine_changes(tmp_path):
    text = POSTERS[1].read_text()
    _, mutated = next(mutants(text))
    (tmp_path / "spec.toml").write_text(text)
    generate(tmp_path / "spec.toml", tmp_path / "tests", target="executor")
    (tmp_path / "spec.toml").write_text(mutated)
    code, output = pytest_in(tmp_path / "tests")
    assert code == 1 and counts(output)["failed"] >= 1, output


@pytest.mark.parametrize("path", valid_specs(), ids=lambda p: p.name)
def test_coverage_claim_matches_transitions_taken(tmp_path, path):
    shutil.copy(path, tmp_path / "spec.toml")
    spec, _ = generate(tmp_path / "spec.toml", tmp_path / "tests")
    module = files.machine_file(spec, tmp_path / "tests")
    taken, names = taken_transitions(module, tmp_path)
    assert taken == coverable(spec)
    header = module.read_text()
    total = len(list(spec.transitions()))
    match = re.search(r"# Coverage: (\d+) of (\d+) transitions", header)
    assert match and (int(match[1]), int(match[2])) == (len(taken), total)
    for step in cover(spec).uncoverable:
        assert f"cannot be reached from the initial state): {files.shown(step.state)} --" in header
    for name in names:
        assert f"# {name} covers:" in header


def test_unreachable_state_is_reported_as_not_coverable(tmp_path):
    text = spec_toml("partly", ["A", "B"], ["DONE"], {"A": {"done": "DONE"}, "B": {"done": "DONE", "again": "B"}})
    (tmp_path / "spec.toml").write_text(text)
    spec = validate_text(text).spec
    files.write(composed.plan(spec, str(tmp_path / "spec.toml"), tmp_path / "tests"))
    header = files.machine_file(spec, tmp_path / "tests").read_text()
    assert "# Coverage: 1 of 3 transitions (33.3%)" in header
    assert "# Not coverable (its state cannot be reached from the initial state): B --done--> DONE" in header
    taken, _ = taken_transitions(files.machine_file(spec, tmp_path / "tests"), tmp_path)
    assert taken == {("A", "done", "DONE")}


def test_hostile_names_generate_valid_python(tmp_path):
    odd = ['q"uote', "back\\slash", "new\nline", "ünï ✓", "'''", "def", "a-b"]
    transitions = {s: {f"{s} again": s, "go": odd[i + 1] if i + 1 < len(odd) else 'DO"NE'} for i, s in enumerate(odd)}
    text = spec_toml('sm "x"\n', odd, ['DO"NE'], transitions, arguments={odd[0]: {"x\ny": float("inf"), "list": [1, "a\"b"]}})
    assert validate_text(text).errors == 0
    (tmp_path / "spec.toml").write_text(text, encoding="utf-8")
    spec = validate_text(text).spec
    actions = files.write(composed.plan(spec, str(tmp_path / "spec.toml"), tmp_path / "tests"))
    assert len({a.path.name for a in actions}) == len(odd) + 1
    for action in actions:
        compile(action.path.read_text(encoding="utf-8"), str(action.path), "exec")
    taken, _ = taken_transitions(files.machine_file(spec, tmp_path / "tests"), tmp_path)
    assert taken == set(spec.transitions())
    code, output = pytest_in(tmp_path / "tests", "-rs")
    assert code == 0, output
    assert counts(output)["skipped"] == len(odd) and "cannot import no_such_pkg.states.State0" in output


def test_state_tests_are_skeletons_that_skip_or_report_todo(tmp_path):
    pkg = tmp_path / "mystates.py"
    pkg.write_text(
        "class Thing:\n"
        "    def __init__(self, speed, state_name):\n"
        "        self.speed, self.state_name = speed, state_name\n"
        "    def execute(self, userdata):\n"
        "        return 'done'\n"
    )
    text = spec_toml("one", ["A"], ["DONE", "FAILED"], {"A": {"done": "DONE", "failed": "FAILED"}}, arguments={"A": {"speed": 2}}, module="mystates")
    text = text.replace('state_class_name = "State0"', 'state_class_name = "Thing"')
    (tmp_path / "spec.toml").write_text(text)
    spec = validate_text(text).spec
    files.write(composed.plan(spec, str(tmp_path / "spec.toml"), tmp_path / "tests"))
    state_file = tmp_path / "tests" / "test_one__state__a.py"
    body = state_file.read_text()
    assert "ARGUMENTS = {'speed': 2}" in body and "def test_returns_done(state):" in body and "def test_returns_failed(state):" in body
    code, output = pytest_in(tmp_path / "tests", "-rs", f"--rootdir={tmp_path}", "-o", f"pythonpath={tmp_path}")
    assert code == 0, output
    assert counts(output) == {"passed": 4, "skipped": 2}, output  # 2 covering runs, 2 outcome runs
    assert "skeleton generated by smdl" in output
    # a user finishes one test: it runs against the real class, constructed with the spec's arguments
    state_file.write_text(body.replace("@pytest.mark.skip(reason=TODO)\ndef test_returns_done", "def test_returns_done", 1) + "\n\ndef test_built(state):\n    assert (state.speed, state.state_name) == (2, 'A')\n")
    code, output = pytest_in(tmp_path / "tests", f"--rootdir={tmp_path}", "-o", f"pythonpath={tmp_path}")
    assert code == 0 and counts(output) == {"passed": 6, "skipped": 1}, output


def test_user_files_are_never_overwritten(tmp_path):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(POSTERS[1].read_text())
    out = tmp_path / "tests"
    spec, actions = generate(spec_path, out)
    assert [a.action for a in actions] == ["created"] * 3
    dock = out / "test_dock_and_enter_elevator__state__dock.py"
    dock.write_text("# mine\n")
    machine = files.machine_file(spec, out)
    stale = machine.read_text().split("\n", 1)[0] + "\n# stale\n"  # an older version generated from this spec
    machine.write_text(stale)
    _, actions = generate(spec_path, out)
    assert {a.path.name: a.action for a in actions} == {
        machine.name: "wrote",
        dock.name: "kept",
        "test_dock_and_enter_elevator__state__enter_elevator.py": "unchanged",
    }
    assert dock.read_text() == "# mine\n" and machine.read_text() != stale
    # a new state gets a new file; the old ones stay as they are
    spec_path.write_text(spec_path.read_text().replace('done = "DONE"', 'done = "EXTRA"', 1).replace('states = ["DOCK", "ENTER_ELEVATOR"]', 'states = ["DOCK", "ENTER_ELEVATOR", "EXTRA"]')
                         + '[state_descriptions.EXTRA]\nstate_module_name = "m"\nstate_class_name = "C"\n[state_descriptions.EXTRA.transitions]\ndone = "DONE"\n')
    _, actions = generate(spec_path, out)
    assert {a.path.name: a.action for a in actions}["test_dock_and_enter_elevator__state__extra.py"] == "created"
    assert dock.read_text() == "# mine\n"
    spec = validate_path(str(spec_path)).spec
    actions = files.write(composed.plan(spec, str(spec_path), out), force=True)
    assert {a.path.name: a.action for a in actions}[dock.name] == "replaced"
    assert dock.read_text() != "# mine\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_generation_is_deterministic(tmp_path):
    for path in POSTERS:
        spec = validate_path(str(path)).spec
        first = [p.text for p in composed.plan(spec, str(path), tmp_path)]
        assert [p.text for p in composed.plan(spec, str(path), tmp_path)] == first


def test_long_chain_cover_is_near_its_lower_bound():
    spec = validate_text(chain_spec(60)).spec
    result = cover(spec)
    bounds = lower_bounds(spec)
    assert len(result.runs) == 61  # one run per transition into an outcome
    assert result.length <= 1.1 * max(bounds.values())


ENDLESS = spec_toml("patrol", ["A", "B", "C"], [], {"A": {"go": "B", "wait": "A"}, "B": {"go": "C", "back": "A"}, "C": {"go": "A"}})
# B's `stuck` leads into a part with no way out (SM108 suppressed by the user).
PARTLY_TRAPPED = spec_toml("partly", ["A", "B", "T1", "T2"], ["DONE"], {"A": {"ok": "B"}, "B": {"ok": "DONE", "stuck": "T1"}, "T1": {"go": "T2"}, "T2": {"go": "T1", "again": "T2"}})
PARTLY_TRAPPED = PARTLY_TRAPPED.replace('[state_descriptions."T1"]', '[state_descriptions."T1"]  # smdl: ignore[SM108]').replace(
    '[state_descriptions."T2"]', '[state_descriptions."T2"]  # smdl: ignore[SM108]'
)


@pytest.mark.parametrize("text", [ENDLESS, pytest.param(PARTLY_TRAPPED, marks=pytest.mark.slow)], ids=["endless", "partly-trapped"])
def test_cover_of_machines_without_a_way_out(text):
    result = validate_text(text)
    assert result.errors == 0, result.diagnostics
    spec = result.spec
    covered = cover(spec)
    check_runs(spec, covered)
    assert {tuple(s) for r in covered.runs for s in r.steps} == coverable(spec)
    assert any(run.stop is not None for run in covered.runs)


def test_endless_run_scripts_preemption_after_its_last_transition():
    spec = validate_text(ENDLESS).spec
    runs = cover(spec).runs
    assert [run.trace for run in runs] == [["A", "A", "B", "C", "A", "B", "A"]]
    assert runs[0].script() == {"A": ["wait", "go", "go", None], "B": ["go", "back"], "C": ["go"]}
    assert outcome_runs(spec) == {}


@pytest.mark.parametrize("target", ["runtime", pytest.param("executor", marks=pytest.mark.slow)])
@pytest.mark.parametrize("text", [ENDLESS, pytest.param(PARTLY_TRAPPED, marks=pytest.mark.slow)], ids=["endless", "partly-trapped"])
def test_generated_suite_of_machine_without_a_way_out_passes_and_catches_a_change(tmp_path, text, target):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(text)
    spec, _ = generate(spec_path, tmp_path / "tests", target)
    body = files.machine_file(spec, tmp_path / "tests").read_text()
    assert "assert (outcome, result) == (None, 'PREEMPTED')" in body and "then preempted in" in body
    code, output = pytest_in(tmp_path / "tests")
    assert code == 0, output
    assert counts(output)["passed"] == len(cover(spec).runs) + len(outcome_runs(spec))
    spec_path.write_text(text.replace('"go" = "C"', '"go" = "A"').replace('"go" = "T2"', '"go" = "T1"'))
    code, output = pytest_in(tmp_path / "tests")
    assert code == 1 and counts(output)["failed"] >= 1, output


NAMES = st.text(st.characters(blacklist_categories=["Cs"]), min_size=0, max_size=60) | st.sampled_from(
    ["a", "A", "a_machine", "x_state_a", "state", "machine", "a__b", "A_B", "a_b", "PICK", "pick", "Pick", "_a", "a_", "0123456789abcdef"]
)


@settings(max_examples=examples(400), deadline=None)
@given(st.lists(st.tuples(NAMES, NAMES), min_size=2, max_size=6, unique=True))
def test_file_names_never_collide(pairs):
    """Any (sm_id, state) pairs, as from several specs sharing a folder: every file is distinct, even ignoring case."""
    from types import SimpleNamespace

    by_machine: dict = {}
    for sm_id, state in pairs:
        by_machine.setdefault(sm_id, []).append(state)
    paths = []
    for sm_id, states in by_machine.items():
        spec = SimpleNamespace(sm_id=sm_id)
        paths.append(files.machine_file(spec, "out").name)
        paths += [files.state_file(spec, "out", value).name for value in files._slugs(states).values()]
    assert len({p.lower() for p in paths}) == len(paths), paths
    assert all(len(p.encode()) < 160 and re.fullmatch(r"test_[a-z0-9_]+\.py", p) for p in paths), paths


def test_arguments_nested_deeper_than_200_compile(tmp_path):
    deep: object = 1
    for _ in range(300):
        deep = [deep]
    nested: object = {"leaf": 2}
    for _ in range(250):
        nested = {"k": nested}
    text = spec_toml("deep", ["A"], ["DONE"], {"A": {"ok": "DONE"}}, arguments={"A": {"list": deep, "table": nested}})
    result = validate_text(text)
    assert result.errors == 0 and result.spec.state_arguments("A")["list"] == deep
    for item in composed.plan(result.spec, str(tmp_path / "spec.toml"), tmp_path):
        compile(item.text, str(item.path), "exec")
