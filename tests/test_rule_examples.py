"""One small invalid spec per diagnostic code; each states the findings it must produce.

A line ``# expect: CODE:LINE:COLUMN`` at the top of an example is one expected
finding; the example must produce exactly those, no more.
"""

from __future__ import annotations

import re

import pytest
from conftest import EXAMPLES, invalid_examples, parent_of, valid_examples

from smdl.rules import all_rules
from smdl.validate.pipeline import validate_path

_EXPECT = re.compile(rb"^# expect: (SM\d{3}):(\d+):(\d+)\s*$", re.M)


def expected(path):
    return sorted((m.group(1).decode(), int(m.group(2)), int(m.group(3))) for m in _EXPECT.finditer(path.read_bytes()))


@pytest.mark.parametrize("path", invalid_examples(), ids=lambda p: p.name)
def test_invalid_example_gives_exactly_its_findings(path):
    wanted = expected(path)
    assert wanted, f"{path.name} states no expected finding"
    from smdl.validate.parent import validate_file

    found = sorted((d.code, d.line, d.column) for d in validate_file(str(path), parent_of(path)).diagnostics)
    assert found == wanted


@pytest.mark.parametrize("path", valid_examples(), ids=lambda p: str(p.name))
def test_valid_example_has_no_finding(path):
    result = validate_path(str(path))
    assert result.diagnostics == []
    assert result.spec is not None


def test_every_code_has_an_example():
    source_examples = sorted((EXAMPLES / "source" / "invalid").glob("*.toml"))  # checked with --source in test_source_examples
    covered = {code for path in [*invalid_examples(), *source_examples] for code, _, _ in expected(path)}
    assert {rule.code for rule in all_rules()} <= covered


def test_every_rule_documents_bad_and_good():
    from smdl.rules import explanation_sections

    for rule in all_rules():
        parts = explanation_sections(rule)
        assert parts["text"] and parts["bad"] and parts["good"], rule.code
        assert rule.summary and not rule.summary.endswith(".")
