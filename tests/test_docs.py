"""Every example in README.md and docs/ runs, and prints what the doc says it prints.

One case a fenced block, with the id `file:line` of its opening fence. The conventions (which
blocks run, how output is compared, how to mark a block that must not run) are in
docs/doc-tests.md; the harness is tests/docs_support/.
"""

from __future__ import annotations

import os
import re
from typing import NamedTuple

import pytest
from conftest import ROOT
from docs_support.blocks import Block, markdown_files, read_blocks
from docs_support.session import PageSession, copy_project, is_case
from docs_support.shell import NESTED

if os.environ.get(NESTED):
    pytest.skip("inside a command run by the doc tests (a doc that runs pytest): not again", allow_module_level=True)


class Known(NamedTuple):
    """A doc block that fails today, in a page another engineer is fixing.

    `contains` is a piece of the block's text (line numbers move as pages are edited). An entry
    whose block passes, or that matches no block, fails the suite: empty this list as fixes land.
    `run=False` is for a block that must not be run at all until its page marks it `skip`.
    """

    path: str
    contains: str
    reason: str
    run: bool = True


UNTAGGED = "the fence names no language: tag it ```text (synopsis, output) or ```console / ```sh (commands)"
EXPECTED_FAILURES: list[Known] = [
]

PAGES = {path.relative_to(ROOT).as_posix(): read_blocks(path, ROOT) for path in markdown_files(ROOT)}
CASES = [(page, i) for page, blocks in PAGES.items() for i, block in enumerate(blocks) if is_case(block)]


def known_failure(block: Block) -> Known | None:
    return next((k for k in EXPECTED_FAILURES if k.path == block.path and k.contains in block.text), None)


@pytest.fixture(scope="session")
def pages(tmp_path_factory):
    sessions: dict[str, PageSession] = {}

    def session(page: str) -> PageSession:
        if page not in sessions:
            where = tmp_path_factory.mktemp("doc-" + re.sub(r"\W", "-", page))
            scratch = where / "scratch"
            scratch.mkdir()
            sessions[page] = PageSession(PAGES[page], ROOT, copy_project(ROOT, where), scratch)
        return sessions[page]

    yield session
    for opened in sessions.values():
        opened.close()


@pytest.mark.parametrize(("page", "index"), CASES, ids=[PAGES[p][i].id for p, i in CASES])
def test_doc_block(pages, page, index):
    block = PAGES[page][index]
    known = known_failure(block)
    if known and not known.run:
        if block.directive("skip"):
            pytest.fail(f"{block.id} is marked `skip` now: remove its EXPECTED_FAILURES entry")
        pytest.xfail(f"{block.id} is not run until it is marked: {known.reason}")
    verdict = pages(page).verdict(index)
    if known:
        if verdict.status == "fail":
            pytest.xfail(f"known failure ({known.reason}):\n{verdict.message}")
        pytest.fail(f"{block.id} is listed in EXPECTED_FAILURES but no longer fails: remove the entry")
    if verdict.status == "skip":
        pytest.skip(verdict.message)
    if verdict.status == "fail":
        pytest.fail(f"{block.id} ({block.language or 'no language'} block):\n{verdict.message}", pytrace=False)
    if verdict.message.strip():
        print(verdict.message.strip())


@pytest.mark.parametrize("known", EXPECTED_FAILURES, ids=lambda k: f"{k.path}:{k.contains[:30]}")
def test_expected_failures_name_one_block_each(known):
    blocks = [b for b in PAGES.get(known.path, []) if known.contains in b.text]
    assert len(blocks) == 1, f"{known} matches {len(blocks)} blocks of {known.path}: make `contains` name exactly one"


def test_every_page_has_checked_blocks():
    """A harness that silently found nothing would pass every page: make sure it finds the known ones."""
    assert {"README.md", "docs/language.md", "docs/runtime.md", "docs/commands/run.md"} <= {p for p, _ in CASES}
    languages = {PAGES[p][i].language for p, i in CASES}
    assert {"console", "sh", "python", "toml", "yaml"} <= languages


def _readme_blocks(language: str) -> list[Block]:
    return [b for b in PAGES["README.md"] if b.language == language]


def test_readme_test_command_is_the_one_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    marker = ci.index("# The README's test command:")
    ci_command = ci[marker + 1].strip()
    commands = [line.strip() for b in _readme_blocks("sh") for line in b.text.splitlines()]
    tests = [c for c in commands if re.search(r"\bpytest( -n auto)?$", c)]
    assert tests, "the README shows no command that runs the tests"
    assert any(c.endswith(ci_command) and ci_command.startswith("pip install -e '.[test]'") for c in tests), (
        f"the README's test command {tests} does not end with what .ci/run runs: {ci_command!r}"
    )


# Install instructions must lead to this project, and to something that exists.
MISLEADING = [
    (re.compile(r"pip install\s+(-\S+\s+)*['\"]?smdl(?![-\w])"), "installs the unrelated PyPI package `smdl`"),
    (re.compile(r"pypi\.org/project/smdl/"), "is the page of the unrelated PyPI package `smdl`"),
    (re.compile(r"github\.com/OWNER|example\.com/smdl"), "is an invented home for smdl"),
    (re.compile(r"\brev:\s*['\"]?v\d"), "pins a release tag, and smdl has none"),
]


@pytest.mark.parametrize("page", sorted(PAGES))
def test_install_instructions_lead_to_this_project(page):
    text = (ROOT / page).read_text(encoding="utf-8")
    found = [
        f"line {text.count(chr(10), 0, match.start()) + 1}: `{match.group(0)}` {why}"
        for pattern, why in MISLEADING
        for match in pattern.finditer(text)
    ]
    assert not found, "\n".join(found)


def test_misleading_patterns_catch_what_they_are_for():
    caught = ["pip install smdl", "pip install -q smdl pytest", "rev: v0.1.0", "https://github.com/OWNER/smdl"]
    fine = ['pip install "smdl-robot @ git+<repository URL>@<commit SHA>"', "pip install -e '.[test]'", "rev: <commit SHA>"]
    assert all(any(p.search(t) for p, _ in MISLEADING) for t in caught)
    assert not any(p.search(t) for p, _ in MISLEADING for t in fine)
