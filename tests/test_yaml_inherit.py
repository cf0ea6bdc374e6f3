"""The inheritance resolver on neutral documents (smdl.language.inherit), and --parent from the commands."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from smdl.cli import cli
from smdl.language import inherit
from smdl.validate.parent import validate_file

EXAMPLES = Path(__file__).parents[1] / "examples"


def state(module="m.a", cls="A", transitions=None, arguments=None, **extra):
    body = {"state_module_name": module, "state_class_name": cls, "transitions": transitions or {}}
    if arguments is not None:
        body["arguments"] = arguments
    body.update(extra)
    return body


PARENT = {
    "sm_id": "parent",
    "states": ["A", "B", "C"],
    "outcomes": ["DONE", "FAILED"],
    "arguments": {"retries": 3, "speed": 1.0},
    "state_descriptions": {
        "A": state(transitions={"ok": "B", "bad": "FAILED"}, arguments={"x": 1, "m": {"a": 1}}, initial_state=True),
        "B": state(transitions={"ok": "C"}),
        "C": state(transitions={"ok": "DONE"}),
    },
}


def test_merge_key_by_key_in_parent_order():
    child = {
        "sm_id": "child",
        "states": ["D", "A"],
        "outcomes": ["HANDED_OVER", "DONE"],
        "arguments": {"retries": 5},
        "state_descriptions": {
            "D": state(cls="D", transitions={"ok": "HANDED_OVER"}),
            "A": {"state_class_name": "A2", "transitions": {"ok": "C"}, "arguments": {"m": {"b": 2}}},
            "B": {"remove": True},
        },
    }
    out = inherit.merge(PARENT, child)
    doc = out.document
    assert out.diagnostics == []
    assert doc["sm_id"] == "child"
    assert doc["states"] == ["A", "C", "D"]
    assert doc["outcomes"] == ["DONE", "FAILED", "HANDED_OVER"]
    assert doc["arguments"] == {"retries": 5, "speed": 1.0}
    assert list(doc["state_descriptions"]) == ["A", "C", "D"]
    a = doc["state_descriptions"]["A"]
    assert (a["state_module_name"], a["state_class_name"]) == ("m.a", "A2")
    assert a["transitions"] == {"ok": "C", "bad": "FAILED"}
    assert a["arguments"] == {"x": 1, "m": {"b": 2}}  # a mapping value is replaced whole
    assert a["initial_state"] is True
    assert PARENT["state_descriptions"]["A"]["transitions"] == {"ok": "B", "bad": "FAILED"}  # parent untouched


def test_dangling_transition_is_sm117_not_sm101():
    out = inherit.merge(PARENT, {"state_descriptions": {"B": {"remove": True}}})
    assert [(d.code, d.key) for d in out.diagnostics] == [("SM117", ("state_descriptions", "A", "transitions", "ok"))]
    assert out.dangling == {("state_descriptions", "A", "transitions", "ok")}


def test_remove_false_and_unknown_and_extra_keys():
    child = {"state_descriptions": {"B": {"remove": False}, "Z": {"remove": True}, "C": {"remove": True, "transitions": {}}}}
    out = inherit.merge(PARENT, child)
    assert sorted(d.code for d in out.diagnostics) == ["SM004", "SM115", "SM116", "SM117"]
    assert "C" not in out.document["state_descriptions"] and "B" in out.document["state_descriptions"]


def test_first_mode_makes_the_first_remaining_state_initial():
    out = inherit.merge(PARENT, {"state_descriptions": {"A": {"remove": True}, "B": {"initial_state": True}}}, inherit.FIRST)
    marks = {n: b.get("initial_state", False) for n, b in out.document["state_descriptions"].items()}
    assert marks == {"B": True, "C": False}


def test_marks_mode_child_mark_clears_inherited():
    out = inherit.merge(PARENT, {"state_descriptions": {"C": {"initial_state": True}}})
    marks = {n: b.get("initial_state", False) for n, b in out.document["state_descriptions"].items()}
    assert marks == {"A": False, "B": False, "C": True}


def test_merge_is_deterministic():
    child = {"states": ["Q", "P"], "state_descriptions": {"Q": state(), "P": state()}}
    assert [inherit.merge(PARENT, child).document["states"] for _ in range(3)] == [["A", "B", "C", "Q", "P"]] * 3


def test_inherited_dangling_transition_points_at_the_remove_and_names_the_parent():
    child = EXAMPLES / "invalid" / "sm117_transition_into_removed_state.yaml"
    parent = EXAMPLES / "yaml" / "pick_bottle.yaml"
    (finding,) = validate_file(str(child), str(parent)).diagnostics
    assert (finding.code, finding.line, finding.column) == ("SM117", 10, 9)
    assert finding.related and finding.related[0][0] == str(parent) and finding.related[0][1:3] == (14, 24)


def test_parent_with_errors_is_refused(tmp_path):
    parent = tmp_path / "parent.yaml"
    parent.write_text("sm_id: [\n")
    result = validate_file(str(EXAMPLES / "yaml" / "pick_bottle_lucy.yaml"), str(parent))
    assert [d.code for d in result.diagnostics] == ["SM001"] and "cannot be used" in result.diagnostics[0].message


def test_run_and_generate_with_parent(tmp_path):
    child, parent = str(EXAMPLES / "yaml" / "pick_bottle_lucy.yaml"), str(EXAMPLES / "yaml" / "pick_bottle.yaml")
    runner = CliRunner()
    out = tmp_path / "lucy.py"
    result = runner.invoke(cli, ["generate", "executor", child, "--parent", parent, "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert "HANDOVER" in text and "FIND_OBJECT" not in text.split("TRANSITIONS", 1)[1]
    # resolved and valid (else exit 2); the robot's state modules cannot be imported here: exit 3
    assert runner.invoke(cli, ["run", child, "--parent", parent, "-q"]).exit_code == 3
    assert runner.invoke(cli, ["run", child, "-q"]).exit_code == 2  # alone, the child has errors


def test_render_and_generate_tests_with_parent(tmp_path):
    child, parent = str(EXAMPLES / "yaml" / "pick_bottle_lucy.yaml"), str(EXAMPLES / "yaml" / "pick_bottle.yaml")
    runner = CliRunner()
    result = runner.invoke(cli, ["render", "diagram", child, "--parent", parent, "-f", "mermaid"])
    assert result.exit_code == 0, result.output
    assert "HANDOVER" in result.stdout and "FIND_OBJECT" not in result.stdout
    result = runner.invoke(cli, ["generate", "tests", child, "--parent", parent, "-o", str(tmp_path / "t")])
    assert result.exit_code == 0, result.output
    assert any("HANDOVER" in p.read_text() for p in (tmp_path / "t").rglob("*.py"))


def _typo_parent(tmp_path):
    parent = tmp_path / "parent.yaml"
    parent.write_text((EXAMPLES / "yaml" / "pick_bottle.yaml").read_text().replace("state: FIND_OBJECT", "state: FIND_OBJECTX", 1))
    return parent


def test_the_parents_own_findings_name_the_parent_at_its_lines(tmp_path):
    import json

    parent = _typo_parent(tmp_path)
    child = EXAMPLES / "yaml" / "pick_bottle_lucy.yaml"
    result = validate_file(str(child), str(parent))
    assert [d.code for d in result.diagnostics] == ["SM001"]
    (own,) = result.others
    assert own.path == str(parent) and [(d.code, d.line) for d in own.diagnostics] == [("SM101", 14)]
    report = json.loads(CliRunner().invoke(cli, ["validate", "-f", "json", str(child), "--parent", str(parent)]).stdout)
    by_file = {entry["path"]: [d["code"] for d in entry["diagnostics"]] for entry in report["files"]}
    assert by_file == {str(child): ["SM001"], str(parent): ["SM101"]}


def test_an_unparsable_parent_is_reported_under_its_own_name(tmp_path):
    parent = tmp_path / "parent.yaml"
    parent.write_text("sm_id: [\n")
    result = CliRunner().invoke(cli, ["validate", str(EXAMPLES / "yaml" / "pick_bottle_lucy.yaml"), "--parent", str(parent)])
    assert result.exit_code == 1
    assert f"{parent}:2:1: SM002" in result.stdout and "pick_bottle_lucy.yaml:1:1: SM001" in result.stdout


def test_commands_blame_the_parent_when_the_parent_has_the_errors(tmp_path):
    parent = _typo_parent(tmp_path)
    child = str(EXAMPLES / "yaml" / "pick_bottle_lucy.yaml")
    runner = CliRunner()
    for command in (["run"], ["generate", "executor"], ["generate", "tests", "-o", str(tmp_path / "t")]):
        result = runner.invoke(cli, [*command, child, "--parent", str(parent)])
        assert result.exit_code == 2, command
        assert f"smdl: the parent spec {parent} has errors; fix them first (`smdl validate {parent}`)" in result.stderr, command
        assert f"{parent}:14:24: SM101" in result.stderr, command
    drawn = runner.invoke(cli, ["render", "diagram", child, "--parent", str(parent)])
    assert drawn.exit_code == 2 and f"its parent spec {parent} has errors" in drawn.stderr


def test_a_childs_own_errors_give_the_command_that_shows_them(tmp_path):
    child = tmp_path / "child.yaml"
    child.write_text((EXAMPLES / "yaml" / "pick_bottle_lucy.yaml").read_text().replace("state: HANDOVER", "state: HANDOVERX", 1))
    parent = str(EXAMPLES / "yaml" / "pick_bottle.yaml")
    result = CliRunner().invoke(cli, ["run", str(child), "--parent", parent])
    assert result.exit_code == 2
    assert f"smdl: {child} has errors; fix them first (`smdl validate {child} --parent {parent}`)" in result.stderr


def test_convert_says_what_is_wrong_with_a_parent_that_is_not_a_spec(tmp_path):
    parent = tmp_path / "parent.yaml"
    parent.write_text("sm_id: [\n")
    result = CliRunner().invoke(cli, ["convert", str(EXAMPLES / "yaml" / "pick_bottle_lucy.yaml"), "--parent", str(parent)])
    assert result.exit_code == 2
    assert f"parent {parent} is not a readable spec (SM002 at line 2:" in result.stderr and "cannot be read" not in result.stderr
