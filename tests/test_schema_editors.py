"""The spec schema in editors: Taplo and Tombi (the two TOML language servers) read it for real.

Both lint every example clean, with the schema named by a `#:schema` comment as docs/editors.md
says, and both warn about an unknown key inside a state: the state's keys are known to them
(Tombi, in its default strict mode, warned on every state of a valid spec when a state's shape
was only reachable through `allOf`/`if`-`then`). The tools come from PyPI (`pip install taplo
tombi`, as `.ci/run` does); the tests skip where they are not installed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pytest
from conftest import EXAMPLES, ROOT

from smdl.language import schema

SCHEMA = ROOT / "schemas" / "smdl-spec.schema.json"
TOML_EXAMPLES = sorted(p for p in EXAMPLES.rglob("*.toml") if "invalid" not in p.parts)
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def tool(name):
    found = shutil.which(name, path=os.pathsep.join([os.path.dirname(sys.executable), os.environ.get("PATH", "")]))
    if found is None:
        pytest.skip(f"{name} is not installed (pip install {name})")
    return found


def with_schema_comment(folder, source, name=None, text=None):
    """``source`` copied into ``folder`` with the schema comment on its first line, beside the schema."""
    shutil.copy(SCHEMA, folder / SCHEMA.name)
    target = folder / (name or source.name)
    target.write_text(f"#:schema ./{SCHEMA.name}\n" + (source.read_text() if text is None else text))
    return target


def taplo(path):
    run = subprocess.run([tool("taplo"), "lint", "--no-auto-config", path.name], cwd=path.parent,
                         capture_output=True, text=True, timeout=120, env=dict(os.environ, RUST_LOG="warn"))
    return run.returncode, ANSI.sub("", run.stdout + run.stderr)


def tombi(path):
    run = subprocess.run([tool("tombi"), "lint", "--offline", path.name], cwd=path.parent,
                         capture_output=True, text=True, timeout=120)
    return run.returncode, ANSI.sub("", run.stdout + run.stderr)


def test_the_examples_are_all_there():
    assert len(TOML_EXAMPLES) >= 10


@pytest.mark.parametrize("lint", [taplo, tombi], ids=["taplo", "tombi"])
@pytest.mark.parametrize("path", TOML_EXAMPLES, ids=lambda p: str(p.relative_to(EXAMPLES)))
def test_every_example_lints_clean(tmp_path, lint, path):
    code, output = lint(with_schema_comment(tmp_path, path))
    assert code == 0, output
    assert not re.search(r"(?i)\b(warning|error)\b", output), output


POSTER = EXAMPLES / "pick_and_place.toml"


def misspelt(tmp_path):
    text = POSTER.read_text()
    assert text.count("    initial_state = true\n") == 1
    return with_schema_comment(tmp_path, POSTER, "typo.toml", text.replace("    initial_state = true\n", "    initial_sate = true\n"))


def test_tombi_warns_about_an_unknown_state_key_at_the_key(tmp_path):
    path = misspelt(tmp_path)
    line = path.read_text().splitlines().index("    initial_sate = true") + 1
    code, output = tombi(path)
    assert code == 1, output
    assert re.search(rf'"initial_sate" .*\n\s+at typo\.toml:{line}:5\b', output), output
    assert not re.search(r"does not allow \"(GO_TO_TABLE|SCAN_TABLE|PICK|PLACE)\"", output), output


def test_taplo_refuses_an_unknown_state_key_in_that_state(tmp_path):
    path = misspelt(tmp_path)
    header = path.read_text().splitlines().index("    [state_descriptions.GO_TO_TABLE]") + 1
    code, output = taplo(path)
    assert code == 1, output
    assert "'initial_sate' was unexpected" in output
    assert re.search(rf"typo\.toml:{header}:5\b", output), output


def test_tombi_knows_a_state_key_type(tmp_path):
    text = POSTER.read_text().replace('    state_class_name = "MoveBase"\n', "    state_class_name = 5\n", 1)
    path = with_schema_comment(tmp_path, POSTER, "typed.toml", text)
    line = text.splitlines().index("    state_class_name = 5") + 2  # the schema comment is line 1
    code, output = tombi(path)
    assert code == 1 and re.search(rf"at typed\.toml:{line}:24\b", output), output


def test_a_state_keys_are_completable_and_described_at_the_property_itself():
    document = schema.load_schema()
    reached = document["properties"]["state_descriptions"]["additionalProperties"]["$ref"]
    editor = document["definitions"][reached.rsplit("/", 1)[1]]
    state = document["definitions"]["state"]
    assert set(editor["properties"]) == set(state["properties"]) == set(document["definitions"]["inheritedState"]["properties"])
    for key, sub in editor["properties"].items():
        assert sub["title"] == state["properties"][key]["title"] and sub["description"] == state["properties"][key]["description"]
    assert editor["x-taplo"]["initKeys"] == ["state_module_name", "state_class_name", "transitions"]
    machine_states = document["definitions"]["machineBody"]["properties"]["state_descriptions"]
    assert machine_states["additionalProperties"]["$ref"] == reached
