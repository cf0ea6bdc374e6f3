"""The shipped pre-commit hook: its file pattern takes specs and leaves project TOML files alone.

The last test runs the hook for real with `pre-commit try-repo` on a throwaway repository.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pytest
from conftest import EXAMPLES, ROOT

yaml = pytest.importorskip("yaml", reason="PyYAML is needed to read .pre-commit-hooks.yaml")


@pytest.fixture(scope="module")
def hook():
    hooks = yaml.safe_load((ROOT / ".pre-commit-hooks.yaml").read_text())
    (validate,) = [h for h in hooks if h["id"] == "smdl-validate"]
    return validate


def selected(hook, path: str) -> bool:
    # pre-commit matches `files` and `exclude` with re.search on the repository-relative path.
    return bool(re.search(hook["files"], path)) and not re.search(hook["exclude"], path)


def test_hook_has_the_required_keys(hook):
    assert {"id", "name", "entry", "language"} <= set(hook)
    assert hook["entry"] == "smdl validate --specs-only"


@pytest.mark.parametrize(
    "path",
    [str(p.relative_to(ROOT)) for p in sorted(EXAMPLES.rglob("*.toml"))]
    + ["config/experiment_definitions/hbrs/nav_dock_undock.toml.c022", "specs/elevator.toml.hbrs-ground-floor"],
)
def test_pattern_matches_specs(hook, path):
    assert selected(hook, path)


@pytest.mark.parametrize("path", ["pyproject.toml", "sub/pyproject.toml", "ruff.toml", ".ruff.toml", "Cargo.toml", "README.md", "x.tomlx"])
def test_pattern_skips_other_files(hook, path):
    assert not selected(hook, path)


# The hook for real: pre-commit installs smdl from a copy of this working tree into its own
# environment and runs it on a repository with specs and other projects' TOML files.

FOREIGN = {
    "rustfmt.toml": 'edition = "2021"\n',
    ".cargo/config.toml": '[build]\ntarget = "x86_64-unknown-linux-gnu"\n',
    "book.toml": '[book]\ntitle = "Manual"\n',
    "pyproject.toml": '[project]\nname = "robot"\n',
    "docs/theme.toml": '[colors]\nprimary = "#333"\n',
}


def git(cwd, *args):
    env = dict(os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@example.org", GIT_COMMITTER_NAME="t",
               GIT_COMMITTER_EMAIL="t@example.org", GIT_CONFIG_GLOBAL=os.devnull, GIT_CONFIG_NOSYSTEM="1")
    return subprocess.run(["git", *args], cwd=cwd, env=env, check=True, capture_output=True, text=True).stdout


def snapshot_of_this_tree(destination):
    """A git repository holding this working tree as it is now (committed or not), in one commit."""
    files = git(ROOT, "ls-files", "--cached", "--others", "--exclude-standard", "-z").split("\0")
    destination.mkdir()
    for name in filter(None, files):
        source = ROOT / name
        if source.is_file():
            (destination / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, destination / name)
    git(destination, "init", "-q")
    git(destination, "add", "-A")
    git(destination, "commit", "-q", "-m", "snapshot")
    return destination


def try_repo(smdl_repo, project):
    command = [sys.executable, "-m", "pre_commit", "try-repo", str(smdl_repo), "smdl-validate", "--all-files", "--color", "never"]
    env = dict(os.environ, PRE_COMMIT_HOME=str(project.parent / "pre-commit-home"))
    return subprocess.run(command, cwd=project, env=env, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def smdl_repo(tmp_path_factory):
    pytest.importorskip("pre_commit", reason="pre-commit is in the test extra: pip install -e '.[test]'")
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs git and a git checkout of smdl")
    return snapshot_of_this_tree(tmp_path_factory.mktemp("smdl") / "smdl")


def test_hook_with_pre_commit_try_repo(smdl_repo, tmp_path):
    # One run (pre-commit builds a fresh environment each time, ~20 s): two good specs, a
    # truncated one, and other projects' TOML files. Only the truncated spec may fail, and the
    # summaries must count 3 specs checked and the 4 foreign files the pattern lets through skipped.
    project = tmp_path / "robot"
    for name, text in FOREIGN.items():
        (project / name).parent.mkdir(parents=True, exist_ok=True)
        (project / name).write_text(text)
    (project / "specs").mkdir()
    shutil.copy(EXAMPLES / "pick_and_place.toml", project / "specs" / "pick.toml")
    shutil.copy(EXAMPLES / "dock_and_enter_elevator.toml", project / "specs" / "dock.toml.site-a")
    truncated = "".join((EXAMPLES / "pick_and_place.toml").read_text().splitlines(keepends=True)[:3])
    (project / "specs" / "bad.toml").write_text(truncated)
    git(project, "init", "-q")
    git(project, "add", "-A")

    run = try_repo(smdl_repo, project)
    output = run.stdout + run.stderr
    if run.returncode not in (0, 1) and "An unexpected error has occurred" in output:
        pytest.skip(f"pre-commit could not create its environment (no network?): {output[-500:]}")
    assert run.returncode == 1, output
    assert re.search(r"smdl validate\.+Failed", run.stdout), output
    findings = re.findall(r"^(\S+?):\d+:\d+: (SM\d+)", run.stdout, re.MULTILINE)
    assert findings and {path for path, _ in findings} == {"specs/bad.toml"}, output
    assert {code for _, code in findings} == {"SM003"}
    checked = sum(int(n) for n in re.findall(r"(?:in \d+ of|All checks passed:) (\d+) files?", run.stdout))
    skipped = sum(int(n) for n in re.findall(r"\((\d+) other files? skipped\)", run.stdout))
    assert (checked, skipped) == (3, 4), output
