"""The JSON Schema: well-formed draft-07, documented, and in sync with the loader."""

from __future__ import annotations

import json

import jsonschema
import pytest
import tomli
from conftest import valid_examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl import model, schema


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


def test_loader_reads_exactly_the_keys_the_schema_allows():
    allowed = schema.allowed_keys()
    assert sorted(model.TOP_KEYS) == allowed["top"]
    assert sorted(model.STATE_KEYS) == allowed["state"]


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
            "state_module_name": draw(st.sampled_from(["pkg.mod", "pkg. mod", "", 3])),
            "state_class_name": draw(st.sampled_from(["Cls", "a b", True])),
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


@settings(max_examples=300, deadline=None)
@given(documents())
def test_fast_and_full_validators_agree(document):
    full = jsonschema.Draft7Validator(schema.load_schema())
    assert schema.is_valid(document) == full.is_valid(document)
    assert bool(schema.check(document)) == (not full.is_valid(document))


def test_schema_ships_as_json():
    from smdl.resources import schema_path

    assert json.loads(schema_path().read_text())["title"]


def test_a_misspelt_required_key_is_one_finding():
    from smdl.pipeline import validate_text

    text = 'sm_id = "a"\nstates = ["A"]\noutcomes = ["DONE"]\n[state_descriptions.A]\nstate_module_name = "m"\n'
    text += 'state_class_name = "C"\ninitial_state = true\ntrasitions = { a = "DONE" }\n'
    (finding,) = validate_text(text).diagnostics
    assert (finding.code, finding.line, finding.column) == ("SM005", 8, 1)
    assert "did you mean `transitions`?" in finding.message
