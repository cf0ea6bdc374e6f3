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


def _module_replaced(tmp_path, make):
    """A copy of the fetch example whose `fetch_states.navigation` module is what ``make`` puts there."""
    proj = project_copy(tmp_path, "")
    module = proj / "fetch_states" / "navigation.py"
    module.unlink()
    make(module)
    return proj


def _validate_in_a_process(proj):
    """In a subprocess with a timeout: a regression must fail the test, not hang the suite."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "smdl", "validate", "--source", str(proj), str(proj / "fetch.toml")],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)


def test_a_module_that_is_a_fifo_is_a_finding_not_a_hang(tmp_path):
    import os

    import pytest

    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    proj = _module_replaced(tmp_path, lambda path: os.mkfifo(path))
    done = _validate_in_a_process(proj)
    assert done.returncode == 0, done.stderr  # SM209 is a warning
    assert "SM209 Module `fetch_states.navigation` of state `GO_TO_TABLE` cannot be read (not a regular file but a named pipe (FIFO))" in done.stdout


def test_a_module_linked_to_an_endless_device_is_not_read(tmp_path):
    import os

    import pytest

    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero here")
    proj = _module_replaced(tmp_path, lambda path: path.symlink_to("/dev/zero"))
    done = _validate_in_a_process(proj)
    assert done.returncode == 0, done.stderr  # SM209 is a warning
    assert "cannot be read (not a regular file but a character device)" in done.stdout


def test_a_module_over_the_size_cap_is_not_read(tmp_path, monkeypatch):
    import smdl.language.read

    proj = _module_replaced(tmp_path, lambda path: path.write_text("x = 1\n" * 10_000))
    cap = max(p.stat().st_size for p in proj.rglob("*") if p.name != "navigation.py" and p.is_file())
    monkeypatch.setattr(smdl.language.read, "MAX_BYTES", cap)
    result = run(["--source", str(proj), str(proj / "fetch.toml")])
    assert f"`fetch_states.navigation` of state `GO_TO_TABLE` cannot be read (larger than {cap:,} bytes, the most smdl reads from one file)" in result.output


def test_a_pyproject_over_the_size_cap_is_a_usage_error(tmp_path, monkeypatch):
    import smdl.language.read

    proj = project_copy(tmp_path, '[tool.smdl]\nsource = ["."]\n' + "# padding\n" * 300)
    monkeypatch.setattr(smdl.language.read, "MAX_BYTES", (proj / "fetch.toml").stat().st_size)
    result = run([str(proj / "fetch.toml")])
    assert result.exit_code == 2
    assert f"cannot read pyproject.toml: larger than {(proj / 'fetch.toml').stat().st_size:,} bytes, the most smdl reads from one file" in result.output.replace(str(proj) + "/", "")


def test_check_against_a_fifo_says_so_and_does_not_hang(tmp_path):
    import os
    import subprocess
    import sys

    import pytest

    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    os.mkfifo(tmp_path / "out.py")
    done = subprocess.run([sys.executable, "-m", "smdl", "generate", "executor", str(EXAMPLES / "pick_and_place.toml"),
                           "--check", "-o", str(tmp_path / "out.py")], capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)
    assert done.returncode == 1 and "not a regular file but a named pipe (fifo)" in done.stderr
