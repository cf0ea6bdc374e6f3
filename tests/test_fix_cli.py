"""``smdl validate --fix``, ``--diff`` and ``--unsafe-fixes`` on the command line.

The examples under examples/invalid whose finding has a safe fix each have the golden
``--diff`` in tests/golden/fix/ and come out valid after ``--fix``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, ROOT
from golden_support import compare

from smdl.cli import cli

INVALID = EXAMPLES / "invalid"
# the examples whose one finding carries a safe fix
SAFE_FIXES = [
    "sm005_unknown_key.toml",
    "sm101_cuts_off_states.toml",
    "sm101_undefined_target.toml",
    "sm104_typo_in_states.toml",
    "sm121_not_a_parameter.toml",
]


def invoke(*args, input=None):
    return CliRunner().invoke(cli, list(args), input=input, catch_exceptions=False, env={"NO_COLOR": "1"})


@pytest.fixture
def invalid(tmp_path, monkeypatch):
    """A copy of examples/invalid to fix, as the current folder (paths in output stay short)."""
    shutil.copytree(INVALID, tmp_path / "invalid")
    monkeypatch.chdir(tmp_path / "invalid")
    return tmp_path / "invalid"


def test_the_examples_with_a_safe_fix_are_those_listed():
    result = invoke("validate", "-f", "json", str(INVALID))
    document = json.loads(result.stdout)
    with_safe = sorted(
        f["path"].rsplit("/", 1)[-1]
        for f in document["files"]
        if any(d.get("fix", {}).get("safety") == "safe" for d in f["diagnostics"])
    )
    assert with_safe == SAFE_FIXES


@pytest.mark.parametrize("name", SAFE_FIXES)
def test_diff_of_each_example_is_golden_and_writes_nothing(invalid, name):
    before = (invalid / name).read_bytes()
    result = invoke("validate", "--diff", name)
    assert result.exit_code == 1
    assert (invalid / name).read_bytes() == before
    assert result.stderr == "Would fix 1 finding in 1 file\n"
    compare(f"fix/{name.removesuffix('.toml')}.diff", result.stdout)


@pytest.mark.parametrize("name", SAFE_FIXES)
def test_fix_of_each_example_gives_a_valid_file_and_is_idempotent(invalid, name):
    result = invoke("validate", "--fix", name)
    assert result.exit_code == 0, result.output
    (line,) = [line for line in result.stdout.splitlines() if "Fixed" in line]
    assert line.startswith(f"{name}: Fixed ")
    assert invoke("validate", name).exit_code == 0
    after = (invalid / name).read_bytes()
    again = invoke("validate", "--fix", name)
    assert again.exit_code == 0 and "Fixed" not in again.stdout
    assert (invalid / name).read_bytes() == after
    assert invoke("validate", "--diff", name).exit_code == 0


def test_fix_reports_in_the_contract_form_then_the_rest(invalid):
    result = invoke("validate", "--fix", "sm101_undefined_target.toml", "sm104_state_not_described.toml")
    lines = result.stdout.splitlines()
    assert lines[0] == "sm101_undefined_target.toml: Fixed SM101 at 16:24: GO_HOME -> GO_TO_HOME"
    assert lines[1].startswith("sm104_state_not_described.toml:5:19: SM104 ")
    assert result.exit_code == 1  # from what remains


def test_unsafe_fixes_apply_only_when_asked(invalid):
    name = "sm102_no_initial_state.toml"
    before = (invalid / name).read_text()
    assert invoke("validate", "--fix", name).exit_code == 1
    assert (invalid / name).read_text() == before
    result = invoke("validate", "--fix", "--unsafe-fixes", name)
    assert result.exit_code == 0, result.output
    assert "Fixed SM102 at 6:1: initial_state = true on ENTER_ELEVATOR" in result.stdout
    first = before.index("[state_descriptions.ENTER_ELEVATOR]")
    header_end = before.index("\n", first) + 1
    assert (invalid / name).read_text() == before[:header_end] + "initial_state = true\n" + before[header_end:]


def test_unsafe_fixes_alone_is_a_usage_error(invalid):
    result = invoke("validate", "--unsafe-fixes", "sm102_no_initial_state.toml")
    assert result.exit_code == 2 and "--unsafe-fixes" in result.stderr


def test_fix_reads_stdin_and_prints_the_fixed_text():
    spec = (INVALID / "sm101_undefined_target.toml").read_text()
    result = invoke("validate", "--fix", "-", input=spec.encode())
    assert result.stdout == spec.replace('done = "GO_HOME"', 'done = "GO_TO_HOME"')
    assert "<stdin>: Fixed SM101 at 16:24: GO_HOME -> GO_TO_HOME" in result.stderr
    assert result.exit_code == 0


def test_diff_of_stdin_prints_the_diff_only():
    spec = (INVALID / "sm101_undefined_target.toml").read_text()
    result = invoke("validate", "--diff", "--stdin-filename", "spec.toml", "-", input=spec.encode())
    assert result.exit_code == 1
    assert result.stdout.startswith("--- spec.toml\n+++ spec.toml\n@@ ")
    assert '-transitions = { done = "GO_HOME", failed = "GO_TO_HOME" }' in result.stdout


def test_stdin_with_other_paths_is_a_usage_error(invalid):
    result = invoke("validate", "--fix", "-", "sm101_undefined_target.toml", input=b"")
    assert result.exit_code == 2 and "standard input" in result.stderr


def test_fix_with_json_keeps_the_document_whole(invalid):
    result = invoke("validate", "--fix", "-f", "json", "sm101_undefined_target.toml")
    document = json.loads(result.stdout)
    assert document["summary"]["errors"] == 0
    assert "Fixed SM101 at 16:24" in result.stderr


def test_fix_keeps_a_bom_crlf_and_every_other_byte(tmp_path):
    spec = (INVALID / "sm101_undefined_target.toml").read_text().replace("\n", "\r\n")
    path = tmp_path / "spec.toml"
    path.write_bytes(b"\xef\xbb\xbf" + spec.encode())
    result = invoke("validate", "--fix", str(path))
    assert result.exit_code == 0, result.output
    assert path.read_bytes() == b"\xef\xbb\xbf" + spec.replace('"GO_HOME"', '"GO_TO_HOME"').encode()


def test_fix_of_a_folder_leaves_files_that_are_not_specs(invalid):
    (invalid / "pyproject.toml").write_text('[tool.x]\nstates = 1\n')
    before = (invalid / "pyproject.toml").read_bytes()
    invoke("validate", "--fix", "--specs-only", ".")
    assert (invalid / "pyproject.toml").read_bytes() == before
    assert invoke("validate", "sm101_undefined_target.toml").exit_code == 0


def test_select_limits_what_is_fixed(invalid):
    result = invoke("validate", "--fix", "--select", "SM104", "sm101_undefined_target.toml", "sm104_typo_in_states.toml")
    assert "Fixed SM104" in result.stdout and "Fixed SM101" not in result.stdout
    assert '"GO_HOME"' in (invalid / "sm101_undefined_target.toml").read_text()


def test_fix_in_a_subprocess_exits_with_what_remains(tmp_path):
    path = tmp_path / "spec.toml"
    shutil.copy(INVALID / "sm104_typo_in_states.toml", path)
    done = subprocess.run([sys.executable, "-m", "smdl", "validate", "--fix", str(path)], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "Fixed SM104 at 5:26: PIKC -> PICK" in done.stdout


def test_fix_of_a_clean_spec_imports_no_difflib_nor_what_validate_leaves_out():
    probe = (
        "import sys\nfrom smdl.entry import main\n"
        "try:\n    main(['validate', '--fix', sys.argv[1]])\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in ('difflib', 'yaml', 'jinja2', 'networkx', 'pygls') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", probe, str(EXAMPLES / "pick_and_place.toml")], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout + done.stderr
