"""Checking the blocks of one Markdown file, in document order, in a sandbox copy of the project.

Blocks of one page share their sandbox (a file written by one block is there for the next) and
their Python interpreter. Asking for the verdict of block N first runs the blocks before it that
have not run yet, so a single case selected with `-k` sees the page as a reader would.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import tomli

from docs_support import recipes
from docs_support.blocks import Block
from docs_support.normalise import difference, matches, normalise
from docs_support.python_blocks import PythonSession
from docs_support.shell import Command, console_commands, environment, run_commands, script_commands

SHELLS = {"sh", "bash", "shell"}
RUNNABLE = SHELLS | {"console", "python"}
# Shown to the reader, never run: output, synopses, pictures. Checked only when marked `output`.
SHOWN = {"text", "markdown", "mermaid", "dot", "diff"}
PARSED = {"toml", "json", "yaml"}
# What a copy of the project leaves out: environments, caches, history, build products.
_NOT_COPIED = shutil.ignore_patterns(
    ".git", ".venv", "venv", "__pycache__", ".pytest_cache", ".mypy_cache", ".ruff_cache",
    ".hypothesis", "*.egg-info", "build", "dist", "out",
)


@dataclass(frozen=True)
class Verdict:
    status: str  # "pass", "fail" or "skip"
    message: str = ""


def is_case(block: Block) -> bool:
    """Whether the block is checked at all (a plain output or picture block is only shown)."""
    return block.language not in SHOWN or bool(block.directives) or bool(block.problems)


def copy_project(root: Path, into: Path) -> Path:
    sandbox = into / "project"
    shutil.copytree(root, sandbox, ignore=_NOT_COPIED, symlinks=True)
    return sandbox


class PageSession:
    """The blocks of one page, their sandbox and their interpreter."""

    def __init__(self, blocks: list[Block], root: Path, sandbox: Path, scratch: Path) -> None:
        self.blocks = blocks
        self.root = root
        self.sandbox = sandbox
        self.scratch = scratch  # for files the checks write that are not part of the page's story
        self._verdicts: dict[int, Verdict] = {}
        self._outputs: dict[int, str | None] = {}  # printed output of each runnable block (None: failed)
        self._python: PythonSession | None = None

    def verdict(self, index: int) -> Verdict:
        for i in range(index + 1):
            if i not in self._verdicts:
                self._verdicts[i] = self._check(i)
        return self._verdicts[index]

    def close(self) -> None:
        if self._python:
            self._python.close()

    def _check(self, i: int) -> Verdict:
        block = self.blocks[i]
        if block.problems:
            return Verdict("fail", "\n".join(block.problems))
        skip = block.directive("skip")
        if skip:
            return Verdict("skip", f"{block.id}: {skip.argument}")
        written = block.directive("file")
        if written:
            target = self.sandbox / written.argument
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block.text, encoding="utf-8")
            if block.language in RUNNABLE:
                return Verdict("pass", f"written to {written.argument}")
        if block.directive("output"):
            return self._compare_output(i)
        return self._check_language(i, block, written is not None)

    def _check_language(self, i: int, block: Block, written: bool) -> Verdict:
        language = block.language
        if language == "console":
            return self._console(block)
        if language in SHELLS:
            return self._script(i, block)
        if language == "python":
            return self._run_python(i, block)
        if language == "toml":
            return self._toml(block, written)
        if language == "json":
            return _parses(block, json.loads)
        if language == "yaml":
            return self._yaml(block)
        if language in SHOWN:
            return Verdict("pass", "shown only")
        if not language:
            return Verdict("fail", "the fence names no language: write ```text for output or a synopsis, ```console or ```sh for commands")
        return Verdict("fail", f"unknown block language `{language}`: the doc test does not know whether to run it")

    # --- shell and Python -------------------------------------------------------------------

    def _console(self, block: Block) -> Verdict:
        try:
            commands = console_commands(block.text, block.line + 1)
        except ValueError as error:
            return Verdict("fail", str(error))
        to_run = [c for c in commands if c.text]
        if not to_run:
            return _install_only(commands)
        ran = run_commands(to_run, self.sandbox, stop_on_error=False)
        failures = []
        for command, printed in zip(to_run, ran.outputs + ("",) * len(to_run), strict=False):
            expected = normalise(command.shown, str(self.sandbox))
            actual = normalise(printed, str(self.sandbox))
            if not matches(expected, actual):
                failures.append(f"line {command.line}: `{command.text}`\n{difference(expected, actual)}")
        notes = _dropped_note(commands)
        return Verdict("fail", "\n\n".join(failures) + notes) if failures else Verdict("pass", notes)

    def _script(self, i: int, block: Block) -> Verdict:
        commands = script_commands(block.text, block.line + 1)
        to_run = [c for c in commands if c.text]
        if not to_run:
            self._outputs[i] = ""
            return _install_only(commands)
        ran = run_commands(to_run, self.sandbox, stop_on_error=True)
        output = "".join(ran.outputs)
        if ran.returncode != 0:
            self._outputs[i] = None
            failed = to_run[min(len(ran.outputs), len(to_run)) - 1]
            return Verdict("fail", f"line {failed.line}: `{failed.text}` exited {ran.returncode}:\n{output}")
        self._outputs[i] = output
        return self._shown(i, output, _dropped_note(commands))

    def _run_python(self, i: int, block: Block) -> Verdict:
        if self._python is None:
            self._python = PythonSession(self.sandbox)
        ran = self._python.run(block.text, block.id)
        if ran.error:
            self._outputs[i] = None
            return Verdict("fail", f"the block raised:\n{ran.error}\nprinted before:\n{ran.output}")
        self._outputs[i] = ran.output
        return self._shown(i, ran.output)

    def _shown(self, i: int, printed: str, note: str = "") -> Verdict:
        """A block that prints must show what: the next block, marked `output`, is compared with it."""
        follows = i + 1 < len(self.blocks) and self.blocks[i + 1].directive("output")
        if follows or not normalise(printed, str(self.sandbox)):
            return Verdict("pass", note)
        return Verdict(
            "fail",
            "the block prints output the doc does not show: put it in a block marked `<!-- doc-test: output -->` "
            f"right after this one (or use a console block for commands). It printed:\n{printed}{note}",
        )

    def _compare_output(self, i: int) -> Verdict:
        if i == 0 or self.blocks[i - 1].language not in (SHELLS | {"python"}):
            return Verdict("fail", "an `output` block must come right after the python or sh block that prints it")
        printed = self._outputs.get(i - 1)
        if printed is None:
            return Verdict("fail", f"the block above ({self.blocks[i - 1].id}) did not run to its end")
        expected = normalise(self.blocks[i].text, str(self.sandbox))
        actual = normalise(printed, str(self.sandbox))
        return Verdict("pass") if matches(expected, actual) else Verdict("fail", difference(expected, actual))

    # --- TOML and YAML ------------------------------------------------------------------------

    def _toml(self, block: Block, written: bool) -> Verdict:
        if block.directive("spec"):
            return self._validate_spec(block)
        if block.directive("fragment") or written:
            return _parses(block, tomli.loads)
        excerpt = block.directive("excerpt")
        if excerpt:
            source = self.root / excerpt.argument
            if not source.is_file():
                return Verdict("fail", f"`{excerpt.argument}` (the file this block quotes) does not exist")
            if block.text not in source.read_text(encoding="utf-8"):
                return Verdict("fail", f"the block is no longer a word-for-word part of `{excerpt.argument}`")
            return Verdict("pass")
        return Verdict(
            "fail",
            "a TOML block must say what it is: `<!-- doc-test: spec -->` (a complete spec, validated), "
            "`<!-- doc-test: fragment -->` (parsed only) or `<!-- doc-test: excerpt PATH -->`",
        )

    def _validate_spec(self, block: Block) -> Verdict:
        spec = self.scratch / f"{block.path.replace('/', '_')}-{block.line}.toml"
        spec.write_text(block.text, encoding="utf-8")
        done = subprocess.run(
            ["smdl", "validate", "--strict", str(spec)],
            cwd=self.sandbox,
            env=environment(),
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            return Verdict("fail", f"`smdl validate --strict` exited {done.returncode}:\n{done.stdout}{done.stderr}")
        return Verdict("pass")

    def _yaml(self, block: Block) -> Verdict:
        import yaml

        try:
            document = yaml.safe_load(block.text)
        except yaml.YAMLError as error:
            return Verdict("fail", f"not valid YAML: {error}")
        if block.directive("github-workflow"):
            problems = recipes.run_workflow(document, self.root, self.scratch / f"workflow-{block.line}")
        elif block.directive("pre-commit-config"):
            problems = recipes.check_pre_commit_config(document, self.root, self.scratch / f"pre-commit-{block.line}")
        else:
            problems = []
        return Verdict("fail", "\n\n".join(problems)) if problems else Verdict("pass")


def _parses(block: Block, parse) -> Verdict:
    try:
        parse(block.text)
    except Exception as error:  # each parser has its own error type; any of them is the finding
        return Verdict("fail", f"does not parse as {block.language.upper()}: {error}")
    return Verdict("pass")


def _install_only(commands: list[Command]) -> Verdict:
    steps = "; ".join(step for c in commands for step in c.dropped)
    return Verdict("skip", f"install commands are not run (the tests run with smdl installed): {steps}")


def _dropped_note(commands: list[Command]) -> str:
    dropped = [step for c in commands for step in c.dropped]
    return f"\n(install steps not run: {'; '.join(dropped)})" if dropped else ""
