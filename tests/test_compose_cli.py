"""Composed specs through the commands: validate reports each file once; others refuse composites."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

from click.testing import CliRunner
from conftest import EXAMPLES

from smdl.cli import cli

COMPOSITION = EXAMPLES / "composition"


def smdl(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "smdl", *args], capture_output=True, text=True, cwd=cwd)


def test_validate_dir_reports_every_file_once(tmp_path):
    shutil.copytree(COMPOSITION, tmp_path / "c")
    done = smdl("validate", "c", "--format", "json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    paths = [f["path"] for f in json.loads(done.stdout)["files"]]
    assert sorted(paths) == sorted(f"c/{p.name}" for p in COMPOSITION.glob("*.toml"))


def test_a_library_is_a_spec_in_a_directory_walk(tmp_path):
    (tmp_path / "lib.toml").write_text('[machines.m]\nstates = ["S"]\noutcomes = ["OK"]\n', encoding="utf-8")
    done = smdl("validate", ".", "--format", "json", cwd=tmp_path)
    (only,) = json.loads(done.stdout)["files"]
    assert only["path"] == "./lib.toml" and [d["code"] for d in only["diagnostics"]] == ["SM003"]


def test_findings_in_a_referenced_file_come_with_the_use_in_sarif(tmp_path):
    (tmp_path / "sub.toml").write_text(
        'sm_id = "sub"\nstates = ["S"]\noutcomes = ["OK", "NEVER"]\n[state_descriptions.S]\nstate_module_name = "m.x"\n'
        'state_class_name = "X"\ninitial_state = true\ntransitions = { ok = "OK" }\n', encoding="utf-8")
    (tmp_path / "root.toml").write_text(
        'sm_id = "root"\nstates = ["S"]\noutcomes = ["DONE"]\n[state_descriptions.S]\nmachine = "sub.toml"\n'
        'initial_state = true\ntransitions = { OK = "DONE", NEVER = "DONE" }\n', encoding="utf-8")
    done = smdl("validate", "root.toml", "sub.toml", "--format", "sarif", cwd=tmp_path)
    (result,) = json.loads(done.stdout)["runs"][0]["results"]
    assert result["ruleId"] == "SM107"
    assert result["locations"][0]["physicalLocation"]["artifactLocation"]["uri"].endswith("sub.toml")
    related = result["relatedLocations"][0]["physicalLocation"]
    assert related["artifactLocation"]["uri"].endswith("root.toml") and related["region"]["startLine"] == 5
    text = smdl("validate", "root.toml", cwd=tmp_path)
    assert "sub.toml:3:19: SM107" in text.stdout and "root.toml:5:11: note: `sub.toml` is used here" in text.stdout


def test_generate_executor_names_every_source_file_and_check_notices_a_change_in_any(tmp_path):
    for name in ("move_while_scanning.toml", "scan.toml", "pick.toml"):
        (tmp_path / name).write_text((COMPOSITION / name).read_text(encoding="utf-8"), encoding="utf-8")
    out = tmp_path / "x.py"
    done = smdl("generate", "executor", "move_while_scanning.toml", "-o", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    head = out.read_text(encoding="utf-8").splitlines()[:6]
    assert head[2:] == ["# Its machines are read from these files, in resolution order:",
                        "#   'move_while_scanning.toml'", "#   'scan.toml'", "#   'pick.toml'"]
    check = ("generate", "executor", "move_while_scanning.toml", "-o", str(out), "--check")
    assert smdl(*check, cwd=tmp_path).returncode == 0
    edits = {"scan.toml": ('"SweepHead"', '"SweepHeadSlowly"'), "pick.toml": ("number_of_retries = 3", "number_of_retries = 4")}
    for name, (old, new) in edits.items():  # a change in a referenced file is drift too
        path = tmp_path / name
        original = path.read_text(encoding="utf-8")
        assert old in original
        path.write_text(original.replace(old, new, 1), encoding="utf-8")
        drift = smdl(*check, cwd=tmp_path)
        assert drift.returncode == 1, (name, drift.stderr)
        path.write_text(original, encoding="utf-8")
    assert smdl(*check, cwd=tmp_path).returncode == 0


def test_a_spec_that_only_extends_works_in_every_command(tmp_path):
    lucy = COMPOSITION / "pick_bottle_lucy.toml"
    for command in (("render", "diagram", str(lucy), "-o", str(tmp_path / "x.svg")), ("generate", "executor", str(lucy), "-o", str(tmp_path / "x.py")),
                    ("generate", "tests", str(lucy), "-o", str(tmp_path / "tests"))):
        done = smdl(*command)
        assert done.returncode == 0, (command, done.stderr)
    plan = (tmp_path / "x.py").read_text(encoding="utf-8")
    assert "'GRASP_OBJECT': ('lucy_manipulation.grasp', 'Pick', {'number_of_retries': 5, 'object': 'bottle', 'grasp_type': 'top'})" in plan
    assert "'FIND_OBJECT'" not in plan


def test_the_resolved_child_is_the_design_s(tmp_path):
    from smdl.validate.pipeline import validate_path

    spec = validate_path(str(COMPOSITION / "pick_bottle_lucy.toml")).spec
    assert spec.sm_id == "pick_bottle_lucy" and spec.states == ("GO_TO_TABLE", "GRASP_OBJECT", "HANDOVER")
    assert spec.outcomes == ("DONE", "FAILED", "HANDED_OVER") and spec.initial_state == "GO_TO_TABLE"
    assert spec.descriptions["GO_TO_TABLE"].transitions == {"succeeded": "GRASP_OBJECT", "failed": "GO_TO_TABLE", "failed_after_retrying": "FAILED"}
    grasp = spec.descriptions["GRASP_OBJECT"]
    assert (grasp.module, grasp.class_name, grasp.arguments) == ("lucy_manipulation.grasp", "Pick", {"object": "bottle", "grasp_type": "top"})
    assert spec.arguments == {"number_of_retries": 5} and not spec.is_composite


def test_the_tree_of_a_composed_spec_is_bound():
    from smdl.validate.pipeline import validate_path

    spec = validate_path(str(COMPOSITION / "move_while_scanning.toml")).spec
    assert spec.is_composite and spec.path == ()
    conc = spec.descriptions["MOVE_WHILE_SCANNING"].concurrence
    assert conc.outcomes == ("found", "arrived", "failed") and conc.preempt == "on_decision"
    scan = conc.branches["SCAN"].machine
    assert scan.path == ("MOVE_WHILE_SCANNING", "SCAN") and scan.parameters == {"object_class": "cup"}
    assert scan.descriptions["DETECT"].arguments == {"object_class": "cup"}
    pick = spec.descriptions["PICK"].machine
    assert pick.path == ("PICK",) and pick.source_path.endswith("pick.toml")
    assert pick.descriptions["LOOK_AT_SURFACE"].arguments == {"target": "kitchen_counter"}
    assert pick.descriptions["GRASP"].arguments["number_of_retries"] == 3
    paths = sorted("/".join(m.path) for m in spec.walk())
    assert paths == ["", "MOVE_WHILE_SCANNING/SCAN", "PICK", "SEARCH_AT_GOAL"]


def test_in_file_extends_and_inline():
    from smdl.validate.pipeline import validate_path

    spec = validate_path(str(COMPOSITION / "in_file_extends.toml")).spec
    careful = spec.descriptions["PICK_GLASS"].machine
    assert careful.sm_id == "pick_carefully"
    assert careful.descriptions["GRASP"].arguments == {"number_of_retries": 10, "max_velocity": 0.1}
    assert careful.descriptions["GRASP"].transitions["succeeded"] == "PICKED"
    inline = validate_path(str(COMPOSITION / "inline_nested.toml")).spec.descriptions["PICK"]
    assert inline.reference is None and inline.machine.sm_id == "PICK"


def test_validate_reads_each_file_once_even_a_flat_one_referenced_later(tmp_path, monkeypatch):
    from smdl import lint
    from smdl.language import read

    (tmp_path / "a_flat.toml").write_text(
        'sm_id = "flat"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\nstate_module_name = "m.x"\n'
        'state_class_name = "X"\ninitial_state = true\ntransitions = { ok = "OK" }\n', encoding="utf-8")
    (tmp_path / "b_root.toml").write_text(
        'sm_id = "root"\nstates = ["S"]\noutcomes = ["DONE"]\n[state_descriptions.S]\nmachine = "a_flat.toml"\n'
        'initial_state = true\ntransitions = { OK = "DONE" }\n', encoding="utf-8")
    calls = []
    original = read.read_bytes
    monkeypatch.setattr(read, "read_bytes", lambda path: calls.append(path) or original(path))
    results, skipped, internal = lint.collect(lint.Options([str(tmp_path)]))
    assert sorted(p.rsplit("/", 1)[-1] for p in calls) == ["a_flat.toml", "b_root.toml"]
    assert [r.path.rsplit("/", 1)[-1] for r in results] == ["a_flat.toml", "b_root.toml"]
    assert not skipped and not internal and all(r.diagnostics == [] for r in results)


def _outside_setup(tmp_path):
    repo = tmp_path / "repo"
    (repo / "specs").mkdir(parents=True)
    (repo / ".git").mkdir()
    (tmp_path / "elsewhere.toml").write_text('password = "hunter2"\nstates = "hunter2"\n', encoding="utf-8")
    spec = repo / "specs" / "use.toml"
    spec.write_text('sm_id = "u"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\nmachine = "../../elsewhere.toml"\n'
                    'initial_state = true\ntransitions = { OK = "OK" }\n', encoding="utf-8")
    return repo, spec


def test_a_reference_outside_the_repository_is_a_finding_and_is_not_read(tmp_path, monkeypatch):
    import smdl.language.read

    repo, spec = _outside_setup(tmp_path)
    read = []
    original = smdl.language.read.read_bytes
    monkeypatch.setattr(smdl.language.read, "read_bytes", lambda path: read.append(path) or original(path))
    result = CliRunner().invoke(cli, ["validate", "-f", "json", str(spec)])
    assert result.exit_code == 1
    assert "hunter2" not in result.output
    (entry,) = json.loads(result.stdout)["files"]
    (finding,) = entry["diagnostics"]
    assert finding["code"] == "SM113" and "is outside" in finding["message"] and "--references-within" in finding["message"]
    assert not any("elsewhere" in str(path) for path in read)


def test_references_within_widens_the_limit_and_a_file_that_is_no_spec_is_named_not_quoted(tmp_path):
    repo, spec = _outside_setup(tmp_path)
    result = CliRunner().invoke(cli, ["validate", "--references-within", str(tmp_path), str(spec)])
    assert result.exit_code == 1
    assert "elsewhere.toml` is neither a spec nor a library of machines" in result.stdout
    assert "hunter2" not in result.output and "password" not in result.output


def test_references_within_narrows_the_limit(tmp_path):
    folder = tmp_path / "specs"
    (folder / "lib").mkdir(parents=True)
    (folder / "lib" / "sub.toml").write_text('sm_id = "sub"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\n'
                                             'state_module_name = "m.x"\nstate_class_name = "X"\ninitial_state = true\n'
                                             'transitions = { ok = "OK" }\n', encoding="utf-8")
    (folder / "r.toml").write_text('sm_id = "r"\nstates = ["S"]\noutcomes = ["OK"]\n[state_descriptions.S]\nmachine = "lib/sub.toml"\n'
                                   'initial_state = true\ntransitions = { OK = "OK" }\n', encoding="utf-8")
    assert CliRunner().invoke(cli, ["validate", str(folder / "r.toml")]).exit_code == 0
    (folder / "only").mkdir()
    narrowed = CliRunner().invoke(cli, ["validate", "--references-within", str(folder / "only"), str(folder / "r.toml")])
    assert narrowed.exit_code == 1 and "SM113" in narrowed.stdout and "(--references-within)" in narrowed.stdout


def test_references_within_must_be_a_folder(tmp_path):
    result = CliRunner().invoke(cli, ["validate", "--references-within", str(tmp_path / "nope"), str(tmp_path)])
    assert result.exit_code == 2
