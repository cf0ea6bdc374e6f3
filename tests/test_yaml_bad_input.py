"""Bad YAML input: findings, never a traceback or a hang; the CLI reads YAML wherever it reads TOML."""

from __future__ import annotations

import pytest
import yaml
from click.testing import CliRunner
from conftest import examples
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


@settings(max_examples=examples(300), deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.sampled_from(list("ab:- \n\t[]{}&*!#'\"|>%@`,?\\.0_") + ["state:", "name:", "- transition:", "\n    "]), max_size=80))
def test_random_text_never_raises(pieces):
    check_result("".join(pieces))


@settings(max_examples=examples(200), deadline=None, suppress_health_check=list(HealthCheck))
@given(st.integers(0, len(SPEC) - 1), st.sampled_from(["", " ", "  ", "\t", ":", "- ", "\n", "&a ", "*a", "!!str ", "{", "'"]))
def test_mutated_spec_never_raises(offset, insert):
    check_result(SPEC[:offset] + insert + SPEC[offset:])


@settings(max_examples=examples(100), deadline=None, suppress_health_check=list(HealthCheck))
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


def _with_argument(value_text: str) -> str:
    return SPEC + "        arguments:\n            - argument:\n                name: v\n                value: " + value_text + "\n"


def test_an_impossible_date_is_a_finding_at_its_position():
    result = check_result(_with_argument("2024-02-30"))
    assert [(d.code, d.line, d.column) for d in result.diagnostics] == [("SM002", 16, 24)]
    assert "`2024-02-30` reads as a date or time but is not a valid one (day is out of range for month)" in result.diagnostics[0].message


def test_an_impossible_date_is_counted_in_every_format(tmp_path):
    import json

    spec = tmp_path / "date.yaml"
    spec.write_text(_with_argument("2024-02-30"))
    runner = CliRunner()
    text = runner.invoke(cli, ["validate", str(spec)])
    assert text.exit_code == 1 and "date.yaml:16:24: SM002" in text.stdout and "internal error" not in text.output
    report = json.loads(runner.invoke(cli, ["validate", "-f", "json", str(spec)]).stdout)
    assert report["summary"]["files_checked"] == 1 and report["summary"]["errors"] == 1
    for command in (["render", "diagram"], ["convert"], ["generate", "executor"], ["export", "scxml"], ["run"]):
        result = runner.invoke(cli, [*command, str(spec)])
        assert result.exit_code == 2 and "SM002" in result.output and "Traceback" not in result.output, command
        assert result.exception is None or isinstance(result.exception, SystemExit), command


def test_a_very_long_integer_gives_smdls_own_words():
    result = check_result(_with_argument("1" * 5000))
    assert [d.code for d in result.diagnostics] == ["SM002"]
    message = result.diagnostics[0].message
    assert "reads as an integer but is not a valid one (it has more than" in message
    assert "set_int_max_str_digits" not in message and len(message) < 300


_DATES = st.builds("{:04d}-{:02d}-{:02d}{}".format, st.integers(0, 9999), st.integers(0, 99), st.integers(0, 99),
                   st.sampled_from(["", " 25:00:00", "T23:59:60", " 10:61:00", "t00:00:00Z", " 1:2:3 +99:00"]))
_TAGGED = st.builds("{} {}".format, st.sampled_from(["!!int", "!!float", "!!bool", "!!null", "!!timestamp", "!!str"]),
                    st.sampled_from(["x", "0x", "1e", "yes", "2024-02-30", "1_0", "0o9", ":", "1:60", "''", "-"]))
_NUMBERS = st.builds("{}{}".format, st.sampled_from(["", "-", "+", "0x", "0o", "0b", "0"]), st.text("0123456789_.:eE", max_size=12))


