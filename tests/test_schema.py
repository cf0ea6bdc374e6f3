"""The JSON Schema: well-formed draft-07, documented, and in sync with the loader."""

from __future__ import annotations

import json

import jsonschema
import pytest
import tomli
from conftest import examples, valid_examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.language import model, schema


def test_schema_is_valid_draft_07_with_an_id():
    document = schema.load_schema()
    assert document["$schema"] == "http://json-schema.org/draft-07/schema#"
    assert document["$id"]
    jsonschema.Draft7Validator.check_schema(document)


def _properties(node, path=()):
    for key, sub in node.get("properties", {}).items():
        yield path + (key,), sub
        yield from _properties(sub, path + (key,))
    for key, sub in node.get("definitions", {}).items():
        yield ("definitions", key), sub
        yield from _properties(sub, ("definitions", key))


def test_every_key_has_a_title_and_description():
    for path, sub in _properties(schema.load_schema()):
        assert sub.get("title") and sub.get("description"), path


class _Recording(dict):
    """A table that notes every key the model asks it for."""

    def __init__(self, data, asked):
        super().__init__(data)
        self.asked = asked

    def get(self, key, default=None):
        self.asked.add(key)
        return super().get(key, default)

    def __getitem__(self, key):
        self.asked.add(key)
        return super().__getitem__(key)

    def __contains__(self, key):
        self.asked.add(key)
        return super().__contains__(key)


def test_model_reads_exactly_the_keys_the_schema_allows():
    top, state = set(), set()
    raw = {"state_module_name": "m", "state_class_name": "C", "transitions": {"ok": "DONE"}}
    document = _Recording(
        {"sm_id": "a", "states": ["A", "B"], "outcomes": ["DONE"], "state_descriptions": {"A": _Recording(raw, state), "B": _Recording(raw, state)}},
        top,
    )
    model.build(document)
    definition = schema.load_schema()
    # `extends`, `machines`, `remove` and `replace` are resolved before the model (smdl.compose, smdl.language.inherit)
    assert top == set(definition["properties"]) - {"extends", "machines"}
    assert state == set(definition["definitions"]["state"]["properties"]) - {"remove", "replace"}


@pytest.mark.parametrize("path", valid_examples(), ids=lambda p: p.name)
def test_every_example_satisfies_the_schema(path):
    jsonschema.Draft7Validator(schema.load_schema()).validate(tomli.loads(path.read_text()))


names = st.text(min_size=0, max_size=6)
values = st.one_of(st.booleans(), st.integers(), names, st.lists(names, max_size=3), st.dictionaries(names, names, max_size=3))


@st.composite
def documents(draw):
    """Spec-like documents, often valid, often slightly wrong."""
    state_names = draw(st.lists(st.sampled_from(["A", "B", "C", ""]), max_size=3, unique=True))
    doc = {
        "sm_id": draw(st.one_of(names, st.integers())),
        "states": draw(st.one_of(st.just(state_names), values)),
        "outcomes": draw(st.one_of(st.just(["DONE"]), values)),
    }
    descriptions = {}
    for state_name in state_names:
        state = {
            "state_module_name": draw(st.sampled_from(["pkg.mod", "pkg. mod", "", 3, "mod\n", "a.b\n\n", "\nmod"])),
            "state_class_name": draw(st.sampled_from(["Cls", "a b", True, "Cls\n"])),
            "transitions": draw(st.one_of(st.dictionaries(names, names, max_size=2), values)),
        }
        if draw(st.booleans()):
            state[draw(st.sampled_from(["initial_state", "initial_sate", "arguments"]))] = draw(values)
        if draw(st.booleans()):
            del state[draw(st.sampled_from(sorted(state)))]
        descriptions[state_name] = state
    doc["state_descriptions"] = draw(st.one_of(st.just(descriptions), values))
    if draw(st.booleans()):
        doc[draw(st.sampled_from(["arguments", "success_outcomes", "extra"]))] = draw(values)
    return doc


@settings(max_examples=examples(300), deadline=None)
@given(documents())
def test_fast_and_full_validators_agree(document):
    full = jsonschema.Draft7Validator(schema.load_schema())
    assert schema.is_valid(document) == full.is_valid(document)
    assert bool(schema.check(document)) == (not full.is_valid(document))


def test_schema_ships_as_json():
    from smdl.resources import schema_path

    assert json.loads(schema_path().read_text())["title"]


