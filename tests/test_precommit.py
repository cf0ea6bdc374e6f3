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

CORPUS = ROOT.parent / "shared" / "corpus"
needs_corpus = pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared corpus (../shared/corpus) is not present")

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
    + [str(p.relative_to(ROOT)) for p in sorted([*EXAMPLES.rglob("*.yaml"), *EXAMPLES.rglob("*.yml")])]
    + [
        "config/experiment_definitions/hbrs/nav_dock_undock.toml.c022",
        "specs/elevator.toml.hbrs-ground-floor",
        "mdr_store_groceries/config/store_groceries_sm.yml",
    ],
)
def test_pattern_matches_specs(hook, path):
    assert selected(hook, path)


def test_pattern_matches_the_yaml_examples(hook):
    yaml_examples = [p for p in EXAMPLES.rglob("*") if p.suffix in (".yaml", ".yml")]
    assert len(yaml_examples) >= 3  # examples/yaml and the YAML cases of examples/invalid
    assert all(selected(hook, str(p.relative_to(ROOT))) for p in yaml_examples)


@needs_corpus
def test_pattern_matches_every_spec_of_the_corpus(hook):
    specs = [p for p in CORPUS.rglob("*") if p.is_file() and (".toml" in p.name or p.suffix in (".yaml", ".yml"))]
    assert specs
    for path in specs:
        relative = str(path.relative_to(CORPUS))
        if is_spec_file(path):
            assert selected(hook, relative), relative


@pytest.mark.parametrize(
    "path",
    [
        "pyproject.toml", "sub/pyproject.toml", "ruff.toml", ".ruff.toml", "Cargo.toml", "README.md", "x.tomlx",
        ".pre-commit-config.yaml", "sub/.pre-commit-hooks.yaml", ".github/workflows/ci.yml", ".gitlab-ci.yml",
        "x.yamlx", "x.yaml.orig", "yaml",
    ],
)
def test_pattern_skips_other_files(hook, path):
    assert not selected(hook, path)


def is_spec_file(path) -> bool:
    from smdl.validate import Session, Source

    return Session().validate(Source(str(path)), only_specs=True) is not None


NOT_SPECS = {
    "docker-compose.yml": "services:\n  web:\n    image: robot\n",
    "config/params.yaml": "max_speed: 0.5\nframes: [map, odom]\n",
    "helm/template.yaml": "{{ if .Values.x }}\nname: x\n{{ end }}\n",  # not even YAML
}


