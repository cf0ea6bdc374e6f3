"""The shipped compiled validator (smdl/language/_schema_validator.py) is the schema's, and start-up stays light."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import fastjsonschema
import pytest
from conftest import EXAMPLES, ROOT

from smdl.language import _schema_validator, schema_compile
from smdl.resources import schema_path

HOW = f"the schema changed: regenerate the compiled validator with `{schema_compile.COMMAND}` and commit it"


def test_compiled_validator_is_from_the_current_schema():
    digest = hashlib.sha256(schema_path().read_bytes()).hexdigest()
    assert _schema_validator.SCHEMA_SHA256 == digest, HOW


@pytest.mark.skipif(
    fastjsonschema.VERSION != _schema_validator.VERSION,
    reason=f"fastjsonschema {fastjsonschema.VERSION} installed, the module was written by {_schema_validator.VERSION}",
)
def test_regenerating_gives_the_shipped_code():
    assert schema_compile.generate() == schema_compile.MODULE.read_text(encoding="utf-8"), HOW


def test_check_command_agrees():
    assert schema_compile.main(["--check"]) == 0, HOW


def test_validating_a_clean_file_imports_no_schema_library():
    code = (
        "import sys\n"
        "from smdl.entry import main\n"
        "try:\n"
        f"    main(['validate', {str(EXAMPLES / 'pick_and_place.toml')!r}])\n"
        "except SystemExit as exit:\n"
        "    assert exit.code == 0, exit.code\n"
        "heavy = sorted(m for m in ('fastjsonschema', 'jsonschema', 'typing', 'json', 'click', 'networkx') if m in sys.modules)\n"
        "print(heavy)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "[]"


def test_entry_names_are_f_strings_not_a_format_of_every_local():
    # fastjsonschema writes `"...{key}".format(**locals())` per table entry: a dict of every
    # local for each state and transition validated; the shipped code names them directly
    shipped = schema_compile.MODULE.read_text(encoding="utf-8")
    assert "**locals()" not in shipped
    assert 'f".state_descriptions.{data__statedescriptions_key}"' in shipped


def test_the_rewrite_keeps_the_entry_names_of_the_findings():
    from smdl.language import schema

    document = {"sm_id": "x", "states": ["A"], "outcomes": ["DONE"],
                "state_descriptions": {"A": {"state_module_name": "m", "state_class_name": "C",
                                             "transitions": {"done": 7}}}}
    with pytest.raises(_schema_validator.JsonSchemaValueException) as caught:
        _schema_validator.validate(document)
    assert caught.value.message.startswith("data.state_descriptions.A.transitions.done ")
    assert any(d.key == ("state_descriptions", "A", "transitions", "done") for d in schema.check(document))


def test_state_keys_never_decide_validity_so_the_compiled_check_leaves_them_out():
    """`stateKeys` adds no rule: `state` and `inheritedState` hold each of its constraints, and one
    of them is applied to every state it is applied to. The compiled validator skips its pass."""
    import json

    from smdl.resources import schema_path

    schema = json.loads(schema_path().read_text(encoding="utf-8"))
    definitions = schema["definitions"]
    words = ("title", "description", "$comment", "x-taplo", "x-tombi", "markdownDescription", "examples", "default")
    keys = definitions["stateKeys"]
    assert keys["type"] == "object" and set(keys) - set(words) == {"type", "properties"}
    for name in ("state", "inheritedState"):
        full = definitions[name]
        assert full["type"] == "object"
        for key, rule in keys["properties"].items():
            for constraint, value in rule.items():
                if constraint in words or (constraint == "additionalProperties" and value is True):
                    continue
                assert full["properties"][key][constraint] == value, (name, key, constraint)
    either = {"if": {"required": ["extends"]}, "then": {"$ref": "#/definitions/inheritedStates"}, "else": {"$ref": "#/definitions/completeStates"}}
    for holder in (schema, definitions["machineBody"]):
        assert holder["properties"]["state_descriptions"]["additionalProperties"] == {"$ref": "#/definitions/stateKeys"}
        assert either in holder["allOf"]
    for name, state in (("inheritedStates", "inheritedState"), ("completeStates", "state")):
        assert definitions[name]["properties"]["state_descriptions"]["additionalProperties"] == {"$ref": f"#/definitions/{state}"}
    shipped = schema_compile.MODULE.read_text(encoding="utf-8")
    assert "validate___definitions_statekeys(data__statedescriptions_value" not in shipped
