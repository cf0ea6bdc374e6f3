"""Many machines extending one parent file: the parent is checked once, its graph findings reused.

A child whose graph (names, initial marks, transitions, possible outcomes, soundness) is
the parent's gets the parent's graph findings without running the graph checks again
(:func:`smdl.compose.build._check`). These tests prove that this changes no finding: a
finding in the shared parent is reported once, in the parent's file; children that do
change the graph are checked on their own; an edited parent is read again.
"""

from __future__ import annotations

import pytest

from smdl.compose import build, validate

BASE = """\
sm_id = "base"
states = ["A", "B", "C", "U"]
outcomes = ["DONE", "FAILED"]
[parameters]
speed = 0.5
[state_descriptions.A]
state_module_name = "m.a"
state_class_name = "A"
initial_state = true
transitions = { ok = "B", fail = "FAILED" }
[state_descriptions.B]
state_module_name = "m.b"
state_class_name = "B"
transitions = { ok = "C", fail = "FAILED" }
[state_descriptions.C]
state_module_name = "m.c"
state_class_name = "C"
transitions = { ok = "DONE", fail = "FAILD" }
[state_descriptions.U]
state_module_name = "m.u"
state_class_name = "U"
transitions = { ok = "DONE", fail = "FAILED" }
"""

ARGUMENTS_ONLY = """\
sm_id = "part_{i}"
extends = "base.toml"
[state_descriptions.A]
arguments = {{ speed = {i}.5 }}
[state_descriptions.B]
arguments = {{ where = "shelf_{i}" }}
"""

# Children that change the graph: each must be checked on its own.
VARIANTS = {
    "arguments only": ARGUMENTS_ONLY,
    "reaches U": 'extends = "base.toml"\n[state_descriptions.B]\ntransitions = { ok = "U" }\n',
    "fixes the typo": 'extends = "base.toml"\n[state_descriptions.C]\ntransitions = { fail = "FAILED" }\n',
    "new typo": 'extends = "base.toml"\n[state_descriptions.A]\ntransitions = { ok = "BB" }\n',
    "removes B": 'extends = "base.toml"\n[state_descriptions.B]\nremove = true\n',
    "another initial": 'extends = "base.toml"\n[state_descriptions.U]\ninitial_state = true\n',
    "new state": ('extends = "base.toml"\nstates = ["N"]\n[state_descriptions.N]\nstate_module_name = "m.n"\n'
                  'state_class_name = "N"\ntransitions = { ok = "DONE" }\n[state_descriptions.A]\ntransitions = { ok = "N" }\n'),
    "replaces C": ('extends = "base.toml"\n[state_descriptions.C]\nreplace = true\nstate_module_name = "m.c"\n'
                   'state_class_name = "C2"\ntransitions = { ok = "DONE", fail = "FAILED" }\n'),
    "schema error": 'extends = "base.toml"\n[state_descriptions.A]\ntransitions = { ok = 3 }\n',
    "new outcome": 'extends = "base.toml"\noutcomes = ["FAILD"]\n',
    "uses speed": 'extends = "base.toml"\n[state_descriptions.A]\narguments = { v = { param = "speed" } }\n',
    "arguments not a table": 'extends = "base.toml"\n[state_descriptions.A]\narguments = 3\n',
    "a body kind": 'extends = "base.toml"\n[state_descriptions.B]\nmachine = "#m"\n[machines.m]\nstates = ["X"]\noutcomes = ["ok"]\n'
                   '[machines.m.state_descriptions.X]\nstate_module_name = "m.x"\nstate_class_name = "X"\ninitial_state = true\n'
                   'transitions = { done = "ok" }\n',
    "success outcomes": 'extends = "base.toml"\nsuccess_outcomes = ["DONE", "NOPE"]\n',
}


def _root(names) -> str:
    lines = ['sm_id = "root"', "states = [" + ", ".join(f'"USE_{i}"' for i in range(len(names))) + "]", 'outcomes = ["DONE", "FAILED"]']
    for i, file_name in enumerate(names):
        nxt = f"USE_{i + 1}" if i + 1 < len(names) else "DONE"
        lines += [f"[state_descriptions.USE_{i}]", f'machine = "{file_name}"', *(["initial_state = true"] if i == 0 else []),
                  f'transitions = {{ DONE = "{nxt}", FAILED = "FAILED" }}']
    return "\n".join(lines) + "\n"


def _write(folder, children: dict) -> str:
    (folder / "pyproject.toml").write_text("", encoding="utf-8")
    (folder / "base.toml").write_text(BASE, encoding="utf-8")
    for file_name, text in children.items():
        (folder / file_name).write_text(text, encoding="utf-8")
    (folder / "root.toml").write_text(_root(list(children)), encoding="utf-8")
    return str(folder / "root.toml")


