"""`smdl generate executor --check`: drift detection for CI, writing nothing."""

from __future__ import annotations

from click.testing import CliRunner
from conftest import EXAMPLES

from smdl.cli import cli

SPEC = str(EXAMPLES / "pick_and_place.toml")


def invoke(*args):
    return CliRunner().invoke(cli, ["generate", "executor", *args], catch_exceptions=False)


def test_check_passes_on_a_current_file_and_fails_on_an_edited_one(tmp_path):
    target = tmp_path / "executor.py"
    assert invoke(SPEC, "-o", str(target)).exit_code == 0
    current = invoke(SPEC, "-o", str(target), "--check")
    assert current.exit_code == 0 and "up to date" in current.stderr
    target.write_text(target.read_text().replace("PICK", "PICK_EDITED", 1))
    before = target.read_text()
    stale = invoke(SPEC, "-o", str(target), "--check")
    assert stale.exit_code == 1
    assert "out of date" in stale.stderr and "PICK_EDITED" in stale.stderr
    assert target.read_text() == before  # nothing written


def test_check_of_a_missing_file_fails(tmp_path):
    result = invoke(SPEC, "-o", str(tmp_path / "missing.py"), "--check")
    assert result.exit_code == 1 and "would be created" in result.stderr
    assert not (tmp_path / "missing.py").exists()


def test_check_needs_an_output_file():
    assert invoke(SPEC, "--check").exit_code == 2
