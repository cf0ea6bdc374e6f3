"""The example project under examples/source: each invalid spec gives exactly its findings with --source."""

from __future__ import annotations

import io
import json

import pytest
from conftest import EXAMPLES
from test_rule_examples import expected

from smdl.lint import Options, execute
from smdl.rules import RULES, all_rules
from smdl.source import Project
from smdl.source.check import add_findings
from smdl.validate.pipeline import validate_path

SOURCE = EXAMPLES / "source"
INVALID = sorted((SOURCE / "invalid").glob("*.toml"))


def findings(path, roots=(SOURCE,)):
    result = validate_path(str(path))
    add_findings(result, Project([str(r) for r in roots]))
    return result.diagnostics


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_invalid_source_example_gives_exactly_its_findings(path):
    wanted = expected(path)
    assert wanted, f"{path.name} states no expected finding"
    assert sorted((d.code, d.line, d.column) for d in findings(path)) == wanted


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_invalid_source_example_is_clean_without_source(path):
    assert validate_path(str(path)).diagnostics == []


def test_every_source_code_has_an_example():
    codes = {code for code in RULES if code.startswith("SM2")}
    covered = {code for path in INVALID for code, _, _ in expected(path)}
    assert codes == covered
    assert {f"SM20{n}" for n in range(1, 10)} <= {r.code for r in all_rules()}


def test_good_example_is_clean_with_source():
    assert findings(SOURCE / "fetch.toml") == []


def test_class_findings_point_at_the_class():
    (found,) = findings(SOURCE / "invalid" / "sm203_undeclared_outcome_transition.toml")
    ((path, line, column, message),) = found.related
    assert path.endswith("navigation.py") and (line, column) == (8, 1)
    assert message == "class `GoTo` is defined here"


def test_undeclared_return_points_at_the_return():
    (found,) = findings(SOURCE / "invalid" / "sm207_undeclared_return.toml")
    assert found.related[0][1:] == (13, 1, "`execute` returns `timeout` here")
    assert found.related[1][3] == "class `Greet` is defined here"


def test_unparsable_module_points_at_the_failing_line():
    (found,) = findings(SOURCE / "invalid" / "sm209_module_unparsable.toml")
    assert found.related[0][0].endswith("legacy.py") and found.related[0][1] == 6
    assert "line 6" in found.message


def test_through_execute_with_json_report():
    out, err = io.StringIO(), io.StringIO()
    path = str(SOURCE / "invalid" / "sm205_unread_argument.toml")
    code = execute(Options([path], format="json", source_roots=[str(SOURCE)]), stdout=out, stderr=err)
    assert code == 0  # warnings only
    assert "SM205" in out.getvalue() and json.loads(out.getvalue()) is not None
    strict = execute(Options([path], strict=True, source_roots=[str(SOURCE)]), stdout=io.StringIO(), stderr=io.StringIO())
    assert strict == 1


def test_select_and_inline_suppression_apply_to_source_findings(tmp_path):
    text = (SOURCE / "invalid" / "sm204_unhandled_outcome.toml").read_text(encoding="utf-8")
    spec = tmp_path / "spec.toml"
    spec.write_text(text.replace('[state_descriptions.GO]\n', '[state_descriptions.GO]  # smdl: ignore[SM204]\n'), encoding="utf-8")
    assert findings(spec) == []
    out = io.StringIO()
    path = str(SOURCE / "invalid" / "sm204_unhandled_outcome.toml")
    execute(Options([path], ignore=["SM2"], source_roots=[str(SOURCE)]), stdout=out, stderr=io.StringIO())
    assert "SM204" not in out.getvalue()
