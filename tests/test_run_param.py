"""``smdl run --param``: usage messages (exit 2), did-you-mean, specs without parameters, and
one reading of each file whether or not parameters are bound."""

from __future__ import annotations

import collections
import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

import smdl.language.read
from smdl.cli import cli

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"

INNER = """sm_id = "inner"
states = ["ONLY"]
outcomes = ["OVER"]

[parameters]
label = "inner-default"
count = 1

[state_descriptions.ONLY]
state_module_name = "runtime_support.faults"
state_class_name = "Returns"
initial_state = true
transitions = { done = "OVER" }
arguments = { label = { param = "label" }, count = { param = "count" } }
"""

OUTER = """sm_id = "outer"
states = ["INNER"]
outcomes = ["DONE"]

[parameters]
label = "outer-default"
number_of_retries = 3

[state_descriptions.INNER]
machine = "inner.toml"
initial_state = true
arguments = { label = { param = "label" }, count = { param = "number_of_retries" } }
transitions = { OVER = "DONE" }
"""

FLAT = """sm_id = "flat"
states = ["ONLY"]
outcomes = ["DONE"]

[state_descriptions.ONLY]
state_module_name = "runtime_support.faults"
state_class_name = "Returns"
initial_state = true
transitions = { done = "DONE" }
"""


def specs(tmp_path) -> Path:
    (tmp_path / "inner.toml").write_text(INNER, encoding="utf-8")
    (tmp_path / "outer.toml").write_text(OUTER, encoding="utf-8")
    (tmp_path / "flat.toml").write_text(FLAT, encoding="utf-8")
    return tmp_path / "outer.toml"


def invoke(*args):
    return CliRunner().invoke(cli, ["run", *map(str, args)], catch_exceptions=False)


@pytest.mark.parametrize(("option", "message"), [
    ("label", "--param 'label': expected NAME=VALUE (no `=`), for example `--param surface=shelf`"),
    # any name a spec may declare can be given: these are names outer.toml does not declare
    ("1abel=x", "--param `1abel`: machine `outer` declares no parameter `1abel`; did you mean `label`? "
                "(its parameters: `label`, `number_of_retries`)"),
    ("my-label=x", "--param `my-label`: machine `outer` declares no parameter `my-label`; did you mean `label`? "
                   "(its parameters: `label`, `number_of_retries`)"),
    ("label=" + "9" * 5000, "--param label: an integer of more than 4300 digits cannot be read; "
                            "to pass the digits as text, quote them as a JSON string"),
    ("=x", "--param '=x': the parameter name before `=` is missing"),
    ("lable=x", "--param `lable`: machine `outer` declares no parameter `lable`; did you mean `label`? "
                "(its parameters: `label`, `number_of_retries`)"),
    ("colour=red", "--param `colour`: machine `outer` declares no parameter `colour` "
                   "(its parameters: `label`, `number_of_retries`)"),
    ("label=[1, 2", None),  # not JSON: the text itself, as for --set (and it runs)
])
def test_param_usage_messages(tmp_path, option, message):
    ran = invoke(specs(tmp_path), "--path", TESTS, "--param", option, "-q")
    if message is None:
        assert ran.exit_code == 0, ran.stderr
        return
    assert ran.exit_code == 2
    assert ran.stderr == f"smdl: {message}\n"


def test_param_on_a_spec_without_parameters_says_so(tmp_path):
    specs(tmp_path)
    ran = invoke(tmp_path / "flat.toml", "--path", TESTS, "--param", "label=x")
    assert ran.exit_code == 2
    assert "machine `flat` declares no `[parameters]`" in ran.stderr


@pytest.mark.parametrize("other", [["--legacy"], ["--parent", "flat.toml"]])
def test_param_is_not_combined_with_legacy_or_parent(tmp_path, other):
    spec = specs(tmp_path)
    ran = invoke(spec, "--param", "label=x", *[str(tmp_path / o) if o.endswith(".toml") else o for o in other])
    assert ran.exit_code == 2 and "--param binds parameters of a spec's root machine" in ran.stderr


