"""Composition under bad input: deep chains, cycles, odd references, changing files, random documents."""

from __future__ import annotations

import os

from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.compose import Session, validate
from smdl.rules import all_rules

KNOWN = {rule.code for rule in all_rules()}


def chain(folder, n, close=False):
    for i in range(n):
        last = i == n - 1
        if last and not close:
            body = 'state_module_name = "m.x"\nstate_class_name = "X"\ntransitions = { ok = "OK" }\n'
        else:
            body = f'machine = "m{(i + 1) % n}.toml"\ntransitions = {{ OK = "OK" }}\n'
        text = f'sm_id = "m{i}"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\ninitial_state = true\n{body}'
        (folder / f"m{i}.toml").write_text(text, encoding="utf-8")
    return str(folder / "m0.toml")


def test_a_200_deep_chain_of_files_resolves_without_recursion(tmp_path):
    results = validate(chain(tmp_path, 200))
    assert max(len(m.path) for m in results[0].spec.walk()) == 199
    # deeper than smdl runs (SM129): said once, in the file where the nesting passes 100 levels
    found = [(os.path.basename(r.path), d.code) for r in results for d in r.diagnostics]
    assert len(results) == 200 and found == [("m98.toml", "SM129")]


def test_a_200_file_cycle_is_one_sm114_with_a_shortened_chain(tmp_path):
    results = validate(chain(tmp_path, 200, close=True))
    found = [(os.path.basename(r.path), d) for r in results for d in r.diagnostics if d.code != "SM129"]
    assert [(f, d.code, d.line, d.column) for f, d in found] == [("m199.toml", "SM114", 6, 11)]
    assert sum(d.code == "SM129" for r in results for d in r.diagnostics) == 1  # the chain is 200 levels deep
    message = found[0][1].message
    assert "`m0.toml` → `m1.toml`" in message and "…" in message and len(message) < 400


def test_a_deep_inline_nesting_resolves(tmp_path):
    depth = 60
    lines = ['sm_id = "deep"', 'states = ["S"]', 'outcomes = ["OK"]']
    prefix = ""
    for _ in range(depth):
        lines += [f"[{prefix}state_descriptions.S]", "initial_state = true", 'transitions = { OK = "OK" }']
        prefix += "state_descriptions.S.machine."
        lines += [f"[{prefix[:-1]}]", 'states = ["S"]', 'outcomes = ["OK"]']
    lines += [f"[{prefix}state_descriptions.S]", 'state_module_name = "m.x"', 'state_class_name = "X"', "initial_state = true", 'transitions = { ok = "OK" }']
    path = tmp_path / "deep.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (result,) = validate(str(path))
    assert result.diagnostics == []
    assert max(len(m.path) for m in result.spec.walk()) == depth


def test_a_file_that_changes_during_a_run_is_seen_as_first_read(tmp_path):
    sub = tmp_path / "sub.toml"
    sub.write_text('sm_id = "sub"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\nstate_module_name = "m.x"\nstate_class_name = "X"\ninitial_state = true\ntransitions = { ok = "OK" }\n', encoding="utf-8")
    use = 'sm_id = "{0}"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\nmachine = "sub.toml"\ninitial_state = true\ntransitions = {{ OK = "OK" }}\n'
    (tmp_path / "a.toml").write_text(use.format("a"), encoding="utf-8")
    (tmp_path / "b.toml").write_text(use.format("b"), encoding="utf-8")
    session = Session()
    first, others = session.validate(str(tmp_path / "a.toml"))
    sub.write_text("garbage = = =", encoding="utf-8")  # changed between two uses in one run
    second, more = session.validate(str(tmp_path / "b.toml"))
    assert first.diagnostics == [] and second.diagnostics == [] and len(others) == 1 and more == []
    assert second.spec.descriptions["S"].machine.sm_id == "sub"


def test_absolute_and_dot_dot_references(tmp_path):
    (tmp_path / "pyproject.toml").write_text("", encoding="utf-8")  # the repository root: references stay below it
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "x.toml").write_text('[machines.m]\nstates = ["S"]\noutcomes = ["OK"]\n[machines.m.state_descriptions.S]\nstate_module_name = "m.x"\nstate_class_name = "X"\ninitial_state = true\ntransitions = { ok = "OK" }\n', encoding="utf-8")
    (tmp_path / "a" / "b").mkdir(parents=True)
    for name, ref in (("rel.toml", "../../lib/x.toml#m"), ("abs.toml", str(tmp_path / "lib" / "x.toml") + "#m")):
        text = f'sm_id = "r"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\nmachine = {ref!r}\ninitial_state = true\ntransitions = {{ OK = "OK" }}\n'.replace("'", '"')
        (tmp_path / "a" / "b" / name).write_text(text, encoding="utf-8")
        results = validate(str(tmp_path / "a" / "b" / name))
        assert [d for r in results for d in r.diagnostics] == [], name


