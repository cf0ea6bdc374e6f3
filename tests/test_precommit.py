"""The shipped pre-commit hook: its file pattern takes specs and leaves project TOML files alone."""

from __future__ import annotations

import re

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
    assert hook["entry"] == "smdl validate"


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
