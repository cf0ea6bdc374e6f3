"""The start-up fast path of ``smdl validate`` (smdl.entry) against the click command.

Every option combination the shipped pre-commit hook and the docs use is run both ways,
in a project whose ``pyproject.toml`` names a source folder, and must give the same
stdout, stderr and exit code. Before the fast path took its options from the click
command's own builder, the plain forms ignored ``[tool.smdl] source``: a silent pass.
"""

from __future__ import annotations

import io
import shutil
import sys

import pytest
from conftest import EXAMPLES

from smdl.cli import cli
from smdl.entry import _fast_options, main

SOURCE = EXAMPLES / "source"
UNREAD = SOURCE / "invalid" / "sm205_unread_argument.toml"

FLAT_SPEC = """sm_id = "plain"
states = ["GO"]
outcomes = ["DONE"]

[state_descriptions.GO]
state_module_name = "fetch_states.navigation"
state_class_name = "GoTo"
initial_state = true
transitions = { succeeded = "DONE", failed = "DONE", preempted = "DONE" }
arguments = { destination = "kitchen" }
"""


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A project with ``[tool.smdl] source``, a spec its classes contradict, and other files."""
    shutil.copytree(SOURCE / "fetch_states", tmp_path / "src" / "fetch_states")
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "x"\n\n[tool.smdl]\nsource = "src"\n')
    specs = tmp_path / "specs"
    specs.mkdir()
    shutil.copy(UNREAD, specs / "unread.toml")
    (specs / "plain.toml").write_text(FLAT_SPEC)
    (specs / "rustfmt.toml").write_text('edition = "2021"\n')
    shutil.copy(EXAMPLES / "yaml" / "pick_bottle.yaml", specs / "bottle.yaml")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _stdin(monkeypatch, data: bytes):
    stream = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8")
    monkeypatch.setattr(sys, "stdin", stream)


def _fast(args, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out = capsys.readouterr()
    return out.out, out.err, exit_info.value.code


def _click(args, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(args=args, prog_name="smdl")
    out = capsys.readouterr()
    return out.out, out.err, exit_info.value.code


# The forms the fast path takes itself (the hook's `smdl validate --specs-only FILES`, the docs'
# plain `smdl validate FILE`), then the forms click parses in both runs.
FAST_FORMS = [
    ["specs/unread.toml"],
    ["--specs-only", "specs/unread.toml"],
    ["--specs-only", "specs/rustfmt.toml", "specs/unread.toml", "specs/plain.toml"],
    ["--specs-only", "specs/rustfmt.toml"],
    ["specs/unread.toml", "specs/plain.toml", "specs/bottle.yaml"],
    ["specs"],
    ["specs/plain.toml"],
    ["-"],
    ["specs/missing.toml"],
]
CLICK_FORMS = [
    *(["-f", fmt, "specs/unread.toml"] for fmt in ("text", "json", "sarif", "github")),
    ["--format", "json", "--specs-only", "specs"],
    ["--strict", "specs/unread.toml"],
    ["--strict", "--specs-only", "specs/unread.toml"],
    ["--exit-zero", "specs/unread.toml"],
    ["--ignore", "SM205", "specs/unread.toml"],
    ["--ignore", "SM2,SM107", "specs/unread.toml"],
    ["--select", "SM2", "specs/unread.toml"],
    ["--select", "SM1", "--specs-only", "specs"],
    ["--source", "src", "specs/unread.toml"],
    ["--source", "src", "-f", "github", "specs"],
    ["-f", "sarif", "--exit-zero", "specs"],
    ["--stdin-filename", "piped.toml", "-"],
]


@pytest.mark.parametrize("form", FAST_FORMS + CLICK_FORMS, ids=" ".join)
def test_fast_path_equals_click(project, monkeypatch, capsys, form):
    args = ["validate", *form]
    if "-" in form:
        _stdin(monkeypatch, UNREAD.read_bytes())
    fast = _fast(args, capsys)
    if "-" in form:
        _stdin(monkeypatch, UNREAD.read_bytes())
    assert fast == _click(args, capsys)
    assert (_fast_options(args) is not None) == (form in FAST_FORMS)


def test_plain_validate_honours_pyproject_source(project, capsys):
    out, err, code = _fast(["validate", "specs/unread.toml"], capsys)
    assert _fast_options(["validate", "specs/unread.toml"]).source_roots == ["src"]
    assert "SM205" in out and code == 0 and "2 warnings" in err
    out, _, _ = _fast(["validate", "--specs-only", "specs/unread.toml"], capsys)
    assert "SM205" in out
    strict = _click(["validate", "--strict", "--specs-only", "specs/unread.toml"], capsys)
    assert strict[2] == 1


def test_bad_pyproject_source_is_said_by_click_in_both(project, capsys):
    (project / "pyproject.toml").write_text('[tool.smdl]\nsource = "nowhere"\n')
    args = ["validate", "specs/plain.toml"]
    assert _fast_options(args) is None
    fast = _fast(args, capsys)
    assert fast == _click(args, capsys)
    assert fast[2] == 2 and "nowhere" in fast[1]


def test_without_pyproject_no_source_checks(tmp_path, monkeypatch, capsys):
    shutil.copy(UNREAD, tmp_path / "unread.toml")
    monkeypatch.chdir(tmp_path)
    assert _fast_options(["validate", "unread.toml"]).source_roots == []
    out, err, code = _fast(["validate", "unread.toml"], capsys)
    assert (out, err, code) == ("", "All checks passed: 1 file checked\n", 0)
