"""`smdl validate` gives today's diagnostics, byte for byte, on every example and on the corpus.

A recorded run pins the behaviour while the code under it is reorganised: every example (with the
parent its ``# parent:`` line names), the examples of source checks with ``--source``, every spec
of the shared corpus (``../shared/corpus``; the corpus part skips when it is absent) and its TOML
specs again against their state classes (one run over the folder), each in the text and the json format: exit code, stdout
and stderr. The runs are in process, through the click command. A change that is meant rewrites the
record with ``SMDL_UPDATE_GOLDEN=1`` (review ``git diff tests/golden/diagnostics`` before keeping it).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from click.testing import CliRunner
from conftest import CORPUS, EXAMPLES, ROOT
from golden_support import GOLDEN, compare, updating
from golden_support import read as read_golden

from smdl.cli import cli

FORMATS = ("text", "json")
HEADER = "$ smdl validate "


def shown(path: Path) -> str:
    """A path as the commands of the record name it: relative to the project root, with `/`."""
    return Path(os.path.relpath(path, ROOT)).as_posix()


def parent_line(path: Path):
    match = re.search(rb"^# parent: (\S+)\s*$", path.read_bytes(), re.M)
    return shown(path.parent / match.group(1).decode()) if match else None


def example_commands() -> list:
    specs = sorted(p for p in EXAMPLES.rglob("*") if p.suffix in (".toml", ".yaml") and p.is_file())
    commands = []
    for spec in specs:
        parent = parent_line(spec)
        commands.append([shown(spec)] if parent is None else ["--parent", parent, shown(spec)])
    source = EXAMPLES / "source"
    commands += [["--source", shown(source), shown(spec)] for spec in sorted(source.rglob("*.toml"))]
    commands.append([shown(EXAMPLES)])  # discovery of a whole folder
    return commands


def corpus_specs() -> list:
    return sorted(p for p in CORPUS.rglob("*") if p.is_file() and re.search(r"\.(toml|yaml)(\.[\w-]+)?$", p.name)
                  and "code" not in p.relative_to(CORPUS).parts[:1])


def corpus_commands() -> list:
    specs = corpus_specs()
    commands = [[shown(spec)] for spec in specs]
    loader = CORPUS / "mas_execution_manager" / "test" / "config"
    commands.append(["--parent", shown(loader / "valid_config.yaml"), shown(loader / "child_config_with_removed_state.yaml")])
    ropod = shown(CORPUS / "ropod_experiment_executor")
    commands.append([ropod])  # discovery of a whole folder
    commands.append(["--source", shown(CORPUS / "code"), ropod])  # its TOML specs against their state classes
    return commands


def record(commands: list) -> str:
    """The transcript of every command in both formats: command line, exit code, stdout, stderr."""
    runner = CliRunner()
    parts = []
    for args in commands:
        for fmt in FORMATS:
            line = ["-f", fmt, *args]
            result = runner.invoke(cli, ["validate", *line], catch_exceptions=False, env={"NO_COLOR": "1"})
            parts.append(f"{HEADER}{' '.join(line)}\n[exit {result.exit_code}]\n--- stdout\n{result.stdout}"
                         f"\n--- stderr\n{result.stderr}\n")
    return "".join(parts)


def sections(text: str) -> dict:
    """Command line -> its part of a transcript, to name the first command whose output changed."""
    found = {}
    for part in text.split("\n" + HEADER):
        command, _, rest = part.removeprefix(HEADER).partition("\n")
        found[command] = rest
    return found


def check(name: str, commands: list, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    text = record(commands)
    if not updating() and (GOLDEN / name).is_file():
        expected, now = sections(read_golden(name)), sections(text)
        assert list(now) == list(expected), "the recorded commands changed (SMDL_UPDATE_GOLDEN=1 rewrites the record)"
        for command, output in now.items():
            assert output == expected[command], f"`smdl validate {command}` changed"
    compare(name, text)


def test_examples_give_their_recorded_diagnostics(monkeypatch):
    check("diagnostics/examples.txt", example_commands(), monkeypatch)


def test_corpus_gives_its_recorded_diagnostics(corpus_dir, monkeypatch):
    check("diagnostics/corpus.txt", corpus_commands(), monkeypatch)


def test_every_example_and_corpus_spec_is_in_the_record():
    """A new example is recorded too (the record is rewritten), never silently left out."""
    recorded = set(re.findall(r"^\$ smdl validate -f text (?:.* )?(\S+)$", read_golden("diagnostics/examples.txt"), re.M))
    examples = {shown(p) for p in EXAMPLES.rglob("*") if p.suffix in (".toml", ".yaml")}
    assert examples <= recorded
    if CORPUS.is_dir():
        recorded = set(re.findall(r"^\$ smdl validate -f text (?:.* )?(\S+)$", read_golden("diagnostics/corpus.txt"), re.M))
        assert {shown(p) for p in corpus_specs()} <= recorded

