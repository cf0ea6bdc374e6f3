"""`smdl generate tests` on composed specs through click: written, --check sees a change in any file it reads."""

from __future__ import annotations

import shutil
from pathlib import Path

from click.testing import CliRunner

from smdl.cli import cli

COMPOSITION = Path(__file__).resolve().parent.parent / "examples" / "composition"


def invoke(*args):
    return CliRunner().invoke(cli, ["generate", "tests", *args], catch_exceptions=False)


def examples(folder: Path) -> Path:
    for path in COMPOSITION.glob("*.toml"):
        shutil.copy(path, folder / path.name)
    return folder


def test_composed_spec_is_no_longer_refused(tmp_path):
    out = tmp_path / "tests"
    result = invoke(str(examples(tmp_path) / "pick_and_place.toml"), "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert "not supported" not in result.stderr
    assert f"created: {out / 'test_pick__machine.py'}" in result.stderr
    assert f"created: {out / 'test_place__machine.py'}" in result.stderr
    assert result.stderr.count("created:") == 9


def test_check_notices_a_change_in_a_referenced_file(tmp_path):
    folder, out = examples(tmp_path), tmp_path / "tests"
    spec = str(folder / "move_while_scanning.toml")
    assert invoke(spec, "-o", str(out)).exit_code == 0
    assert invoke(spec, "-o", str(out), "--check").exit_code == 0
    scan = folder / "scan.toml"
    scan.write_text(scan.read_text().replace('not_found = "LOOK"', 'not_found = "DETECT"'))
    drift = invoke(spec, "-o", str(out), "--check")
    assert drift.exit_code == 1
    assert f"{out / 'test_scan_for_object__machine.py'}: out of date with its spec" in drift.stderr
    assert "test_fetch_cup_on_the_way__machine.py" not in drift.stderr  # compositional: only scan's module changes
    assert invoke(spec, "-o", str(out), "--check", "--target", "executor").exit_code == 1


def test_extends_chain_is_named_in_the_header(tmp_path):
    folder, out = examples(tmp_path), tmp_path / "tests"
    assert invoke(str(folder / "pick_bottle_lucy.toml"), "-o", str(out)).exit_code == 0
    header = (out / "test_pick_bottle_lucy__machine.py").read_text()
    assert "# The machine is resolved first: ../pick_bottle_lucy.toml extends pick_bottle.toml." in header
    assert invoke(str(folder / "in_file_extends.toml"), "-o", str(out)).exit_code == 0
    careful = (out / "test_pick_carefully__machine.py").read_text()
    assert "# The machine is resolved first: it extends #pick." in careful


def test_library_gets_no_tests(tmp_path):
    library = tmp_path / "lib.toml"
    library.write_text((COMPOSITION / "in_file_extends.toml").read_text().split("[machines.pick]", 1)[1].join(["[machines.pick]", ""]))
    result = invoke(str(library), "-o", str(tmp_path / "tests"))
    assert result.exit_code == 2 and "library of machines" in result.stderr and "Traceback" not in result.stderr
