"""Shared paths for the test suite."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SHARED = ROOT.parent / "shared"
CORPUS = SHARED / "corpus"
SARIF_SCHEMA = SHARED / "reference" / "sarif-schema-2.1.0.json"


def valid_examples():
    """Every spec under examples/ that must validate with no finding."""
    return sorted(p for p in EXAMPLES.rglob("*.toml") if "invalid" not in p.relative_to(EXAMPLES).parts)


def invalid_examples():
    folder = EXAMPLES / "invalid"
    return sorted([*folder.glob("*.toml"), *folder.glob("*.yaml")])


def parent_of(path):
    """The parent named by a ``# parent: FILE`` line of an example (relative to it), or None."""
    import re

    match = re.search(rb"^# parent: (\S+)\s*$", path.read_bytes(), re.M)
    return str(path.parent / match.group(1).decode()) if match else None


@pytest.fixture
def corpus_dir():
    if not CORPUS.is_dir():
        pytest.skip("the shared corpus (../shared/corpus beside the project) is not present in this checkout")
    return CORPUS
