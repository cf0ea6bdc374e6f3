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
    state = out / "test_dock_and_enter_elevator__state__dock.py"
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
    (out / "test_dock_and_enter_elevator__state__dock.py").write_text("# edited by a user: not drift\n")
    assert invoke(str(spec), "-o", str(out), "--check").exit_code == 0
    spec.write_text(spec.read_text().replace('failed = "FAILED"', 'failed = "DOCK"', 1))
    machine = out / "test_dock_and_enter_elevator__machine.py"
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


def _spec(tmp_path, text=None, name="spec.toml"):
    spec = tmp_path / name
    if text is None:
        shutil.copy(POSTERS[1], spec)
    else:
        spec.write_text(text, encoding="utf-8")
    return spec


def test_user_file_that_is_not_utf8_is_kept_as_bytes(tmp_path):
    spec, out = _spec(tmp_path), tmp_path / "tests"
    assert invoke(str(spec), "-o", str(out)).exit_code == 0
    state = out / "test_dock_and_enter_elevator__state__dock.py"
    mine = b"# \xff\xfe latin-1 caf\xe9\r\n"
    state.write_bytes(mine)
    kept = invoke(str(spec), "-o", str(out))
    assert kept.exit_code == 0 and "kept" in kept.stderr and "Traceback" not in kept.stderr
    assert state.read_bytes() == mine
    assert invoke(str(spec), "-o", str(out), "--check").exit_code == 0
    forced = invoke(str(spec), "-o", str(out), "--force")
    assert forced.exit_code == 0 and "REPLACED" in forced.stderr and state.read_bytes() != mine


def test_folder_in_the_way_is_a_clear_error_and_nothing_is_written(tmp_path):
    spec, out = _spec(tmp_path), tmp_path / "tests"
    (out / "test_dock_and_enter_elevator__state__dock.py").mkdir(parents=True)
    result = invoke(str(spec), "-o", str(out))
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert "test_dock_and_enter_elevator__state__dock.py: a folder is in the way" in result.stderr
    assert "nothing was written" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["test_dock_and_enter_elevator__state__dock.py"]
    check = invoke(str(spec), "-o", str(out), "--check")
    assert check.exit_code == 1 and "a folder is in the way" in check.stderr


def test_a_fifo_in_the_way_is_reported_not_waited_on(tmp_path):
    import os
    import subprocess
    import sys

    import pytest

    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    spec, out = _spec(tmp_path), tmp_path / "tests"
    out.mkdir()
    os.mkfifo(out / "test_dock_and_enter_elevator__state__dock.py")
    done = subprocess.run([sys.executable, "-m", "smdl", "generate", "tests", str(spec), "-o", str(out)],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "test_dock_and_enter_elevator__state__dock.py: cannot be read (not a regular file but a named pipe (fifo))" in done.stderr


def test_output_that_is_a_file_is_a_usage_error(tmp_path):
    spec = _spec(tmp_path)
    before = spec.read_bytes()
    result = invoke(str(spec), "-o", str(spec))
    assert result.exit_code == 2 and "is a file, not a folder" in result.stderr
    assert spec.read_bytes() == before


def test_spec_at_a_planned_path_is_never_overwritten(tmp_path):
    out = tmp_path / "tests"
    out.mkdir()
    text = spec_toml("m", ["A"], ["DONE"], {"A": {"ok": "DONE"}})
    spec = _spec(out, text, name="test_m__machine.py")
    result = invoke(str(spec), "-o", str(out))
    assert result.exit_code == 2 and "it is the spec the tests are generated from" in result.stderr
    assert spec.read_text() == text and sorted(p.name for p in out.iterdir()) == ["test_m__machine.py"]


def test_very_long_state_name_gets_a_short_file_name(tmp_path):
    long = "S" * 150 + "é" * 150  # 450 bytes in UTF-8
    spec = _spec(tmp_path, spec_toml("m", [long], ["DONE"], {long: {"ok": "DONE"}}))
    result = invoke(str(spec), "-o", str(tmp_path / "tests"))
    assert result.exit_code == 0, result.stderr
    names = sorted(p.name for p in (tmp_path / "tests").iterdir())
    assert len(names) == 2 and all(len(n.encode()) <= 120 for n in names)
    assert any(n.startswith("test_m__state__" + "s" * 40 + "__") for n in names)


def test_two_specs_sharing_a_folder_never_touch_each_others_files(tmp_path):
    out = tmp_path / "tests"
    first = _spec(tmp_path, spec_toml("x_state_a", ["A"], ["DONE"], {"A": {"ok": "DONE"}}), "first.toml")
    second = _spec(tmp_path, spec_toml("x", ["a_machine"], ["DONE"], {"a_machine": {"ok": "DONE"}}), "second.toml")
    assert invoke(str(first), "-o", str(out)).exit_code == 0
    mine = out / "test_x_state_a__machine.py"
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert invoke(str(second), "-o", str(out)).exit_code == 0
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name in before} == before
    assert len(list(out.iterdir())) == 4 and mine.exists()
    # a spec with the same sm_id is refused: the machine file is the other spec's
    same = _spec(tmp_path, spec_toml("x", ["B"], ["DONE"], {"B": {"ok": "DONE"}}), "third.toml")
    refused = invoke(str(same), "-o", str(out))
    assert refused.exit_code == 2 and "it was not generated from this spec" in refused.stderr
    assert len(list(out.iterdir())) == 4