def test_param_binds_down_the_tree(tmp_path):
    events = tmp_path / "e.jsonl"
    ran = invoke(specs(tmp_path), "--path", TESTS, "--param", "label=from-cli", "--events", events, "-q")
    assert ran.exit_code == 0, ran.stderr
    started = json.loads(events.read_text(encoding="utf-8").splitlines()[0])
    assert started["event"] == "started"  # and the bound value reached the nested leaf:
    from smdl.cli.run import load_with_parameters

    tree = load_with_parameters(str(tmp_path / "outer.toml"), ["label=from-cli"])
    assert tree.descriptions["INNER"].machine.state_arguments("ONLY")["label"] == "from-cli"


def test_param_reads_each_file_once(tmp_path, monkeypatch):
    spec = specs(tmp_path)
    reads = collections.Counter()
    original = smdl.language.read.read_bytes

    def counted(path, *args, **kwargs):
        reads[Path(path).name] += 1
        return original(path, *args, **kwargs)

    monkeypatch.setattr(smdl.language.read, "read_bytes", counted)
    assert invoke(spec, "--path", TESTS, "-q").exit_code == 0
    plain = dict(reads)
    reads.clear()
    assert invoke(spec, "--path", TESTS, "--param", "label=x", "-q").exit_code == 0
    assert dict(reads) == plain == {"outer.toml": 1, "inner.toml": 1}


NAMED = """sm_id = "named"
states = ["ONLY"]
outcomes = ["DONE", "FAILED"]

[parameters]
{name} = "done"

[state_descriptions.ONLY]
state_module_name = "runtime_support.faults"
state_class_name = "Returns"
initial_state = true
transitions = {{ done = "DONE", failed = "FAILED" }}
arguments = {{ outcome = {{ param = {name} }} }}
"""


def _named(parameter: str) -> str:
    from smdl.rules.diagnostics import quote

    return NAMED.format(name=quote(parameter))


@settings(max_examples=examples(150), deadline=None)
@given(st.text(st.characters(blacklist_categories=["Cs"]), min_size=1, max_size=12))
def test_param_names_every_name_validate_accepts(parameter):
    """The --param grammar against validate's: a name validate accepts can be set, one it
    refuses (it holds `=`) is refused with SM004 at the parameter."""
    from smdl.generate.codegen.rootparams import parse_parameters
    from smdl.validate.pipeline import validate_text

    result = validate_text(_named(parameter), "named.toml")
    if "=" in parameter:
        assert [(d.code, "holds `=`" in d.message) for d in result.diagnostics] == [("SM004", True)]
        return
    assert not result.errors, result.diagnostics
    assert parse_parameters([f"{parameter}=[1, 2]"], "named", result.spec.parameters) == {parameter: [1, 2]}


@pytest.mark.parametrize("parameter", ["surface-type", "a b", "1st", "ünï", "x.y", "#"])
def test_a_name_that_is_not_an_identifier_is_bound_in_a_run(tmp_path, parameter):
    spec = tmp_path / "named.toml"
    spec.write_text(_named(parameter), encoding="utf-8")
    assert invoke(spec, "--path", TESTS, "-q").exit_code == 0  # the default: `done`
    ran = invoke(spec, "--path", TESTS, "--param", f"{parameter}=failed")
    assert ran.exit_code == 1 and "with outcome `FAILED`" in ran.stderr, ran.stderr


@pytest.mark.parametrize("option", ["--set", "--context", "--userdata"])
def test_every_json_option_says_its_own_words_for_a_very_long_integer(tmp_path, option):
    specs(tmp_path)
    value = {"--set": "ONLY.count=" + "9" * 5000, "--context": "deep=" + "9" * 5000, "--userdata": '{"n": ' + "9" * 5000 + "}"}[option]
    ran = invoke(tmp_path / "flat.toml", "--path", TESTS, option, value)
    assert ran.exit_code == 2
    assert "an integer of more than 4300 digits cannot be read" in ran.stderr and "set_int_max_str_digits" not in ran.stderr
