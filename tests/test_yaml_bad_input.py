"""Bad YAML input: findings, never a traceback or a hang; the CLI reads YAML wherever it reads TOML."""

from __future__ import annotations

import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.cli import cli
from smdl.rules import all_rules
from smdl.validate.pipeline import validate_text

CODES = {rule.code for rule in all_rules()}
SPEC = """\
sm_id: demo
states: [A]
outcomes: [DONE]
state_descriptions:
    - state:
        name: A
        state_module_name: pkg.a
        state_class_name: A
        transitions:
            - transition:
                name: succeeded
                state: DONE
"""


def check_result(text):
    result = validate_text(text, "fuzz.yaml")
    lines = text.split("\n")
    for d in result.diagnostics:
        assert d.code in CODES
        assert 1 <= d.line <= len(lines) + 1, d
        assert d.column >= 1
    return result


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.sampled_from(list("ab:- \n\t[]{}&*!#'\"|>%@`,?\\.0_") + ["state:", "name:", "- transition:", "\n    "]), max_size=80))
def test_random_text_never_raises(pieces):
    check_result("".join(pieces))


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.integers(0, len(SPEC) - 1), st.sampled_from(["", " ", "  ", "\t", ":", "- ", "\n", "&a ", "*a", "!!str ", "{", "'"]))
def test_mutated_spec_never_raises(offset, insert):
    check_result(SPEC[:offset] + insert + SPEC[offset:])


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=12))
def test_any_argument_value_is_read_as_yaml_gives_it(value):
    text = SPEC + "        arguments:\n            - argument:\n                name: v\n                value: " + yaml.safe_dump(value, default_flow_style=True, width=10**6).strip().removesuffix("...").strip() + "\n"
    result = check_result(text)
    if not result.errors:
        expected = yaml.safe_load(text)["state_descriptions"][0]["state"]["arguments"][0]["argument"]["value"]
        got = result.spec.descriptions["A"].arguments["v"]
        assert repr(got) == repr(expected)


def test_a_100_mb_file_is_refused_without_parsing():
    text = SPEC + "# " + "x" * (100 * 1024 * 1024) + "\n"
    result = validate_text(text, "huge.yaml")
    assert [d.code for d in result.diagnostics] == ["SM002"]
    assert "too large" in result.diagnostics[0].message


def test_validate_cli_reads_yaml_and_skips_other_yaml(tmp_path):
    (tmp_path / "spec.yaml").write_text(SPEC)
    (tmp_path / "ci.yml").write_text("jobs:\n  test:\n    runs-on: ubuntu\n")
    (tmp_path / "bad.yaml").write_text(SPEC.replace("state: DONE", "state: NOWHERE"))
    result = CliRunner().invoke(cli, ["validate", str(tmp_path)])
    assert result.exit_code == 1
    assert "bad.yaml:12:24: SM101" in result.stdout
    assert "spec.yaml" not in result.stdout
    assert "1 skipped" in result.stderr or "skipped" in result.stderr


def test_validate_cli_with_parent(tmp_path):
    from pathlib import Path

    examples = Path(__file__).parents[1] / "examples" / "yaml"
    runner = CliRunner()
    child = str(examples / "pick_bottle_lucy.yaml")
    assert runner.invoke(cli, ["validate", child]).exit_code == 1  # `remove` needs its parent: SM115
    result = runner.invoke(cli, ["validate", child, "--parent", str(examples / "pick_bottle.yaml")])
    assert result.exit_code == 0, result.output
