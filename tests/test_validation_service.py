"""The validation service (smdl.validate): one door for every command, smdl.load() and editors.

Also the regressions it closes, each reproduced on the code before it:
N1 `# smdl: ignore` hid a schema error of a child validated over `--parent`;
N2 `smdl run --legacy --parent P --events P` wrote the events over the parent;
N4 `smdl.load()` accepted a composed spec whose referenced file has errors.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
from conftest import EXAMPLES

import smdl
from smdl.validate import Session, Source, clash

YAML = EXAMPLES / "yaml"
COMPOSITION = EXAMPLES / "composition"

CHILD_WITH_IGNORED_SCHEMA_ERROR = """sm_id: pick_bottle_lucy
state_descriptions:
    - state:
        name: GO_TO_TABLE
        bogus_key: 3  # smdl: ignore
"""

LEAF = """sm_id = "{name}"
states = ["X"]
outcomes = ["DONE"]

[state_descriptions.X]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = {{ done = "DONE" }}
"""

TOP = """sm_id = "top"
states = ["A"]
outcomes = ["DONE"]

[state_descriptions.A]
machine = "ref.toml"
initial_state = true
transitions = { DONE = "DONE" }
"""


def smdl_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "smdl", *args], capture_output=True, text=True, cwd=cwd, timeout=120)


@pytest.fixture
def composed(tmp_path):
    (tmp_path / "ref.toml").write_text(LEAF.format(name="ref"))
    (tmp_path / "top.toml").write_text(TOP)
    return tmp_path


# N1 ---------------------------------------------------------------------------------------------


def test_n1_ignore_comment_never_hides_a_schema_error_over_a_parent(tmp_path):
    child = tmp_path / "child.yaml"
    child.write_text(CHILD_WITH_IGNORED_SCHEMA_ERROR)
    checked = Session().validate(Source(str(child)), str(YAML / "pick_bottle.yaml"))
    assert [(d.code, d.line) for d in checked.result.diagnostics] == [("SM005", 5)]
    assert not checked.usable
    done = smdl_cli("validate", "--parent", str(YAML / "pick_bottle.yaml"), str(child))
    assert done.returncode == 1 and "SM005 Unknown key `bogus_key`" in done.stdout


def test_n1_ignore_comment_still_silences_a_graph_finding_over_a_parent(tmp_path):
    child = tmp_path / "child.yaml"
    text = (YAML / "pick_bottle_lucy.yaml").read_text()
    parent = str(YAML / "pick_bottle.yaml")
    found = Session().validate(Source(str(child), text + _unlisted()), parent).result.diagnostics
    assert [d.code for d in found] == ["SM105"]
    ignored = text + _unlisted("  # smdl: ignore[SM105]")
    assert Session().validate(Source(str(child), ignored), parent).result.diagnostics == []


def _unlisted(comment=""):
    return f"""    - state:
        name: LOST{comment}
        state_module_name: m
        state_class_name: C
        transitions:
            - transition:
                name: done
                state: DONE
"""


# N2 ---------------------------------------------------------------------------------------------


def test_n2_run_legacy_never_writes_events_over_the_parent(tmp_path):
    parent, child = tmp_path / "pick_bottle.yaml", tmp_path / "lucy.yaml"
    shutil.copy(YAML / "pick_bottle.yaml", parent)
    shutil.copy(YAML / "pick_bottle_lucy.yaml", child)
    before = parent.read_bytes()
    done = smdl_cli("run", "--legacy", "--parent", str(parent), str(child), "-q", "--events", str(parent))
    assert done.returncode == 2
    assert "would overwrite" in done.stderr
    assert parent.read_bytes() == before


@pytest.mark.parametrize("legacy", [[], ["--legacy"]])
def test_run_never_writes_events_over_any_input(composed, legacy):
    before = (composed / "ref.toml").read_bytes()
    done = smdl_cli("run", *legacy, "top.toml", "-q", "--events", "ref.toml", cwd=composed)
    assert done.returncode == 2 and "would overwrite" in done.stderr
    assert (composed / "ref.toml").read_bytes() == before


# N3 ---------------------------------------------------------------------------------------------

COMPOSING_YAML = """sm_id: n3
states: [A]
outcomes: [DONE]
state_descriptions:
    - state:
        name: A
        {key}: other.toml
        transitions:
            - transition:
                name: DONE
                state: DONE
