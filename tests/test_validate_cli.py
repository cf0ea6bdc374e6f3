"""`smdl validate` from the command line: formats, exit codes, options."""

from __future__ import annotations

import json
import shutil

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, SARIF_SCHEMA

from smdl.cli import cli
from smdl.entry import main as entry_main

POSTER = str(EXAMPLES / "pick_and_place.toml")
UNDEFINED = str(EXAMPLES / "invalid" / "sm101_undefined_target.toml")
UNREACHABLE = str(EXAMPLES / "invalid" / "sm106_unreachable_state.toml")


def invoke(*args, input=None, env=None):
    runner = CliRunner()
    return runner.invoke(cli, list(args), input=input, env=env, catch_exceptions=False)


def test_clean_file_exits_0_with_summary_on_stderr():
    result = invoke("validate", POSTER)
    assert result.exit_code == 0
    assert result.stdout == ""
    assert "All checks passed: 1 file checked" in result.stderr


def test_error_exits_1_and_prints_path_line_col_code():
    result = invoke("validate", UNDEFINED)
    assert result.exit_code == 1
    assert result.stdout.startswith(f"{UNDEFINED}:16:24: SM101 Transition `done` of state `UNDOCK`")
    assert "did you mean `GO_TO_HOME`?" in result.stdout
    assert "Found 1 error in 1 of 1 file" in result.stderr


def test_warnings_pass_unless_strict():
    assert invoke("validate", UNREACHABLE).exit_code == 0
    assert invoke("validate", "--strict", UNREACHABLE).exit_code == 1
    assert invoke("validate", "--exit-zero", UNDEFINED).exit_code == 0


def test_missing_file_is_an_io_error_exit_2(tmp_path):
    result = invoke("validate", str(tmp_path / "nope.toml"))
    assert result.exit_code == 2
    assert "SM001 Cannot read file" in result.stdout


def test_unknown_selector_is_a_usage_error():
    result = invoke("validate", "--select", "XX9", POSTER)
    assert result.exit_code == 2
    assert "unknown rule selector" in result.stderr


def test_select_and_ignore_by_prefix():
    text = invoke("validate", "--ignore", "SM1", UNDEFINED)
    assert text.exit_code == 0 and text.stdout == ""
    text = invoke("validate", "--select", "SM101,SM106", UNDEFINED)
    assert "SM101" in text.stdout


def test_inline_suppression(tmp_path):
    spec = (EXAMPLES / "invalid" / "sm106_unreachable_state.toml").read_text()
    spec = spec.replace("[state_descriptions.UNDOCK]\n", "[state_descriptions.UNDOCK]  # smdl: ignore[SM106]\n")
    path = tmp_path / "s.toml"
    path.write_text(spec)
    result = invoke("validate", "--strict", str(path))
    assert result.exit_code == 0, result.stdout
    path.write_text(spec.replace("ignore[SM106]", "ignore[SM101]"))
    assert invoke("validate", "--strict", str(path)).exit_code == 1
    path.write_text(spec.replace("ignore[SM106]", "ignore"))
    assert invoke("validate", "--strict", str(path)).exit_code == 0


def test_suppression_inside_a_string_does_not_count(tmp_path):
    spec = (EXAMPLES / "invalid" / "sm101_undefined_target.toml").read_text()
    spec = spec.replace('state_class_name = "UnDock"', 'state_class_name = "UnDock"\ninitial_state = true # smdl: ignore')
    spec = spec.replace("initial_state = true\ntransitions", "transitions")
    spec = spec.replace('done = "GO_HOME"', 'done = "GO_HOME # smdl: ignore"')
    path = tmp_path / "s.toml"
    path.write_text(spec)
    assert invoke("validate", str(path)).exit_code == 1


def test_stdin_with_filename():
    text = (EXAMPLES / "invalid" / "sm101_undefined_target.toml").read_bytes()
    result = invoke("validate", "-", "--stdin-filename", "robot/spec.toml", input=text)
    assert result.exit_code == 1
    assert result.stdout.startswith("robot/spec.toml:16:24: SM101")


def test_directory_is_searched_and_other_toml_skipped(tmp_path):
    shutil.copy(POSTER, tmp_path / "a.toml")
    (tmp_path / "sub").mkdir()
    shutil.copy(UNDEFINED, tmp_path / "sub" / "b.toml.site")
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "x"\n')
    (tmp_path / "notes.txt").write_text("state_descriptions")
    result = invoke("validate", "--format", "json", str(tmp_path))
    document = json.loads(result.stdout)
    assert [f["path"] for f in document["files"]] == [str(tmp_path / "a.toml"), str(tmp_path / "sub" / "b.toml.site")]
    assert document["summary"]["files_skipped"] == 1
    assert document["summary"]["skipped"] == [str(tmp_path / "pyproject.toml")]
    assert result.exit_code == 1


def test_directory_without_specs(tmp_path):
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "x"\n')
    result = invoke("validate", str(tmp_path))
    assert result.exit_code == 2
    assert "no spec files found" in result.stderr


