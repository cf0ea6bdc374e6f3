"""The legacy YAML dialect: many small specs, each with the findings it must give (code, line, column)."""

from __future__ import annotations

import textwrap

import pytest

from smdl.language.dialects.yaml import DIALECT
from smdl.validate.parent import validate_file

HEAD = """\
sm_id: demo
states: [A, B]
outcomes: [DONE, FAILED]
state_descriptions:
"""

A = """\
    - state:
        name: A
        state_module_name: pkg.a
        state_class_name: A
        transitions:
            - transition:
                name: succeeded
                state: B
            - transition:
                name: failed
                state: FAILED
"""

B = """\
    - state:
        name: B
        state_module_name: pkg.b
        state_class_name: B
        transitions:
            - transition:
                name: succeeded
                state: DONE
"""


def findings(text: str, path: str = "spec.yaml"):
    result = validate_file(path, text=textwrap.dedent(text) if text.startswith("\n") else text)
    return [(d.code, d.line, d.column) for d in result.diagnostics]


CASES = {
    "clean": (HEAD + A + B, []),
    # SM101 at the transition's `state:` value (one root cause: no SM106/SM107 for what it cuts off)
    "undefined target": (HEAD + A.replace("state: B", "state: C") + B, [("SM101", 12, 24)]),
    # SM104 / SM110 at the `states` entry
    "listed not described": (HEAD.replace("[A, B]", "[A, B, C]") + A + B, [("SM104", 2, 16)]),
    "listed twice": (HEAD.replace("[A, B]", "[A, B, A]") + A + B, [("SM110", 2, 16)]),
    # SM105 / SM106 / SM108 at the description's `name:`
    "described not listed": (HEAD.replace("[A, B]", "[A]") + A + B, [("SM105", 17, 15)]),
    "unreachable": (HEAD + A.replace("state: B", "state: DONE") + B, [("SM106", 17, 15)]),
    "trap": (HEAD + A + B.replace("state: DONE", "state: B"), [("SM107", 3, 12), ("SM108", 17, 15)]),
    # a state described twice: SM110 at the second `name:`
    "described twice": (HEAD + A + B + A, [("SM110", 25, 15)]),
    # initial = first description; an empty list is SM102
    "no descriptions": ("sm_id: x\nstates: []\noutcomes: [DONE]\nstate_descriptions: []\n", [("SM102", 4, 1)]),
    # wrong types: SM004 at the value
    "transitions not a list": (HEAD + A.split("        transitions:")[0] + "        transitions: DONE\n" + B,
                               [("SM004", 9, 22)]),
    "target not a string": (HEAD + A.replace("state: FAILED", "state: [FAILED]") + B, [("SM004", 15, 24)]),
    "outcome read as a boolean": (HEAD + A.replace("name: failed", "name: no") + B, [("SM004", 14, 23)]),
    "target read as a boolean": (HEAD + A.replace("state: FAILED", "state: off") + B, [("SM004", 15, 24)]),
    "sm_id a number": (HEAD.replace("sm_id: demo", "sm_id: 12") + A + B, [("SM004", 1, 8)]),
    # misindented entry: YAML reads `state: null` with sibling keys
    "misindented state": (HEAD + A.replace("\n        ", "\n      ") + B, [("SM004", 5, 7)]),
    "half misindented state": (HEAD + A.replace("\n        ", "\n      ").replace("    - state:\n      name", "    - state:\n        name") + B,
                               [("SM004", 5, 7)]),
    "misindented transition": (HEAD + A.replace("- transition:\n                name: failed\n                state",
                                                "- transition:\n              name: failed\n              state") + B,
                               [("SM004", 13, 15)]),
    # unknown keys: SM005 with did-you-mean
    "unknown state key": (HEAD + A.replace("state_class_name: A", "state_clas_name: A") + B, [("SM005", 8, 9)]),
    "unknown wrapper": (HEAD + A.replace("- state:", "- stat:") + B, [("SM005", 5, 7)]),
    "unknown top key": (HEAD.replace("outcomes:", "outcome:") + A + B, [("SM005", 3, 1)]),
    "initial_state key": (HEAD + A.replace("state_class_name: A", "state_class_name: A\n        initial_state: true") + B,
                          [("SM005", 9, 9)]),
    "argument without value": (HEAD + A + "        arguments:\n            - argument:\n                name: n\n" + B,
                               [("SM003", 18, 23)]),
    # duplicate keys are SM002 at the second key
    "duplicate key": (HEAD + A.replace("state_class_name: A", "state_class_name: A\n        state_class_name: Z") + B,
                      [("SM002", 9, 9)]),
    # syntax errors: SM002 at the parser's position
    "syntax": ("sm_id: [demo\nstates: [A]\n", [("SM002", 2, 7)]),
    "tab indentation": ("sm_id: demo\nstates:\n\t- A\n", [("SM002", 3, 1)]),
    "python tag": ("sm_id: !!python/object/apply:os.system [echo]\n", [("SM002", 1, 8)]),
    "custom tag": (HEAD + A.replace("state_class_name: A", "state_class_name: !cls A") + B, [("SM002", 8, 27)]),
    "second document": (HEAD + A + B + "---\nsm_id: other\n", [("SM002", 24, 1)]),
    # standalone `remove` is SM115 (the parent is given with --parent)
    "remove without parent": (HEAD.replace("[A, B]", "[A]") + A.replace("state: B", "state: DONE")
                              + "    - state:\n        name: B\n        remove: true\n", [("SM115", 18, 9)]),
    # inline suppression comments
    "suppressed": (HEAD.replace("[A, B]", "[A, B, C]  # smdl: ignore[SM104]") + A + B, []),
    "suppressed other code": (HEAD.replace("[A, B]", "[A, B, C]  # smdl: ignore[SM106]") + A + B, [("SM104", 2, 16)]),
    "bare suppression": (HEAD.replace("[A, B]", "[A, B, C]  # smdl: ignore") + A + B, []),
    "hash in a string is not a comment": (HEAD.replace("[A, B]", "[A, B, C, '# smdl: ignore']") + A + B,
                                          [("SM104", 2, 16), ("SM104", 2, 19)]),
}