"""


@pytest.mark.parametrize("key", ["machine", "concurrence"])
def test_n3_composition_keys_in_yaml_are_a_finding(tmp_path, key):
    spec = tmp_path / "n3.yaml"
    spec.write_text(COMPOSING_YAML.format(key=key))
    checked = Session().validate(Source(str(spec)))
    first = checked.result.diagnostics[0]
    assert (first.code, first.line, first.column) == ("SM005", 7, 9)
    assert f"Unknown key `{key}` in mapping `state_descriptions.A`: YAML specs do not compose" in first.message
    assert not checked.usable


def test_n3_composition_keys_at_the_top_of_yaml(tmp_path):
    spec = tmp_path / "n3.yaml"
    spec.write_text("extends: base.toml\nparameters: {speed: 1}\n" + COMPOSING_YAML.format(key="state_module_name"))
    found = [(d.code, d.line) for d in Session().validate(Source(str(spec))).result.diagnostics if d.code == "SM005"]
    assert found == [("SM005", 1), ("SM005", 2)]


@pytest.mark.parametrize("command", [
    ["run", "n3.yaml", "-q"], ["generate", "executor", "n3.yaml", "-o", "out.py"], ["export", "scxml", "n3.yaml", "-o", "out.scxml"],
])
def test_n3_commands_refuse_a_composing_yaml_spec_without_a_traceback(tmp_path, command):
    (tmp_path / "n3.yaml").write_text(COMPOSING_YAML.format(key="machine"))
    done = smdl_cli(*command, cwd=tmp_path)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and "SM005" in done.stderr


def test_n3_toml_still_composes(composed):
    assert Session().validate(Source(str(composed / "top.toml"))).usable


# N4 ---------------------------------------------------------------------------------------------


def test_n4_load_refuses_a_composed_spec_whose_reference_has_errors(composed):
    (composed / "ref.toml").write_text(LEAF.format(name="ref") + "bogus = 1\n")
    with pytest.raises(smdl.SpecError) as error:
        smdl.load(composed / "top.toml")
    assert f"{composed / 'ref.toml'}:10:1: SM005" in str(error.value)
    assert smdl_cli("validate", "top.toml", cwd=composed).returncode == 1
    assert smdl_cli("run", "top.toml", "-q", cwd=composed).returncode == 2


def test_load_accepts_the_same_spec_when_its_reference_is_clean(composed):
    assert smdl.load(composed / "top.toml").sm_id == "top"


# The service -----------------------------------------------------------------------------------


def test_a_buffer_is_validated_without_reading_the_file(tmp_path):
    path = tmp_path / "unsaved.toml"  # never written
    checked = Session().validate(Source(str(path), LEAF.format(name="buffer")))
    assert checked.usable and checked.spec.sm_id == "buffer"
    assert checked.inputs == [str(path)]
    broken = Session().validate(Source(str(path), LEAF.format(name="buffer").replace('"DONE" }', '"NOWHERE" }')))
    assert not broken.usable and [d.code for d in broken.result.diagnostics][0] == "SM101"


def test_inputs_are_the_spec_its_parent_and_every_referenced_file(tmp_path, composed):
    checked = Session().validate(Source(str(composed / "top.toml")))
    assert checked.inputs == [str(composed / "top.toml"), str(composed / "ref.toml")]
    assert clash(str(composed / "ref.toml"), checked.inputs) == str(composed / "ref.toml")
    assert checked.clash(str(composed / "other.toml")) is None and checked.clash("-") is None
    child, parent = str(YAML / "pick_bottle_lucy.yaml"), str(YAML / "pick_bottle.yaml")
    assert Session().validate(Source(child), parent).inputs == [child, parent]


def test_inputs_of_a_reference_chain_are_transitive(tmp_path):
    (tmp_path / "c.toml").write_text(LEAF.format(name="c"))
    (tmp_path / "b.toml").write_text(TOP.replace("ref.toml", "c.toml").replace('"top"', '"b"'))
    (tmp_path / "a.toml").write_text(TOP.replace("ref.toml", "b.toml").replace('"top"', '"a"'))
    checked = Session().validate(Source(str(tmp_path / "a.toml")))
    assert checked.usable
    assert checked.inputs == [str(tmp_path / n) for n in ("a.toml", "b.toml", "c.toml")]


def test_digest_is_stable_and_changes_with_any_input(composed, tmp_path):
    first = Session().validate(Source(str(composed / "top.toml"))).digest
    assert Session().validate(Source(str(composed / "top.toml"))).digest == first
    moved = tmp_path / "moved"
    shutil.copytree(composed, moved)
    assert Session().validate(Source(str(moved / "top.toml"))).digest == first  # same machine elsewhere
    (composed / "ref.toml").write_text(LEAF.format(name="ref").replace('"C"', '"D"'))
    assert Session().validate(Source(str(composed / "top.toml"))).digest != first
    (composed / "top.toml").write_text(TOP + "# a comment\n")
    assert Session().validate(Source(str(composed / "top.toml"))).digest != first


def test_digest_covers_the_parent():
    child, parent = str(YAML / "pick_bottle_lucy.yaml"), str(YAML / "pick_bottle.yaml")
    over = Session().validate(Source(child), parent)
    alone = Session().validate(Source(child))
    assert over.digest != alone.digest
    assert over.digest == Session().validate(Source(child), parent).digest


def test_one_session_reports_a_referenced_file_once(composed):
    session = Session()
    first = session.validate(Source(str(composed / "top.toml")))
    assert [r.path for r in first.results] == [str(composed / "top.toml"), str(composed / "ref.toml")]
    assert session.has_reported(str(composed / "ref.toml"))


def test_a_flat_file_validated_first_is_not_reported_again_when_referenced(composed):
    session = Session()
    session.validate(Source(str(composed / "ref.toml")))
    again = session.validate(Source(str(composed / "top.toml")))
    assert [r.path for r in again.results] == [str(composed / "top.toml")]
    assert again.inputs == [str(composed / "top.toml"), str(composed / "ref.toml")]


def test_not_a_spec_is_none_only_when_asked(tmp_path):
    (tmp_path / "book.toml").write_text('[book]\ntitle = "x"\n')
    assert Session().validate(Source(str(tmp_path / "book.toml")), only_specs=True) is None
    checked = Session().validate(Source(str(tmp_path / "book.toml")))
    assert not checked.usable and checked.result.diagnostics


def test_examples_are_usable_through_the_service():
    for path in sorted(COMPOSITION.glob("*.toml")):
        checked = Session().validate(Source(str(path)))
        assert checked.usable or checked.spec is None, path  # a library has no root machine


# One `# smdl: ignore` grammar ------------------------------------------------------------------


@pytest.mark.parametrize("comment", [
    "# smdl: ignore[SM106]", "#smdl:ignore[sm106]", "# smdl: ignore[ SM107 , SM106 ]", "# smdl: ignore",
    "# why: smdl: ignore[SM106]", "# smdl: ignore[SM107]", "# smdl ignore[SM106]", "# smdl: ignore[]",
])
def test_toml_and_yaml_read_a_suppression_the_same_way(comment):
    from smdl.language.dialects import for_path

    toml_text = f'sm_id = "x"  {comment}\n'
    yaml_text = f"sm_id: x  {comment}\n"
    toml = for_path("a.toml")
    yaml_dialect = for_path("a.yaml")
    from_toml = toml.locator(toml_text, toml.parse(toml_text)[0]).suppressions(1)
    document, _ = yaml_dialect.parse(yaml_text)
    from_yaml = yaml_dialect.locator(yaml_text, document).suppressions(1)
    assert from_toml == from_yaml


def test_generate_tests_never_replaces_a_referenced_spec_even_with_force(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    referenced = out / "test_top__state__b.py"  # named like the state test `generate tests` plans for B
    referenced.write_text(LEAF.format(name="leaf"))
    top = TOP.replace('"ref.toml"', '"out/test_top__state__b.py"').replace('states = ["A"]', 'states = ["A", "B"]')
    top = top.replace('transitions = { DONE = "DONE" }', 'transitions = { DONE = "B" }')
    top += '\n[state_descriptions.B]\nstate_module_name = "m"\nstate_class_name = "C"\ntransitions = { done = "DONE" }\n'
    (tmp_path / "top.toml").write_text(top)
    assert smdl_cli("validate", "top.toml", cwd=tmp_path).returncode == 0
    done = smdl_cli("generate", "tests", "top.toml", "-o", "out", "--force", cwd=tmp_path)
    assert done.returncode == 2 and "test_top__state__b.py" in done.stderr
    assert referenced.read_text() == LEAF.format(name="leaf")