@pytest.mark.parametrize("name", list(NOT_SPECS))
def test_a_yaml_file_that_is_not_a_spec_passes_the_hook_entry(tmp_path, hook, name):
    # What the pattern lets through, the entry (`--specs-only`) skips when it is not a spec.
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(NOT_SPECS[name])
    run = subprocess.run([sys.executable, "-m", "smdl", *hook["entry"].split()[1:], name], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert (run.returncode, run.stdout) == (0, ""), run.stderr
    assert "No spec files to check (1 other file skipped)" in run.stderr


def test_the_hook_entry_checks_a_yaml_spec(tmp_path, hook):
    text = (EXAMPLES / "yaml" / "pick_bottle.yaml").read_text().replace("state: FIND_OBJECT", "state: FIND_OBJCT", 1)
    (tmp_path / "bottle.yml").write_text(text)
    run = subprocess.run([sys.executable, "-m", "smdl", *hook["entry"].split()[1:], "bottle.yml"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and re.search(r"^bottle\.yml:\d+:\d+: SM101 ", run.stdout, re.MULTILINE), run.stdout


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


@pytest.mark.slow  # a pre-commit environment is built; the hook entry's own tests stay in the default run
def test_hook_with_pre_commit_try_repo(smdl_repo, tmp_path):
    # One run (pre-commit builds a fresh environment each time, ~20 s): three good specs (one
    # YAML), a truncated one, and other projects' TOML and YAML files. Only the truncated spec
    # may fail, and the summaries must count the specs checked and the other files skipped.
    project = tmp_path / "robot"
    for name, text in FOREIGN.items():
        (project / name).parent.mkdir(parents=True, exist_ok=True)
        (project / name).write_text(text)
    (project / "specs").mkdir()
    shutil.copy(EXAMPLES / "pick_and_place.toml", project / "specs" / "pick.toml")
    shutil.copy(EXAMPLES / "dock_and_enter_elevator.toml", project / "specs" / "dock.toml.site-a")
    truncated = "".join((EXAMPLES / "pick_and_place.toml").read_text().splitlines(keepends=True)[:3])
    (project / "specs" / "bad.toml").write_text(truncated)
    shutil.copy(EXAMPLES / "yaml" / "pick_bottle.yaml", project / "specs" / "bottle.yaml")
    for name, text in {**NOT_SPECS, ".github/workflows/ci.yml": "on: push\njobs: {}\n"}.items():
        (project / name).parent.mkdir(parents=True, exist_ok=True)
        (project / name).write_text(text)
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
    # 4 specs (one YAML), the 4 foreign TOML files and the 3 YAML files that are not specs
    # skipped; the workflow is left out by the pattern
    assert (checked, skipped) == (4, 7), output


# The README's .pre-commit-config.yaml, for real, where smdl is not installed ----------------


def readme_pre_commit_config() -> str:
    from docs_support.blocks import read_blocks

    (block,) = [b for b in read_blocks(ROOT / "README.md", ROOT) if b.directive("pre-commit-config")]
    return block.text


def without_smdl_on_path() -> str:
    """``PATH`` without the folders that hold an ``smdl`` executable (this test's own venv)."""
    folders = os.environ.get("PATH", "").split(os.pathsep)
    return os.pathsep.join(f for f in folders if f and not os.path.exists(os.path.join(f, "smdl")))


def pre_commit_run(project, home):
    env = dict(os.environ, PRE_COMMIT_HOME=str(home), PATH=without_smdl_on_path())
    command = [sys.executable, "-m", "pre_commit", "run", "--all-files", "--color", "never"]
    return subprocess.run(command, cwd=project, env=env, capture_output=True, text=True, timeout=900)


@pytest.mark.slow  # a pre-commit environment is built from a clean cache
def test_the_readme_config_runs_from_a_clean_pre_commit(smdl_repo, tmp_path):
    assert shutil.which("smdl", path=without_smdl_on_path()) is None
    rev = git(smdl_repo, "rev-parse", "HEAD").strip()
    config = readme_pre_commit_config().replace("<repository URL>", str(smdl_repo)).replace("<commit SHA>", rev)
    project = tmp_path / "robot"
    (project / "specs").mkdir(parents=True)
    shutil.copy(EXAMPLES / "pick_and_place.toml", project / "specs" / "pick_and_place.toml")
    (project / ".pre-commit-config.yaml").write_text(config)
    for command in (["render", "diagram", "specs/pick_and_place.toml", "-o", "docs/pick_and_place.mmd"],
                    ["generate", "tests", "specs/pick_and_place.toml", "-o", "tests/generated"]):
        (project / command[-1]).parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "smdl", *command], cwd=project, check=True, capture_output=True, timeout=300)
    git(project, "init", "-q")
    git(project, "add", "-A")

    home = tmp_path / "pre-commit-home"
    run = pre_commit_run(project, home)
    output = run.stdout + run.stderr
    if run.returncode not in (0, 1) and "An unexpected error has occurred" in output:
        pytest.skip(f"pre-commit could not create its environment (no network?): {output[-500:]}")
    assert "not found" not in output, output
    assert run.returncode == 0, output
    for name in ("smdl validate", "pick_and_place diagram is current", "pick_and_place generated tests are current"):
        assert re.search(rf"^{re.escape(name)}\.+Passed$", run.stdout, re.MULTILINE), output

    # the spec changes, the drawn files do not: both drift checks fail, validate still passes
    spec = project / "specs" / "pick_and_place.toml"
    spec.write_text(spec.read_text().replace('find_objects_before_picking = "SCAN_TABLE"', 'find_objects_before_picking = "GO_TO_TABLE"', 1))
    git(project, "add", "-A")
    run = pre_commit_run(project, home)
    output = run.stdout + run.stderr
    assert run.returncode == 1, output
    assert re.search(r"^smdl validate\.+Passed$", run.stdout, re.MULTILINE), output
    for name in ("pick_and_place diagram is current", "pick_and_place generated tests are current"):
        assert re.search(rf"^{re.escape(name)}\.+Failed$", run.stdout, re.MULTILINE), output
