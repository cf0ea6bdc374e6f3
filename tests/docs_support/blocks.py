"""Fenced blocks of a Markdown file, with the `<!-- doc-test: ... -->` directives written above them.

Only fences at the start of a line (up to three spaces of indentation, CommonMark) open a block, so
inline code such as `` ```mermaid `` in a sentence is not one. A block is closed by a fence of the
same character at least as long; an unclosed block runs to the end of the file, as in CommonMark.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

_FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
_DIRECTIVE = re.compile(r"^\s*<!--\s*doc-test:\s*(?P<body>.*?)\s*-->\s*$")
_ANY_DIRECTIVE = re.compile(r"<!--\s*doc-test\s*:")

# Every directive a block may carry, and whether it takes an argument.
DIRECTIVES = {
    "skip": "reason",  # not run; the reason is printed as the skip reason
    "output": None,  # this block is what the runnable block above prints
    "spec": None,  # a complete spec: `smdl validate --strict` must pass it
    "fragment": None,  # part of a spec or config: must parse as TOML
    "excerpt": "path",  # the block occurs word for word in this project file
    "file": "path",  # written to this path in the sandbox before later blocks run
    "github-workflow": None,  # a GitHub Actions workflow: its `run:` steps are run
    "pre-commit-config": None,  # a .pre-commit-config.yaml: its hooks are checked and run
}


@dataclass(frozen=True)
class Directive:
    name: str
    argument: str
    line: int


@dataclass(frozen=True)
class Block:
    path: str  # project-relative, with forward slashes
    line: int  # 1-based line of the opening fence
    language: str  # first word of the info string, lower case; "" when the fence has none
    text: str  # the content, indentation of the fence removed, ending with a newline when not empty
    directives: tuple[Directive, ...] = field(default=())
    problems: tuple[str, ...] = field(default=())  # malformed directives, found while reading

    @property
    def id(self) -> str:
        return f"{self.path}:{self.line}"

    def directive(self, name: str) -> Directive | None:
        return next((d for d in self.directives if d.name == name), None)


def read_blocks(path: Path, root: Path) -> list[Block]:
    """Every fenced block of the Markdown file at `path`, in document order."""
    lines = path.read_text(encoding="utf-8").splitlines()
    relative = path.relative_to(root).as_posix()
    blocks = []
    i = 0
    while i < len(lines):
        opening = _FENCE.match(lines[i])
        if not opening or (opening["fence"][0] == "`" and "`" in opening["info"]):
            i += 1
            continue
        end = _closing_line(lines, i, opening["fence"])
        body = [_dedent(line, len(opening["indent"])) for line in lines[i + 1 : end]]
        directives, problems = _directives_above(lines, i)
        info = opening["info"].strip().split()
        blocks.append(
            Block(
                path=relative,
                line=i + 1,
                language=info[0].lower() if info else "",
                text="".join(line + "\n" for line in body),
                directives=directives,
                problems=problems,
            )
        )
        i = end + 1
    return blocks


def _closing_line(lines: list[str], start: int, fence: str) -> int:
    closing = re.compile(rf"^ {{0,3}}{re.escape(fence[0])}{{{len(fence)},}}\s*$")
    for j in range(start + 1, len(lines)):
        if closing.match(lines[j]):
            return j
    return len(lines)


def _dedent(line: str, indent: int) -> str:
    stripped = len(line) - len(line.lstrip(" "))
    return line[min(indent, stripped) :]


def _directives_above(lines: list[str], fence: int) -> tuple[tuple[Directive, ...], tuple[str, ...]]:
    """The directive comments directly above a fence (blank lines between them allowed)."""
    found: list[Directive] = []
    problems: list[str] = []
    j = fence - 1
    while j >= 0 and (not lines[j].strip() or _DIRECTIVE.match(lines[j])):
        match = _DIRECTIVE.match(lines[j])
        if match:
            directive, problem = _parse_directive(match["body"], j + 1)
            if directive:
                found.append(directive)
            if problem:
                problems.append(problem)
        j -= 1
    if j >= 0 and _ANY_DIRECTIVE.search(lines[j]):
        problems.append(f"line {j + 1}: a `doc-test:` comment must be a whole line of its own: `<!-- doc-test: ... -->`")
    return tuple(reversed(found)), tuple(reversed(problems))


def _parse_directive(body: str, line: int) -> tuple[Directive | None, str | None]:
    name, _, argument = body.partition(" ")
    argument = argument.strip()
    if name not in DIRECTIVES:
        known = ", ".join(f"`{d}`" for d in DIRECTIVES)
        return None, f"line {line}: unknown doc-test directive `{name}` (known: {known})"
    wants = DIRECTIVES[name]
    if wants and not argument:
        return None, f"line {line}: doc-test directive `{name}` needs a {wants}"
    if not wants and argument:
        return None, f"line {line}: doc-test directive `{name}` takes no argument (got `{argument}`)"
    return Directive(name, argument, line), None


def markdown_files(root: Path) -> list[Path]:
    """README.md and every Markdown file under docs/, in a stable order."""
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]