def _findings(results) -> list:
    """Every finding of every file as all it shows: file, code, position, message, related, fix."""
    return [(r.path.rsplit("/", 1)[-1], d.code, d.severity, d.line, d.column, d.message, tuple((p.rsplit("/", 1)[-1], *rest) for p, *rest in d.related), repr(d.fix))
            for r in results for d in r.diagnostics]


def _tree(results) -> list:
    """The bound tree of the root: every state of every machine use, as the runtime reads it."""
    spec = results[0].spec
    return [] if spec is None else [(m.path, n, s.kind, s.module, s.class_name, s.initial, s.transitions, s.arguments, s.sound, s.named)
                                    for m in spec.walk() for n, s in m.descriptions.items()]


def test_a_finding_of_the_shared_parent_is_reported_once_in_its_file(tmp_path):
    children = {f"part_{i}.toml": ARGUMENTS_ONLY.format(i=i) for i in range(30)}
    results = validate(_write(tmp_path, children))
    found = _findings(results)
    assert sorted((f[0], f[1], f[3], f[4]) for f in found) == [
        ("base.toml", "SM101", 18, 37),  # `fail = "FAILD"` of C (U unreachable is said in its message)
        ("base.toml", "SM123", 5, 1),  # `speed` is never referenced
    ], found
    assert len({r.path for r in results}) == len(results) == 32  # root, 30 children, base: each once


def _no_reuse(monkeypatch):
    monkeypatch.setattr(build, "_same_graph", lambda spec, other: False)  # every body checked anew
    monkeypatch.setattr(build, "_inherited_leaves", lambda raw, parent: {})  # every state built from its table


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_child_gets_the_findings_it_would_get_if_checked_anew(tmp_path, monkeypatch, variant):
    children = {"part_0.toml": ARGUMENTS_ONLY.format(i=0), "part_v.toml": VARIANTS[variant].replace("{i}", "1").replace("{{", "{").replace("}}", "}"),
                "part_2.toml": ARGUMENTS_ONLY.format(i=2)}
    root = _write(tmp_path, children)
    results = validate(root)
    reused, tree = _findings(results), _tree(results)
    _no_reuse(monkeypatch)
    results = validate(root)
    assert _findings(results) == reused
    assert _tree(results) == tree


def test_the_parent_graph_is_reused_by_a_child_that_changes_only_arguments(tmp_path, monkeypatch):
    from smdl.checks.graph import GraphFacts

    made = []
    monkeypatch.setattr("smdl.checks.graph.GraphFacts", lambda spec: made.append(spec.sm_id) or GraphFacts(spec))
    children = {f"part_{i}.toml": ARGUMENTS_ONLY.format(i=i) for i in range(5)}
    children["part_v.toml"] = VARIANTS["reaches U"]
    validate(_write(tmp_path, children))
    assert sorted(made) == ["", "base", "root"]  # part_v (no sm_id), not part_0 .. part_4: their graph is the parent's


def test_a_parent_with_a_broken_state_gives_the_findings_it_would_if_checked_anew(tmp_path, monkeypatch):
    broken = BASE.replace('state_class_name = "B"', "state_class_name = 5").replace('transitions = { ok = "C", fail = "FAILED" }', 'transitions = "C"')
    children = {f"part_{i}.toml": ARGUMENTS_ONLY.format(i=i) for i in range(3)}
    root = _write(tmp_path, children)
    (tmp_path / "base.toml").write_text(broken, encoding="utf-8")
    results = validate(root)
    reused, tree = _findings(results), _tree(results)
    assert {f[1] for f in reused} >= {"SM004"}
    _no_reuse(monkeypatch)
    results = validate(root)
    assert (_findings(results), _tree(results)) == (reused, tree)


def test_an_edited_parent_is_read_again(tmp_path):
    children = {f"part_{i}.toml": ARGUMENTS_ONLY.format(i=i) for i in range(3)}
    root = _write(tmp_path, children)
    assert {f[1] for f in _findings(validate(root))} == {"SM101", "SM123"}
    (tmp_path / "base.toml").write_text(BASE.replace('"FAILD"', '"FAILED"').replace('"U"]', '"U", "V"]'), encoding="utf-8")
    found = _findings(validate(root))
    assert sorted((f[0], f[1], f[3]) for f in found) == [("base.toml", "SM104", 2), ("base.toml", "SM106", 19), ("base.toml", "SM123", 5)]
    (tmp_path / "base.toml").write_text(BASE.replace('outcomes = ["DONE", "FAILED"]', 'outcomes = ["DONE", "FAILED", "FAILD"]'), encoding="utf-8")
    assert sorted(f[1] for f in _findings(validate(root))) == ["SM106", *["SM119"] * 3, "SM123"]  # the new outcome is unmapped at each use in root.toml
