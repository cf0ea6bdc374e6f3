"""What a child shares with its parent stays the parent's: copy on write, and reuse that changes nothing.

`inherit.merge` shares the parent's state tables with the child's resolution and copies a
table only when the child changes it; the parameter checks build key paths only for
findings; a child's graph is compared with its parent's in place. These tests hold that a
child's change never leaks into its parent or a sibling, and that each shortcut gives what
the long way gives.
"""

from __future__ import annotations

import copy

import tomli
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.checks import composition
from smdl.compose import build, validate
from smdl.language import inherit

PARENT = """\
sm_id = "base"
states = ["A", "B", "C"]
outcomes = ["DONE", "FAILED"]
[parameters]
speed = 0.5
[state_descriptions.A]
state_module_name = "m.a"
state_class_name = "A"
initial_state = true
transitions = { ok = "B", fail = "FAILED" }
arguments = { speed = { param = "speed" }, where = "table" }
[state_descriptions.B]
state_module_name = "m.b"
state_class_name = "B"
transitions = { ok = "C", fail = "FAILED" }
[state_descriptions.C]
state_module_name = "m.c"
state_class_name = "C"
transitions = { ok = "DONE", fail = "FAILED" }
"""

CHILDREN = [
    '[state_descriptions.A]\narguments = { where = "shelf" }\n',
    '[state_descriptions.B]\ninitial_state = true\ntransitions = { ok = "DONE" }\n',
    '[state_descriptions.C]\nremove = true\n[state_descriptions.B]\ntransitions = { ok = "DONE" }\n',
    '[state_descriptions.B]\nreplace = true\nstate_module_name = "m.x"\nstate_class_name = "X"\ntransitions = { ok = "DONE" }\n',
    '[state_descriptions.A]\nmachine = "#m"\n',
    '[state_descriptions.A]\ninitial_state = false\n[state_descriptions.C]\ninitial_state = true\n',
]


def _merge(parent, child_text):
    return inherit.merge(parent, tomli.loads(child_text), inherit.MARKS, inherit_id=False)


def test_merging_a_child_leaves_the_parent_document_as_it_was():
    parent = tomli.loads(PARENT)
    before = copy.deepcopy(parent)
    for child in CHILDREN:
        _merge(parent, child)
        assert parent == before, child


def test_a_sibling_merged_later_does_not_change_a_resolution_made_before():
    parent = tomli.loads(PARENT)
    alone = [copy.deepcopy(_merge(parent, child).document) for child in CHILDREN]
    together = [_merge(parent, child) for child in CHILDREN]  # all made from the one parent document, in turn
    assert [r.document for r in together] == alone


def test_an_unchanged_state_table_is_the_parent_s_and_a_changed_one_a_copy():
    parent = tomli.loads(PARENT)
    document = _merge(parent, CHILDREN[0]).document
    tables, inherited = document["state_descriptions"], parent["state_descriptions"]
    assert tables["B"] is inherited["B"] and tables["C"] is inherited["C"]  # shared, read only
    assert tables["A"] is not inherited["A"] and tables["A"]["arguments"] == {"speed": {"param": "speed"}, "where": "shelf"}
    assert inherited["A"]["arguments"] == {"speed": {"param": "speed"}, "where": "table"}
    marked = _merge(parent, CHILDREN[1]).document["state_descriptions"]
    assert "initial_state" not in marked["A"] and inherited["A"]["initial_state"] is True  # the mark cleared on a copy


def test_siblings_in_one_run_each_get_their_own_tree(tmp_path):
    (tmp_path / "pyproject.toml").write_text("", encoding="utf-8")
    (tmp_path / "base.toml").write_text(PARENT, encoding="utf-8")
    names = []
    for i, child in enumerate(CHILDREN[:2]):
        (tmp_path / f"c{i}.toml").write_text(f'sm_id = "c{i}"\nextends = "base.toml"\n{child}', encoding="utf-8")
        names.append(f"c{i}.toml")
    for name in names + ["base.toml"]:
        spec = validate(str(tmp_path / name))[0].spec
        assert spec is not None
    base = validate(str(tmp_path / "base.toml"))[0].spec
    first = validate(str(tmp_path / "c0.toml"))[0].spec
    second = validate(str(tmp_path / "c1.toml"))[0].spec
    assert base.descriptions["A"].arguments == {"speed": 0.5, "where": "table"}
    assert first.descriptions["A"].arguments == {"speed": 0.5, "where": "shelf"}
    assert second.descriptions["A"].arguments == {"speed": 0.5, "where": "table"} and second.initial_state == "B"
    assert base.initial_state == "A" and first.initial_state == "A"


def _old_graph_key(spec) -> tuple:
    """The key the graph reuse compared before `_same_graph`: equal keys, equal graph findings."""
    states = tuple((n, s.initial, tuple(s.transitions.items()), s.possible) for n, s in spec.descriptions.items())
    return (spec.states, spec.outcomes, spec.success_outcomes, spec.unsound, states)


def test_same_graph_agrees_with_comparing_whole_keys(tmp_path):
    from smdl.compose import Session  # its run's bodies hold the specs

    (tmp_path / "pyproject.toml").write_text("", encoding="utf-8")
    (tmp_path / "base.toml").write_text(PARENT, encoding="utf-8")
    variants = CHILDREN + ['[state_descriptions.B]\ntransitions = { fail = "FAILED", ok = "C" }\n',  # same items, other order
                           'outcomes = ["LOST"]\n', 'states = ["D"]\n', "", '[state_descriptions.C]\narguments = { n = 1 }\n']
    specs = []
    session = Session()
    for i, child in enumerate(variants):
        (tmp_path / f"c{i}.toml").write_text(f'sm_id = "c{i}"\nextends = "base.toml"\n{child}', encoding="utf-8")
        session.validate(str(tmp_path / f"c{i}.toml"))
    for loaded in session.run.files.by_real.values():
        specs.extend(body.spec for body in loaded.bodies.values() if body.spec is not None)
    assert len(specs) > len(variants)
    for spec in specs:
        for other in specs:
            assert build._same_graph(spec, other) == (_old_graph_key(spec) == _old_graph_key(other)), (spec, other)


values = st.recursive(
    st.one_of(st.integers(), st.text(max_size=2), st.booleans()),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.sampled_from(["a", "b", "param"]), inner, max_size=3),
        st.sampled_from(["p", "q", "r"]).map(lambda n: {"param": n}),
    ),
    max_leaves=10,
)


@settings(max_examples=examples(200), deadline=None)
@given(st.dictionaries(st.sampled_from(["A", "B"]), st.dictionaries(st.sampled_from(["x", "y", "param"]), values, max_size=3), max_size=2),
       st.dictionaries(st.sampled_from(["x", "param"]), values, max_size=2), st.sets(st.sampled_from(["p", "q"])))
def test_the_parameter_checks_see_the_references_every_reference_walk_finds(states, machine_arguments, declared):
    from smdl.language.model import MachineSpec, StateSpec

    descriptions = {n: StateSpec(n, "m", "C", n == "A", {"done": "DONE"}, arguments) for n, arguments in states.items()}
    spec = MachineSpec("x", list(descriptions), ["DONE"], descriptions, machine_arguments, parameters={p: 1 for p in declared})
    whole, undeclared, used = composition._uses(spec)
    every = composition.parameter_references(spec)
    assert whole == composition.whole_table_references(spec)
    assert undeclared == [(key, name) for key, name in every if name not in declared]
    assert used == {name for _, name in every}
