"""`smdl generate tests` through click: writing, keeping users' files, --force, --check."""

from __future__ import annotations

import shutil

from click.testing import CliRunner

from smdl.cli import cli
from tests.testgen_support.specs import POSTERS, spec_toml


def invoke(*args):
    return CliRunner().invoke(cli, ["generate", "tests", *args], catch_exceptions=False)


def test_writes_suite_and_says_what_it_did(tmp_path):
    spec = tmp_path / "spec.toml"
    shutil.copy(POSTERS[1], spec)
    out = tmp_path / "tests"
    result = invoke(str(spec), "-o", str(out))
    assert result.exit_code == 0 and result.stdout == ""
    assert result.stderr.count("created:") == 3
    again = invoke(str(spec), "-o", str(out))
    assert again.stderr.count("unchanged:") == 3
    state = out / "test_dock_and_enter_elevator_state_dock.py"
    state.write_text("# my tests\n")
    kept = invoke(str(spec), "-o", str(out))
    assert f"kept (yours; --force overwrites it): {state}" in kept.stderr and state.read_text() == "# my tests\n"
    forced = invoke(str(spec), "-o", str(out), "--force")
    assert f"REPLACED (--force: your edits in it are gone): {state}" in forced.stderr
    assert state.read_text() != "# my tests\n"


def test_check_mode(tmp_path):
    spec = tmp_path / "spec.toml"
    shutil.copy(POSTERS[1], spec)
    out = tmp_path / "tests"
    missing = invoke(str(spec), "-o", str(out), "--check")
    assert missing.exit_code == 1 and "missing: it would be created" in missing.stderr and not out.exists()
    invoke(str(spec), "-o", str(out))
    assert invoke(str(spec), "-o", str(out), "--check").exit_code == 0
    (out / "test_dock_and_enter_elevator_state_dock.py").write_text("# edited by a user: not drift\n")
    assert invoke(str(spec), "-o", str(out), "--check").exit_code == 0
    spec.write_text(spec.read_text().replace('failed = "FAILED"', 'failed = "DOCK"', 1))
    machine = out / "test_dock_and_enter_elevator_machine.py"
    before = machine.read_text()
    drift = invoke(str(spec), "-o", str(out), "--check")
    assert drift.exit_code == 1 and f"{machine}: out of date with its spec" in drift.stderr
    assert machine.read_text() == before
    assert invoke(str(spec), "-o", str(out), "--check", "--target", "executor").exit_code == 1


def test_invalid_spec_gets_no_tests(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(spec_toml("bad", ["A"], ["DONE"], {"A": {"done": "DONNE"}}))
    result = invoke(str(spec), "-o", str(tmp_path / "tests"))
    assert result.exit_code == 2 and "SM101" in result.stderr and "has errors" in result.stderr
    assert not (tmp_path / "tests").exists()


def test_output_is_required():
    result = invoke(str(POSTERS[0]))
    assert result.exit_code == 2 and "-o" in result.stderr


def test_endless_machine_gets_tests_not_a_traceback(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_toml("endless", ["A", "B"], [], {"A": {"go": "B"}, "B": {"go": "A"}}))
    result = invoke(str(spec), "-o", str(tmp_path / "tests"))
    assert result.exit_code == 0, result.stderr
    assert "SM111" in result.stderr and result.stderr.count("created:") == 3
