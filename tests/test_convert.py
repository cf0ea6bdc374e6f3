"""`smdl convert`: YAML to TOML, proven lossless on every corpus YAML file it accepts."""

from __future__ import annotations

import random
from collections import Counter
from pathlib import Path

import pytest
from click.testing import CliRunner

from smdl.cli import cli
from smdl.generate.convert import ConversionError, convert_file, toml_value
from smdl.runtime import Machine, table_of
from smdl.validate.parent import validate_file
from smdl.validate.pipeline import validate_text

CORPUS = Path(__file__).parents[1].parent / "shared" / "corpus"
HERE = Path(__file__).parent
GARBAGE = "take_out_garbage_sm.yaml"
CHILD = "child_config_with_removed_state.yaml"


def corpus_yaml():
    if not CORPUS.is_dir():
        return []
    folders = ("mas_domestic_robotics", "mas_execution_manager")
    return sorted(p for f in folders for p in (CORPUS / f).rglob("*.y*ml"))


needs_corpus = pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared corpus (../shared/corpus) is not present")


class Scripted:
    """A fake state returning the outcomes it was given, then its first outcome forever."""

    def __init__(self, outcomes, steps):
        self.outcomes = list(outcomes)
        self.last = outcomes[0] if outcomes else "succeeded"
        self.steps = steps

    def execute(self, userdata):
        self.steps.tick()
        return self.outcomes.pop(0) if self.outcomes else self.last


class Steps:
    """Bounds a run: endless machines (the corpus has several) are preempted after ``limit`` states."""

    def __init__(self, limit=60):
        self.left = limit
        self.machine = None

    def tick(self):
        self.left -= 1
        if self.left == 0:
            self.machine.request_preempt()


def scripted_states(spec, seed, steps):
    rng = random.Random(seed)
    states = {}
    for state_name, state in spec.descriptions.items():
        names = sorted(state.transitions) or ["succeeded"]
        states[state_name] = Scripted([rng.choice(names) for _ in range(6)], steps)
    return states


def events(spec, seed):
    seen = []
    steps = Steps()
    machine = Machine(spec, states=scripted_states(spec, seed, steps))
    steps.machine = machine
    machine.run(on_event=seen.append)
    drop = {"run_id", "stamp", "duration_s"}
    return [{k: v for k, v in event.items() if k not in drop} for event in seen]


def codes(result):
    return Counter((d.code, d.subject) for d in result.diagnostics)


@needs_corpus
@pytest.mark.parametrize("path", corpus_yaml(), ids=lambda p: p.name)
def test_lossless_on_corpus(path):
    if path.name in (GARBAGE, CHILD):
        with pytest.raises(ConversionError):
            convert_file(str(path))
        return
    text, _ = convert_file(str(path))
    original = validate_file(str(path))
    converted = validate_text(text, "converted.toml")
    assert codes(converted) == codes(original)
    assert table_of(converted.spec).plan == table_of(original.spec).plan
    assert converted.spec.initial_state == original.spec.initial_state
    if original.errors:
        return  # the runtime runs valid machines only
    for seed in range(5):
        assert events(converted.spec, seed) == events(original.spec, seed)


@needs_corpus
def test_take_out_garbage_is_refused_with_its_line():
    path = next(p for p in corpus_yaml() if p.name == GARBAGE)
    with pytest.raises(ConversionError, match=r":227:22: SM004 The `name` of an argument"):
        convert_file(str(path))


@needs_corpus
def test_child_converts_to_the_resolved_machine_with_parent():
    config = CORPUS / "mas_execution_manager/test/config"
    text, _ = convert_file(str(config / CHILD), str(config / "valid_config.yaml"))
    result = validate_text(text, "resolved.toml")
    assert result.diagnostics == []
    assert list(result.spec.descriptions) == ["GO_TO_TABLE", "GRASP_OBJECT"]


SPEC = """\
# A header comment
# on two lines

sm_id: demo
states: [A]
outcomes: [DONE]
arguments:
    - argument:
        name: speed
        value: 0.5
state_descriptions:
    - state:
        name: A
        state_module_name: pkg.a
        state_class_name: A
        transitions:
            - transition:
                name: succeeded
                state: DONE
        arguments:
            - argument:
                name: "odd key"
                value: {"a b": [1, 2.5, True, "x\\ty"], when: 2020-01-02}
"""

