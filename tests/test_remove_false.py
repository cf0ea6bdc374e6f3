"""`remove = false` removes nothing: the state stays, and its one finding says what the value must be."""

from __future__ import annotations

import pytest
from conftest import EXAMPLES

from smdl.validate.pipeline import validate_text

SPEC = """sm_id = "m"
states = ["A", "B"]
outcomes = ["DONE"]
[state_descriptions.A]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = { done = "B" }
[state_descriptions.B]
REMOVE
state_module_name = "m"
state_class_name = "C"
transitions = { done = "DONE" }
"""


def found(text, path="s.toml"):
    return [(d.code, d.line, d.column, d.message) for d in validate_text(text, path).diagnostics]


def test_remove_false_without_extends_keeps_the_state():
    (finding,) = found(SPEC.replace("REMOVE", "remove = false"))
    assert finding == ("SM004", 10, 10, "`state_descriptions.B.remove` can only be `true`, not `false`")


def test_remove_false_in_a_machine_that_is_otherwise_initial():
    # B is the initial state: dropping it would be SM102 (no initial state), a cascade
    text = SPEC.replace("initial_state = true\n", "").replace("REMOVE", "remove = false\ninitial_state = true")
    assert [code for code, *_ in found(text)] == ["SM004"]


@pytest.mark.parametrize("value", ["false", '"yes"', "0"])
def test_a_remove_that_is_not_true_never_drops_the_state(value):
    codes = {code for code, *_ in found(SPEC.replace("REMOVE", f"remove = {value}"))}
    assert codes == {"SM004"}


def test_remove_true_without_extends_is_still_sm115():
    codes = [code for code, *_ in found(SPEC.replace("REMOVE\nstate_module_name", "remove = true\nstate_module_name"))]
    assert "SM115" in codes


def test_yaml_remove_false_keeps_the_state():
    text = (EXAMPLES / "yaml" / "pick_bottle.yaml").read_text()
    marked = text.replace("        name: FIND_OBJECT\n", "        name: FIND_OBJECT\n        remove: false\n", 1)
    assert marked != text
    assert found(marked, "s.yaml") == found(text, "s.yaml") == []