@pytest.mark.parametrize("name", CASES)
def test_case(name):
    text, expected = CASES[name]
    assert findings(text) == expected


def test_null_argument_value_passes_through():
    text = HEAD + A + "        arguments:\n            - argument:\n                name: n\n                value:\n" + B
    document, diagnostics = DIALECT.parse(text)
    assert diagnostics == []
    assert document["state_descriptions"]["A"]["arguments"] == {"n": None}


def test_values_as_yaml_gives_them():
    text = HEAD + A + textwrap.indent(textwrap.dedent("""\
        arguments:
            - argument:
                name: flags
                value: {a: True, b: 1.5, c: [x, 2], d: no}
        """), "        ") + B
    document, _ = DIALECT.parse(text)
    assert document["state_descriptions"]["A"]["arguments"] == {"flags": {"a": True, "b": 1.5, "c": ["x", 2], "d": False}}


def test_first_description_is_initial():
    document, _ = DIALECT.parse(HEAD + B + A)
    marks = {name: body.get("initial_state", False) for name, body in document["state_descriptions"].items()}
    assert marks == {"B": True, "A": False}


def test_alias_bomb_is_refused_quickly():
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 10)]
    text = "\n".join(lines) + "\nsm_id: *a9\n"
    assert findings(text)[0][0] == "SM002"
    assert "alias" in validate_file("bomb.yaml", text=text).diagnostics[0].message


def test_recursive_alias_is_refused():
    assert [c for c, _, _ in findings("sm_id: demo\nstates: &s [*s]\n")] == ["SM002"]


def test_small_aliases_are_fine():
    text = HEAD + A + "        arguments:\n            - argument:\n                name: n\n                value: &v [1, 2]\n" + B
    text += "        arguments:\n            - argument:\n                name: m\n                value: *v\n"
    assert findings(text) == []


def test_deep_nesting_is_a_finding():
    assert findings("sm_id: " + "[" * 5000 + "]" * 5000 + "\n")[0][0] == "SM002"


def test_huge_file_is_refused(monkeypatch):
    from smdl.language.dialects import yaml_load

    monkeypatch.setattr(yaml_load, "MAX_BYTES", 1000)
    result = validate_file("big.yaml", text=HEAD + A * 20)
    assert [d.code for d in result.diagnostics] == ["SM002"]
    assert "too large" in result.diagnostics[0].message


def test_non_utf8_file(tmp_path):
    path = tmp_path / "latin.yaml"
    path.write_bytes(b"sm_id: d\xe9mo\n")
    assert [d.code for d in validate_file(str(path)).diagnostics] == ["SM001"]


def test_not_a_mapping():
    assert "SM004" in [c for c, _, _ in findings("- a\n- b\n")]
    assert DIALECT.is_spec({"ci": 1}) is False and DIALECT.is_spec({"states": []}) is True


def test_claims():
    assert DIALECT.claims("x/a.yaml") and DIALECT.claims("b.YML") and not DIALECT.claims("c.toml")


def test_positions_are_in_characters():
    text = HEAD.replace("sm_id: demo", "sm_id: démo€") + A.replace("state: B", "state: Ç") + B
    assert ("SM101", 12, 24) in findings(text)


def test_boolean_names_say_how_to_quote():
    result = validate_file("s.yaml", text=HEAD + A.replace("name: failed", "name: no") + B)
    assert "quote it: `'no'`" in result.diagnostics[0].message


def test_messages_speak_yaml():
    from smdl.validate.pipeline import validate_text

    unknown = validate_text(HEAD + A.replace("state_class_name:", "speed: 3\n        state_class_name:", 1) + B, "x.yaml")
    (finding,) = [d for d in unknown.diagnostics if d.code == "SM005"]
    assert "arguments of a state go in its `arguments` list" in finding.message
    assert "[state_descriptions" not in finding.message
    empty = validate_text("sm_id: x\nstates: []\noutcomes: [DONE]\nstate_descriptions: []\n", "x.yaml")
    assert [(d.code, d.message) for d in empty.diagnostics] == [
        ("SM102", "The machine describes no states, so it has no initial state")
    ]