EXPECTED = """\
# A header comment
# on two lines

sm_id = "demo"
states = ["A"]
outcomes = ["DONE"]

[arguments]
speed = 0.5

[state_descriptions.A]
state_module_name = "pkg.a"
state_class_name = "A"
initial_state = true

[state_descriptions.A.transitions]
succeeded = "DONE"

[state_descriptions.A.arguments]
"odd key" = { "a b" = [1, 2.5, true, "x\\ty"], when = 2020-01-02 }
"""


def test_convert_output(tmp_path):
    spec = tmp_path / "demo.yaml"
    spec.write_text(SPEC)
    runner = CliRunner()
    result = runner.invoke(cli, ["convert", str(spec)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert result.stdout == EXPECTED
    assert "never applied them" in result.stderr
    assert validate_text(result.stdout, "demo.toml").diagnostics == []


def test_convert_check_and_write(tmp_path):
    spec = tmp_path / "demo.yaml"
    spec.write_text(SPEC)
    out = tmp_path / "demo.toml"
    runner = CliRunner()
    assert runner.invoke(cli, ["convert", str(spec), "--check", "-o", str(out)]).exit_code == 1
    assert runner.invoke(cli, ["convert", str(spec), "-o", str(out)]).exit_code == 0
    first = out.read_bytes()
    assert runner.invoke(cli, ["convert", str(spec), "-o", str(out)]).exit_code == 0
    assert out.read_bytes() == first  # deterministic
    assert runner.invoke(cli, ["convert", str(spec), "--check", "-o", str(out)]).exit_code == 0
    spec.write_text(SPEC.replace("0.5", "0.75"))
    assert runner.invoke(cli, ["convert", str(spec), "--check", "-o", str(out)]).exit_code == 1
    assert runner.invoke(cli, ["convert", str(spec), "-o", str(spec)]).exit_code == 2
    assert spec.read_text().startswith("# A header")


def test_null_argument_is_an_error_naming_it(tmp_path):
    spec = tmp_path / "null.yaml"
    spec.write_text(SPEC.replace("value: 0.5", "value:"))
    result = CliRunner().invoke(cli, ["convert", str(spec)])
    assert result.exit_code == 2
    assert "global argument `speed` is null" in result.stderr
    assert result.stdout == ""


@pytest.mark.parametrize(("value", "shown"), [
    (str(2**63), str(2**63)),
    (str(-(2**63) - 1), str(-(2**63) - 1)),
    ("[1, " + "9" * 60 + "]", "an integer of 60 digits"),
])
def test_an_integer_beyond_64_bits_is_refused_naming_it(tmp_path, value, shown):
    spec = tmp_path / "big.yaml"
    spec.write_text(SPEC.replace("value: 0.5", "value: " + value))
    out = tmp_path / "big.toml"
    result = CliRunner().invoke(cli, ["convert", str(spec), "-o", str(out)])
    assert result.exit_code == 2 and not out.exists()
    assert f"global argument `speed`{'[1]' if value.startswith('[') else ''} is {shown}, beyond the 64-bit integers of TOML 1.0" in result.stderr


@pytest.mark.parametrize("value", [2**63 - 1, -(2**63)])
def test_the_64_bit_limits_themselves_are_written(tmp_path, value):
    import tomli

    spec = tmp_path / "edge.yaml"
    spec.write_text(SPEC.replace("value: 0.5", f"value: {value}"))
    result = CliRunner().invoke(cli, ["convert", str(spec)])
    assert result.exit_code == 0, result.stderr
    assert tomli.loads(result.stdout)["arguments"]["speed"] == value


def test_bad_yaml_is_an_error_with_its_line(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text("sm_id: [x\n")
    result = CliRunner().invoke(cli, ["convert", str(spec)])
    assert result.exit_code == 2 and ":2:1: SM002" in result.stderr


@pytest.mark.parametrize(
    "value, text",
    [
        ("a\"b\\c\n\x7f", '"a\\"b\\\\c\\n\\u007F"'),
        (float("inf"), "inf"),
        (float("-inf"), "-inf"),
        (1e16, "1e+16"),
        ([], "[]"),
        ({}, "{}"),
        ({"x.y": 1}, '{ "x.y" = 1 }'),
    ],
)
def test_toml_values(value, text):
    assert toml_value(value, "v") == text
    import tomli

    assert tomli.loads(f"v = {text}")["v"] == value


def test_convert_and_export_refuse_to_overwrite_their_inputs(tmp_path):
    from click.testing import CliRunner

    from smdl.cli import cli

    spec = tmp_path / "s.yaml"
    spec.write_text("sm_id: x\nstates: [A]\noutcomes: [DONE]\nstate_descriptions:\n  - state:\n      name: A\n"
                    "      state_module_name: m\n      state_class_name: C\n      transitions:\n"
                    "        - transition:\n            name: done\n            state: DONE\n")
    original = spec.read_text()
    for command in (["convert"], ["export", "scxml"]):
        result = CliRunner().invoke(cli, [*command, str(spec), "-o", str(spec)], catch_exceptions=False)
        assert result.exit_code == 2, result.output
        assert "is the spec itself: refusing to overwrite it" in result.stderr
        assert spec.read_text() == original


# What is not a spec is refused; findings in what is written are counted -----------------------

POSTER_YAML = (HERE.parent / "examples" / "yaml" / "pick_bottle.yaml").read_text()


@pytest.mark.parametrize(
    "text",
    ["foo: 1\nbar: [a]\n", "", "# only a comment\n", "name: robot\nversion: 2\n", "{}\n"],
    ids=["mapping", "empty", "comment", "config", "empty-mapping"],
)
def test_a_yaml_file_that_is_not_a_spec_is_refused(tmp_path, text):
    plain = tmp_path / "config.yaml"
    plain.write_text(text)
    out = tmp_path / "config.toml"
    result = CliRunner().invoke(cli, ["convert", str(plain), "-o", str(out)])
    assert result.exit_code == 2
    assert result.stderr.startswith(f"smdl convert: error: {plain} is not a spec: it has none of the top-level keys `sm_id`")
    assert not out.exists()


def test_a_spec_with_findings_is_written_with_a_note_counting_them(tmp_path):
    typo = tmp_path / "typo.yaml"
    typo.write_text(POSTER_YAML.replace("state: FIND_OBJECT", "state: FIND_OBJCT").replace("state: DONE", "state: DONE_"))
    out = tmp_path / "typo.toml"
    result = CliRunner().invoke(cli, ["convert", str(typo), "-o", str(out)], catch_exceptions=False)
    assert result.exit_code == 0
    found = validate_text(out.read_text(), "typo.toml").diagnostics
    errors = sum(d.severity == "error" for d in found)
    assert errors == len(found) >= 2  # the two typos: one SM101 each, however many transitions lead there
    codes = ", ".join(dict.fromkeys(d.code for d in found))
    note = f"smdl convert: note: {out} has {errors} errors ({codes}), carried over from the YAML file; see `smdl validate {out}`\n"
    assert result.stderr == f"smdl: wrote {out}\n" + note


def test_the_note_counts_warnings_apart_and_names_stdout(tmp_path):
    unreached = tmp_path / "u.yaml"
    unreached.write_text(POSTER_YAML.replace("outcomes: [DONE, FAILED]", "outcomes: [DONE, FAILED, TIMEOUT]"))
    result = CliRunner().invoke(cli, ["convert", str(unreached)], catch_exceptions=False)
    assert result.exit_code == 0
    assert result.stderr == "smdl convert: note: the converted spec has 1 warning (SM107), carried over from the YAML file; validate it\n"


def test_a_clean_spec_gets_no_note(tmp_path):
    result = CliRunner().invoke(cli, ["convert", str(HERE.parent / "examples" / "yaml" / "pick_bottle.yaml")], catch_exceptions=False)
    assert result.exit_code == 0 and result.stderr == ""


def test_check_prints_no_note(tmp_path):
    typo = tmp_path / "typo.yaml"
    typo.write_text(POSTER_YAML.replace("state: FIND_OBJECT", "state: FIND_OBJCT"))
    out = tmp_path / "typo.toml"
    CliRunner().invoke(cli, ["convert", str(typo), "-o", str(out)], catch_exceptions=False)
    result = CliRunner().invoke(cli, ["convert", str(typo), "-o", str(out), "--check"], catch_exceptions=False)
    assert result.exit_code == 0 and "smdl convert: note" not in result.stderr