def test_json_document_shape():
    result = invoke("validate", "--format", "json", UNDEFINED, POSTER)
    document = json.loads(result.stdout)
    assert set(document) == {"files", "summary"}
    by_path = {f["path"]: f["diagnostics"] for f in document["files"]}
    assert by_path[POSTER] == []
    diagnostic = by_path[UNDEFINED][0]
    assert set(diagnostic) == {"code", "severity", "message", "line", "column", "end_line", "end_column", "key", "related", "fix"}
    assert diagnostic["related"] == []
    # the optional `fix` (only on a finding that has one): what `smdl validate --fix` would change
    assert diagnostic["fix"] == {
        "message": "GO_HOME -> GO_TO_HOME",
        "safety": "safe",
        "edits": [{"line": 16, "column": 24, "end_line": 16, "end_column": 33, "new_text": '"GO_TO_HOME"'}],
    }
    assert "fix" not in by_path[POSTER] and all("fix" not in d for d in by_path[POSTER])
    assert diagnostic["key"] == "state_descriptions.UNDOCK.transitions.done"
    assert (diagnostic["line"], diagnostic["column"], diagnostic["end_line"], diagnostic["end_column"]) == (16, 24, 16, 33)
    assert document["summary"]["errors"] == 1


def test_json_is_valid_when_a_file_cannot_be_read(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'sm_id = "d\xe9mo"\n')
    result = invoke("validate", "--format", "json", str(bad), str(tmp_path / "missing.toml"))
    document = json.loads(result.stdout)
    codes = [d["code"] for f in document["files"] for d in f["diagnostics"]]
    assert codes == ["SM001", "SM001"]
    assert result.exit_code == 2


def test_github_annotations_are_escaped(tmp_path):
    spec = (EXAMPLES / "invalid" / "sm101_undefined_target.toml").read_text().replace("GO_HOME", "GO,HOME:100%")
    path = tmp_path / "a,b:c.toml"
    path.write_text(spec)
    result = invoke("validate", "--format", "github", str(path))
    line = result.stdout.strip()
    assert line.startswith("::error file=")
    assert "a%2Cb%3Ac.toml" in line
    assert ",line=16,col=24,endLine=16,endColumn=38,title=smdl (SM101)::" in line
    assert "`GO,HOME:100%25`" in line


def test_github_lists_errors_before_warnings():
    result = invoke("validate", "--format", "github", UNREACHABLE, UNDEFINED)
    levels = [line.split(" ", 1)[0] for line in result.stdout.splitlines()]
    assert levels == sorted(levels, key=lambda level: level != "::error")
    assert levels[0] == "::error" and "::warning" in levels


def test_sarif_validates_against_the_official_schema():
    jsonschema = pytest.importorskip("jsonschema")
    if not SARIF_SCHEMA.is_file():
        pytest.skip("the SARIF 2.1.0 schema (../shared/reference) is not present in this checkout")
    result = invoke("validate", "--format", "sarif", UNDEFINED, UNREACHABLE, POSTER)
    document = json.loads(result.stdout)
    schema = json.loads(SARIF_SCHEMA.read_text())
    jsonschema.Draft7Validator(schema).validate(document)
    run = document["runs"][0]
    assert document["version"] == "2.1.0"
    assert run["columnKind"] == "unicodeCodePoints"
    rules = run["tool"]["driver"]["rules"]
    assert {r["id"] for r in rules} >= {"SM001", "SM101", "SM108"}
    first = run["results"][0]
    assert rules[first["ruleIndex"]]["id"] == first["ruleId"]
    location = first["locations"][0]["physicalLocation"]
    assert not location["artifactLocation"]["uri"].startswith("/")
    assert location["region"]["startLine"] >= 1


def test_color_only_when_asked_or_on_a_terminal():
    plain = invoke("validate", UNDEFINED)
    assert "\x1b[" not in plain.stdout
    coloured = invoke("validate", "--color", "always", UNDEFINED)
    assert "\x1b[" in coloured.stdout
    json_out = invoke("validate", "--color", "always", "--format", "json", UNDEFINED)
    assert "\x1b[" not in json_out.stdout


def test_no_color_env_wins_over_auto(monkeypatch):
    from smdl.lint import use_color

    class Tty:
        def isatty(self):
            return True

    monkeypatch.delenv("NO_COLOR", raising=False)
    assert use_color("auto", Tty())
    monkeypatch.setenv("NO_COLOR", "1")
    assert not use_color("auto", Tty())
    monkeypatch.setenv("NO_COLOR", "")
    assert use_color("auto", Tty())


def test_fast_path_prints_what_click_prints(capsys):
    with pytest.raises(SystemExit) as exit_info:
        entry_main(["validate", UNDEFINED, POSTER])
    fast = capsys.readouterr()
    assert exit_info.value.code == 1
    slow = invoke("validate", "--format", "text", UNDEFINED, POSTER)
    assert fast.out == slow.stdout
    assert fast.err == slow.stderr


def test_version_and_rules():
    from smdl import __version__

    assert invoke("--version").stdout.strip() == f"smdl, version {__version__}"
    listing = invoke("rules").stdout
    assert "SM108  trap-state" in listing
    one = invoke("rules", "sm108").stdout
    assert "Bad:" in one and "Good:" in one
    assert invoke("rules", "SM999").exit_code == 2
    data = json.loads(invoke("rules", "--format", "json").stdout)
    assert data[0]["code"] == "SM001"


def test_schema_command_prints_the_shipped_schema():
    from smdl.resources import schema_path

    result = invoke("schema")
    assert json.loads(result.stdout) == json.loads(schema_path().read_text())


def test_every_option_has_help():
    for command in (["rules"], ["validate"], ["schema"]):
        help_text = invoke(*command, "--help").stdout
        assert "-h, --help" in help_text
    rules_help = " ".join(invoke("rules", "--help").stdout.split())
    assert "json: the same as a list of objects" in rules_help
    validate_help = " ".join(invoke("validate", "--help").stdout.split())
    assert "--specs-only" in validate_help and "always reported" in validate_help
    assert "130 interrupted" in validate_help
