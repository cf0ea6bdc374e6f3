"""The test suite keeps its own rules: one knob for Hypothesis example counts, one golden helper."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys

import pytest
from conftest import FULL, ROOT, examples
from hypothesis import settings

TESTS = ROOT / "tests"


def suite_files():
    return sorted(p for p in TESTS.rglob("*.py") if "golden" not in p.relative_to(TESTS).parts)


@pytest.mark.parametrize("path", suite_files(), ids=lambda p: str(p.relative_to(TESTS)))
def test_property_tests_take_their_example_count_from_the_profile(path):
    """`max_examples=examples(N)` (scaled by SMDL_HYPOTHESIS), never a count of the test's own."""
    text = path.read_text(encoding="utf-8")
    assert not re.findall(r"max_examples\s*=\s*\d", text)
    assert "load_profile(" not in text or path.name in ("conftest.py", "test_suite_conventions.py")


@pytest.mark.parametrize("path", suite_files(), ids=lambda p: str(p.relative_to(TESTS)))
def test_golden_files_are_compared_by_the_one_helper(path):
    text = path.read_text(encoding="utf-8")
    """No test reads the update switch itself: tests/golden_support.py does, for every golden file."""
    assert not re.findall(r"environ\S*\(\s*[\"']SMDL_UPDATE_GOLDEN", text) or path.name == "golden_support.py"


def test_examples_scale_with_the_loaded_profile():
    share = settings.default.max_examples / FULL
    assert [examples(n) for n in (1, 3, 40, 300)] == [max(1, math.ceil(n * share)) for n in (1, 3, 40, 300)]
    assert all(examples(n) >= 1 for n in (1, 2, 3))


@pytest.mark.parametrize(("profile", "expected"), [("ci", "300 100"), ("dev", "75 25"), (None, "75 25")])
def test_the_profile_is_chosen_by_SMDL_HYPOTHESIS(profile, expected):
    env = {k: v for k, v in os.environ.items() if k != "SMDL_HYPOTHESIS"}
    if profile is not None:
        env["SMDL_HYPOTHESIS"] = profile
    code = "import conftest, hypothesis; print(conftest.examples(300), hypothesis.settings.default.max_examples)"
    done = subprocess.run([sys.executable, "-c", code], cwd=TESTS, env=env, capture_output=True, text=True, timeout=120,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == expected.split()
