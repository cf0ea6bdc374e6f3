"""Composed specs: the parameter checks walk a machine's argument values once, with the same findings."""

from __future__ import annotations

from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.checks import composition
from smdl.compose.tree import reference, substitute
from smdl.validate.pipeline import validate_text

SPEC = """
sm_id = "part"
states = ["A", "B"]
outcomes = ["DONE"]

[parameters]
surface = "table"
whole = { speed = 1 }
unused = 3

[state_descriptions.A]
state_module_name = "pkg.m"
state_class_name = "Look"
initial_state = true
transitions = { done = "B" }
arguments = { target = { param = "surface" }, nested = [1, { at = { param = "surfce" } }] }

[state_descriptions.B]
state_module_name = "pkg.m"
state_class_name = "Move"
transitions = { done = "DONE" }
arguments = { param = "whole" }
"""


def test_sm122_and_sm123_walk_the_arguments_once(monkeypatch):
    walks = []
    original = composition.argument_tables

    def counting(spec):
        walks.append(spec.sm_id)
        return original(spec)

    monkeypatch.setattr(composition, "argument_tables", counting)
    codes = sorted(d.code for d in validate_text(SPEC, "part.toml").diagnostics)
    assert codes == ["SM122", "SM123"]
    assert walks == ["part"]  # was twice: once for the whole tables, once for every value


def test_references_are_found_in_document_order():
    spec = validate_text(SPEC, "part.toml").spec.unbound  # the machine as checked, before its parameters are bound
    assert composition.parameter_references(spec) == [
        (("state_descriptions", "A", "arguments", "target", "param"), "surface"),
        (("state_descriptions", "A", "arguments", "nested", 1, "at", "param"), "surfce"),
        (("state_descriptions", "B", "arguments", "param"), "whole"),
    ]
    assert composition.whole_table_references(spec) == [(("state_descriptions", "B", "arguments", "param"), "whole")]


values = st.recursive(
    st.one_of(st.integers(), st.text(max_size=3), st.booleans()),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.sampled_from(["a", "b", "param"]), inner, max_size=3),
        st.sampled_from(["p", "q"]).map(lambda n: {"param": n}),
    ),
    max_leaves=12,
)


def _reference_substitute(value, bound):
    """Substitution as it was written first: every value visited, scalars too."""
    if isinstance(value, dict):
        if reference(value) in bound:
            return bound[value["param"]]
        return {k: _reference_substitute(v, bound) for k, v in value.items()}
    if isinstance(value, list):
        return [_reference_substitute(v, bound) for v in value]
    return value


@settings(max_examples=examples(300), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(values)
def test_substitute_replaces_exactly_the_bound_references(value):
    bound = {"p": {"x": 1}}
    result = substitute(value, bound)
    assert result == _reference_substitute(value, bound)
    if isinstance(value, (dict, list)) and reference(value) is None:
        assert result is not value  # tables and arrays are copies: binding never changes the spec