NAMES = st.sampled_from(["A", "B", "C"])
FILES = ["f0.toml", "f1.toml", "f2.toml"]
REFS = st.sampled_from(["#m", "#n", "f0.toml", "f1.toml#m", "f2.toml#n", "missing.toml", "f1.toml#zz", "", "#"])
OUTCOMES = st.sampled_from(["OK", "FAIL", "X"])


@st.composite
def state_table(draw, branch=False):
    kind = draw(st.sampled_from(["leaf", "machine", "concurrence", "inline", "none"]))
    lines = []
    if kind == "leaf":
        lines += ['state_module_name = "m.x"', 'state_class_name = "X"']
    elif kind == "machine":
        lines.append(f"machine = {draw(REFS)!r}".replace("'", '"'))
    elif kind == "inline":
        lines.append('machine = { states = ["A"], outcomes = ["OK"], state_descriptions = { A = { state_module_name = "m.a", state_class_name = "A", initial_state = true, transitions = { ok = "OK" } } } }')
    elif kind == "concurrence":
        ref = draw(REFS).replace('"', "")
        lines.append(f'concurrence = {{ default_outcome = "FAIL", preempt = "{draw(st.sampled_from(["never", "on_decision"]))}", '
                     f'branches = {{ B1 = {{ machine = "{ref}" }}, B2 = {{ state_module_name = "m.b", state_class_name = "B" }} }}, '
                     f'outcome_map = {{ OK = {{ B1 = "{draw(OUTCOMES)}", B2 = ["{draw(OUTCOMES)}"] }} }} }}')
    if draw(st.booleans()):
        lines.append(f'arguments = {{ {draw(st.sampled_from(["p", "q"]))} = {{ param = "{draw(st.sampled_from(["p", "zz"]))}" }} }}')
    if not branch:
        if draw(st.booleans()):
            lines.append("initial_state = true")
        lines.append(f'transitions = {{ {draw(OUTCOMES)} = "{draw(st.sampled_from(["OK", "FAIL", "A", "B", "Q"]))}" }}')
        if draw(st.integers(0, 6)) == 0:
            lines.append(draw(st.sampled_from(["remove = true", "replace = true", "remove = false", "state_class_name = 3"])))
    return "\n".join(lines)


@st.composite
def machine_body(draw, header):
    lines = []
    if draw(st.integers(0, 3)) == 0:
        lines.append(f"extends = {draw(REFS)!r}".replace("'", '"'))
    if draw(st.booleans()):
        lines.append(f'states = [{", ".join(repr(n).replace(chr(39), chr(34)) for n in draw(st.lists(NAMES, max_size=3)))}]')
    lines.append('outcomes = ["OK", "FAIL"]')
    if draw(st.booleans()):
        lines.append("[" + (header + "." if header else "") + "parameters]\np = 1")
    for state in draw(st.lists(NAMES, max_size=3, unique=True)):
        lines.append("[" + (header + "." if header else "") + f"state_descriptions.{state}]")
        lines.append(draw(state_table()))
    return "\n".join(lines)


@st.composite
def composed_files(draw):
    files = {}
    for name in FILES:
        parts = []
        if draw(st.booleans()):
            parts.append('sm_id = "root"\n' + draw(machine_body("")))
        for machine in draw(st.lists(st.sampled_from(["m", "n"]), max_size=2, unique=True)):
            parts.append(f"[machines.{machine}]\n" + draw(machine_body(f"machines.{machine}")))
        files[name] = "\n".join(parts) + "\n"
    return files


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(files=composed_files())
def test_random_composed_documents_never_raise_and_findings_are_in_their_files(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    results = validate(str(tmp_path / "f0.toml"))
    for result in results:
        lines = result.text.split("\n") if result.text else [""]
        for d in result.diagnostics:
            assert d.code in KNOWN
            assert 1 <= d.line <= len(lines), (result.path, d)
            assert 1 <= d.column <= len(lines[d.line - 1]) + 1, (result.path, d)
            for path, line, column, _ in d.related:
                assert os.path.exists(path) and line >= 1 and column >= 1


def test_a_removal_in_machines_that_list_no_states_is_a_finding_not_a_crash(tmp_path):
    # found by the hypothesis test above: neither parent nor child has `states`
    (tmp_path / "f.toml").write_text(
        '[machines.m]\noutcomes = ["OK"]\n[machines.m.state_descriptions.A]\nstate_module_name = "m.x"\n'
        'state_class_name = "X"\ntransitions = { OK = "OK" }\n'
        '[machines.n]\nextends = "#m"\noutcomes = ["OK"]\n[machines.n.state_descriptions.A]\nremove = true\n'
    )
    from smdl.lint import Options, collect

    results, _, internal = collect(Options([str(tmp_path / "f.toml")]))
    assert internal == []
    assert results and all(d.code.startswith("SM") for r in results for d in r.diagnostics)