def test_a_misspelt_required_key_is_one_finding():
    from smdl.validate.pipeline import validate_text

    text = 'sm_id = "a"\nstates = ["A"]\noutcomes = ["DONE"]\n[state_descriptions.A]\nstate_module_name = "m"\n'
    text += 'state_class_name = "C"\ninitial_state = true\ntrasitions = { a = "DONE" }\n'
    (finding,) = validate_text(text).diagnostics
    assert (finding.code, finding.line, finding.column) == ("SM005", 8, 1)
    assert "did you mean `transitions`?" in finding.message


def _both(document) -> tuple:
    """(fast validator's verdict, full validator's verdict)."""
    return schema.is_valid(document), jsonschema.Draft7Validator(schema.load_schema()).is_valid(document)


def _one_state(**state) -> dict:
    described = {"state_module_name": "pkg.mod", "state_class_name": "Cls", "transitions": {"ok": "DONE"}, **state}
    return {"sm_id": "a", "states": ["A"], "outcomes": ["DONE"], "state_descriptions": {"A": described}}


@pytest.mark.parametrize("value", ["mod\n", "pkg.mod\n", "mod\n\n", "\nmod", "mo\nd", "mod\r\n", "mod "])
def test_a_module_name_with_a_line_break_fails_in_both_validators(value):
    assert _both(_one_state(state_module_name=value)) == (False, False)
    assert _both(_one_state(state_class_name=value.replace(".", ""))) == (False, False)


@pytest.mark.parametrize("value", ["mod", "pkg.mod", "_p.m2._x"])
def test_a_dotted_module_name_passes_in_both_validators(value):
    assert _both(_one_state(state_module_name=value)) == (True, True)


def test_patterns_refuse_a_final_line_break_in_every_regex_dialect():
    # Python's `$` matches before a final newline, ECMA 262's does not; the lookahead makes them agree.
    import re

    state = schema.load_schema()["definitions"]["state"]["properties"]
    for key in ("state_module_name", "state_class_name"):
        pattern = state[key]["pattern"]
        assert pattern.endswith("$(?!\\n)"), key
        assert re.search(pattern, "Mod") and not re.search(pattern, "Mod\n")


@pytest.mark.parametrize(
    "document",
    [
        _one_state(transitions={"": "DONE"}),
        {**_one_state(), "state_descriptions": {"": _one_state()["state_descriptions"]["A"]}},
    ],
    ids=["transition", "state"],
)
def test_empty_names_fail_in_both_validators(document):
    assert _both(document) == (False, False)


def test_argument_names_are_not_constrained():
    # The language says nothing about argument keys: they are passed through untouched.
    assert _both(_one_state(arguments={"": 1})) == (True, True)


def _findings(text):
    from smdl.validate.pipeline import validate_text

    return [(d.code, d.line, d.column, d.message, d.key) for d in validate_text(text).diagnostics]


HEAD = 'sm_id = "a"\nstates = ["A"]\noutcomes = ["DONE"]\n[state_descriptions.A]\nstate_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\n'


def test_an_empty_outcome_name_is_sm004_at_the_key():
    (finding,) = _findings(HEAD + 'transitions = { "" = "DONE", ok = "DONE" }\n')
    assert finding == (
        "SM004",
        8,
        17,
        "Empty key in table `state_descriptions.A.transitions`: an outcome name must not be empty",
        ("state_descriptions", "A", "transitions", ""),
    )


def test_an_empty_state_name_is_sm004_at_its_header_and_no_names_finding():
    text = HEAD + 'transitions = { ok = "DONE" }\n[state_descriptions.""]\nstate_module_name = "m"\nstate_class_name = "C"\n'
    text += 'transitions = { ok = "DONE" }\n'
    (finding,) = _findings(text)
    assert finding[:4] == ("SM004", 9, 21, "Empty key in table `state_descriptions`: a state name must not be empty")


def test_a_module_name_with_a_final_line_break_is_sm004():
    text = HEAD.replace('state_module_name = "m"', 'state_module_name = "mod\\n"') + 'transitions = { ok = "DONE" }\n'
    (finding,) = _findings(text)
    assert finding[:3] == ("SM004", 5, 21)
    assert finding[3] == (
        "`state_descriptions.A.state_module_name` must be a dotted Python module name such as `pkg.module` "
        "(no spaces or line breaks), not `mod\\n`"
    )
