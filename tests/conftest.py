"""Shared paths for the test suite."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SHARED = ROOT.parent / "shared"
CORPUS = SHARED / "corpus"
SARIF_SCHEMA = SHARED / "reference" / "sarif-schema-2.1.0.json"


# Hypothesis example counts: one knob. SMDL_HYPOTHESIS=ci (what .ci/run sets) runs every property
# test with its full count; the default profile runs a quarter of it, so a local `pytest` stays quick.
# `pytest --hypothesis-profile=ci` chooses the profile too.
FULL = 100
settings.register_profile("ci", max_examples=FULL)
settings.register_profile("dev", max_examples=FULL // 4)
settings.load_profile(os.environ.get("SMDL_HYPOTHESIS", "dev"))


def examples(full: int) -> int:
    """The example count of a property test whose full run (profile ``ci``) draws ``full`` examples,
    scaled to the profile loaded (a test with no count of its own draws the profile's count)."""
    return max(1, math.ceil(full * settings.default.max_examples / FULL))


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


# The run store on both backends: a throwaway PostgreSQL cluster per session (tests/store_support/postgres.py).
from store_support.postgres import postgres_cluster, postgres_url  # noqa: E402,F401


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.slow)])
def store_url(request, tmp_path):
    """A fresh, empty store's URL, once per backend (the PostgreSQL runs are marked slow)."""
    if request.param == "sqlite":
        return str(tmp_path / "runs.db")
    return request.getfixturevalue("postgres_url")
