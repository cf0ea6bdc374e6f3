"""The README's CI recipes, tried in a throwaway user repository.

The repository is what the recipes assume: the poster example specs under `specs/`. Install steps
are left out (smdl is installed already); a drift check (`--check`) is first run without
`--check` (its `-o` folder created first), as the README tells a user to do once to create the
file, and then as written, which must pass.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path
from typing import Any

from docs_support.shell import Command, run_commands, without_install_steps

_SHA = re.compile(r"[0-9a-f]{40}")
_PLACEHOLDER = re.compile(r"<[^<>]+>")


def user_repository(root: Path, where: Path) -> Path:
    """A fresh repository holding the poster examples as `specs/*.toml`."""
    specs = where / "specs"
    specs.mkdir(parents=True)
    for spec in sorted((root / "examples").glob("*.toml")):
        shutil.copy(spec, specs / spec.name)
    return where


def run_workflow(workflow: Any, root: Path, where: Path) -> list[str]:
    """Run every job's `run:` steps in its own fresh repository; the problems found."""
    if not isinstance(workflow, dict) or not isinstance(workflow.get("jobs"), dict):
        return ["a GitHub Actions workflow needs a `jobs` table"]
    problems: list[str] = []
    for name, job in workflow["jobs"].items():
        repo = user_repository(root, where / name)
        for number, step in enumerate(job.get("steps", []), 1):
            label = f"job `{name}`, step {number} ({step.get('name') or step.get('run') or step.get('uses')})"
            if "run" in step:
                problems += [f"{label}: {p}" for p in _run_step(step["run"], repo)]
            elif "upload-sarif" in str(step.get("uses", "")):
                problems += [f"{label}: {p}" for p in _check_sarif_upload(step, repo)]
    return problems


def _run_step(script: str, repo: Path) -> list[str]:
    commands = []
    for line in script.splitlines():
        runnable, _dropped = without_install_steps(line)
        if runnable.strip():
            commands.append(runnable)
    if not commands:
        return []
    prepared = [_without_check(c) for c in commands if "--check" in c.split()]
    ran = run_commands([Command(c, (), "", 0) for c in [*prepared, *commands]], repo, stop_on_error=True)
    if ran.returncode != 0:
        return [f"exited {ran.returncode}:\n{''.join(ran.outputs)}"]
    return []


def _without_check(command: str) -> str:
    """The command that creates the file a drift check compares with, its `-o` folder made first."""
    created = re.sub(r"\s--check(?=\s|$)", "", command)
    words = shlex.split(command)
    for flag, value in zip(words, words[1:], strict=False):
        if flag in ("-o", "--output") and "/" in value:
            return f"mkdir -p {shlex.quote(value.rsplit('/', 1)[0])} && {created}"
    return created


def _check_sarif_upload(step: dict, repo: Path) -> list[str]:
    report = (step.get("with") or {}).get("sarif_file")
    if not report:
        return ["the upload-sarif step names no `sarif_file`"]
    path = repo / report
    if not path.is_file():
        return [f"`{report}`, the file it uploads, was not written by the steps before it"]
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as error:
        return [f"`{report}` is not JSON: {error}"]
    return [] if document.get("version") == "2.1.0" else [f"`{report}` is not SARIF 2.1.0"]


def check_pre_commit_config(config: Any, root: Path, where: Path) -> list[str]:
    """Hooks from this repository exist and run on the specs; local hooks run and pass as written."""
    if not isinstance(config, dict) or not isinstance(config.get("repos"), list):
        return ["a .pre-commit-config.yaml needs a `repos` list"]
    import yaml

    shipped = {hook["id"]: hook for hook in yaml.safe_load((root / ".pre-commit-hooks.yaml").read_text())}
    repo = user_repository(root, where)
    problems: list[str] = []
    for entry in config["repos"]:
        if entry.get("repo") == "local":
            problems += [p for hook in entry.get("hooks", []) for p in _run_local_hook(hook, repo)]
            continue
        rev = str(entry.get("rev", ""))
        if not (_SHA.fullmatch(rev) or _PLACEHOLDER.fullmatch(rev)):
            problems.append(f"`rev: {rev}` is neither a commit SHA nor a `<placeholder>` for one (smdl has no tags)")
        for hook in entry.get("hooks", []):
            if hook.get("id") not in shipped:
                problems.append(f"hook `{hook.get('id')}` is not in .pre-commit-hooks.yaml (it has: {', '.join(shipped)})")
            else:
                problems += _run_shipped_hook({**shipped[hook["id"]], **hook}, repo)
    return problems


def _run_shipped_hook(hook: dict, repo: Path) -> list[str]:
    """Run the hook (the shipped definition, overridden by the config's keys) as pre-commit does.

    Its entry and `args` get the files its patterns select, unless `pass_filenames: false`;
    a drift check (`--check` in its args) is run once without `--check` first, as a user does.
    """
    files = sorted(
        path.relative_to(repo).as_posix() for path in repo.rglob("*") if path.is_file()
    )
    chosen = [
        f for f in files
        if re.search(hook.get("files", ""), f) and not (hook.get("exclude") and re.search(hook["exclude"], f))
    ]
    if not chosen:
        return [f"hook `{hook['id']}` selects none of the specs {files}"]
    passed = chosen if hook.get("pass_filenames", True) else []
    command = " ".join([hook["entry"], *map(shlex.quote, map(str, hook.get("args", []))), *map(shlex.quote, passed)])
    steps = [_without_check(command)] if "--check" in command.split() else []
    ran = run_commands([Command(c, (), "", 0) for c in [*steps, command]], repo, stop_on_error=True)
    return [] if ran.returncode == 0 else [f"hook `{hook.get('name', hook['id'])}` failed on {chosen}:\n{''.join(ran.outputs)}"]


def _run_local_hook(hook: dict, repo: Path) -> list[str]:
    missing = {"id", "name", "entry", "language"} - set(hook)
    if missing:
        return [f"local hook `{hook.get('id')}` lacks {', '.join(sorted(missing))}"]
    entry = hook["entry"]
    named = [word for word in shlex.split(entry) if word.startswith("specs/")]
    if hook.get("files") and not any(re.search(hook["files"], spec) for spec in named):
        return [f"local hook `{hook['id']}`: its `files` pattern does not match the spec it names ({named})"]
    steps = [_without_check(entry)] if "--check" in entry.split() else []
    ran = run_commands([Command(c, (), "", 0) for c in [*steps, entry]], repo, stop_on_error=True)
    return [] if ran.returncode == 0 else [f"local hook `{hook['id']}` failed:\n{''.join(ran.outputs)}"]