@settings(max_examples=examples(300), deadline=None, suppress_health_check=list(HealthCheck))
@given(st.one_of(_DATES, _TAGGED, _NUMBERS), st.sampled_from(["value", "key", "top", "list"]))
def test_no_scalar_construction_escapes_as_an_exception(scalar, where):
    if where == "value":
        text = _with_argument(scalar)
    elif where == "key":
        text = _with_argument("{" + scalar + ": 1}")
    elif where == "top":
        text = SPEC + "extra: " + scalar + "\n"
    else:
        text = SPEC.replace("outcomes: [DONE]", "outcomes: [DONE, " + scalar + "]")
    result = check_result(text)  # never raises
    try:
        yaml.safe_load(text)
    except yaml.YAMLError:
        return  # a syntax error: covered by the other tests
    except Exception:  # noqa: BLE001 -- PyYAML cannot build this scalar: smdl must say so, at it
        found = [d for d in result.diagnostics if d.code == "SM002"]
        assert found and "is not a valid one" in found[0].message, result.diagnostics
        assert found[0].line == next(i for i, line in enumerate(text.split("\n"), 1) if scalar in line)


@pytest.mark.parametrize("text", [
    "!!python/object/apply:os.system\n" + SPEC,  # on the document's mapping
    "--- !!python/object/apply:os.system\n" + SPEC,
    SPEC.replace("    - state:", "    - state: !!python/object/apply:os.system"),  # on a block mapping
    SPEC.replace("state_descriptions:", "state_descriptions: !!python/object/apply:os.system"),  # on a block list
    SPEC.replace("states: [A]", "states: !!set {A}"),
    SPEC.replace("states: [A]", "states: !!omap [A: 1]"),
    SPEC.replace("outcomes: [DONE]", "outcomes: !custom [DONE]"),
    SPEC.replace("            - transition:", "            - !!map\n              transition:"),  # a plain type, but...
])
def test_a_tag_is_refused_wherever_it_stands(text):
    result = check_result(text)
    if "!!map" in text:
        assert not result.errors, result.diagnostics  # ...the safe loader resolves `!!map` to a plain mapping
        return
    assert [d.code for d in result.diagnostics] == ["SM002"], result.diagnostics
    assert "is not allowed" in result.diagnostics[0].message


def test_a_refused_tag_is_reported_at_the_tagged_node():
    result = check_result(SPEC.replace("    - state:", "    - state: !!python/object/apply:os.system"))
    assert (result.diagnostics[0].line, result.diagnostics[0].column) == (5, 14)


@pytest.mark.parametrize("separator", ["\u2028", "\u2029", "\x85"])
@pytest.mark.parametrize("place", ["comment", "string", "key comment"])
def test_positions_count_lines_as_editors_do_after_unicode_separators(separator, place):
    """Lines end at LF, CRLF or CR (the Language Server Protocol's set, and the rest of smdl's):
    YAML's extra line breaks U+0085, U+2028 and U+2029 do not start a line."""
    if place == "comment":
        text = "# a" + separator + "\n" + SPEC
    elif place == "string":
        text = SPEC.replace("name: A\n", "name: A\n        description: 'x" + separator + "y'\n", 1)
    else:
        text = SPEC.replace("sm_id: demo", "sm_id: demo  # x" + separator)
    text = text.replace("state: DONE", "state: NOWHERE")
    result = validate_text(text, "seps.yaml")
    lines = text.split("\n")
    found = [d for d in result.diagnostics if d.code == "SM101"]
    assert found, result.diagnostics
    line = next(i for i, content in enumerate(lines, 1) if "state: NOWHERE" in content)
    assert (found[0].line, found[0].column) == (line, lines[line - 1].index("NOWHERE") + 1)


def test_a_syntax_error_after_a_unicode_separator_is_on_the_editors_line():
    text = "sm_id: demo\n# \u2028\nstates: [A\n"
    result = validate_text(text, "broken.yaml")
    assert [d.code for d in result.diagnostics] == ["SM002"]
    assert (result.diagnostics[0].line, result.diagnostics[0].column) == (4, 1)  # the end of the text, as editors number it
