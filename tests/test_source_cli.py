"""`smdl validate --source` and `[tool.smdl] source` in pyproject.toml."""

from __future__ import annotations

import shutil

from click.testing import CliRunner
from conftest import EXAMPLES

from smdl.cli import cli

SOURCE = EXAMPLES / "source"
BAD = SOURCE / "invalid" / "sm203_undeclared_outcome_transition.toml"


def run(args, cwd=None):
    return CliRunner().invoke(cli, ["validate", *args], catch_exceptions=False)


def test_source_option_reports_and_fails():
    result = run(["--source", str(SOURCE), str(BAD)])
    assert result.exit_code == 1 and "SM203" in result.output


def test_without_source_nothing_is_read():
    assert run([str(BAD)]).exit_code == 0


def test_missing_source_folder_is_a_usage_error(tmp_path):
    result = run(["--source", str(tmp_path / "nope"), str(BAD)])
    assert result.exit_code == 2 and "is not a directory" in result.output


def project_copy(tmp_path, config):
    shutil.copytree(SOURCE, tmp_path / "proj", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "proj" / "pyproject.toml").write_text(config, encoding="utf-8")
    return tmp_path / "proj"


def test_pyproject_table_sets_the_roots(tmp_path):
    proj = project_copy(tmp_path, '[tool.smdl]\nsource = ["."]\n')
    result = run([str(proj / "invalid" / BAD.name)])
    assert result.exit_code == 1 and "SM203" in result.output


def test_option_replaces_the_pyproject_table(tmp_path):
    proj = project_copy(tmp_path, '[tool.smdl]\nsource = ["."]\n')
    (tmp_path / "empty").mkdir()
    assert run(["--source", str(tmp_path / "empty"), str(proj / "invalid" / BAD.name)]).exit_code == 0


def test_bad_pyproject_is_a_usage_error(tmp_path):
    proj = project_copy(tmp_path, '[tool.smdl]\nsource = 3\n')
    result = run([str(proj / "fetch.toml")])
    assert result.exit_code == 2 and "must be a folder or an array of folders" in result.output
    (proj / "pyproject.toml").write_text("[tool.smdl\n", encoding="utf-8")
    assert run([str(proj / "fetch.toml")]).exit_code == 2


def test_pyproject_without_table_is_passed_over(tmp_path):
    proj = project_copy(tmp_path, '[project]\nname = "x"\n')
    assert run([str(proj / "invalid" / BAD.name)]).exit_code == 0
