"""`smdl export scxml`: python-statemachine loads and runs every export like smdl's runtime does."""

from __future__ import annotations

import random
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

from smdl.cli import cli
from smdl.generate.export.scxml import to_scxml
from smdl.generate.export.scxml_text import PREEMPT_EVENT, PREEMPTED, event, xml_id
from smdl.runtime import Machine
from smdl.validate.pipeline import validate_path, validate_text

statemachine_io = pytest.importorskip("statemachine.io", reason="python-statemachine 3 (a test dependency) is not installed")

ROOT = Path(__file__).parents[1]
CORPUS = ROOT.parent / "shared" / "corpus"


def valid_specs():
    """Every flat example and corpus spec without errors (composed ones: tests/test_scxml_compose.py)."""
    paths = [p for p in (ROOT / "examples").rglob("*") if p.suffix in (".toml", ".yaml") and "invalid" not in p.parts]
    if CORPUS.is_dir():
        for folder in ("mas_domestic_robotics", "mas_execution_manager", "ropod_experiment_executor"):
            paths += [p for p in (CORPUS / folder).rglob("*") if p.is_file() and (p.suffix in (".yaml", ".toml") or ".toml." in p.name)]
    specs = []
    for path in sorted(paths):
        result = validate_path(str(path))
        if result.spec is not None and not result.errors and not result.spec.is_composite:
            specs.append(pytest.param(result.spec, id=str(path.relative_to(path.parents[1]))))
    return specs


SPECS = valid_specs()


def load_scxml(text, tmp_path):
    path = tmp_path / "machine.scxml"
    path.write_text(text, encoding="utf-8")
    return statemachine_io.load(str(path), format="scxml")()


def walk(spec, rng, steps):
    """A random outcome sequence from the initial state: ``[(state, outcome)]``."""
    state, sequence = spec.initial_state, []
    for _ in range(steps):
        transitions = spec.descriptions[state].transitions
        if not transitions:
            break
        outcome = rng.choice(sorted(transitions))
        sequence.append((state, outcome))
        state = transitions[outcome]
        if state not in spec.descriptions:
            break
    return sequence


class Script:
    """Fake states returning the walk's outcomes in order; preempts the run when it runs out."""

    def __init__(self, sequence):
        self.outcomes = [outcome for _, outcome in sequence]
        self.machine = None

    def state(self):
        script = self

        class Fake:
            def execute(self, userdata):
                if not script.outcomes:
                    script.machine.request_preempt()
                    return "preempted"
                return script.outcomes.pop(0)

        return Fake()


def smdl_run(spec, sequence):
    script = Script(sequence)
    machine = Machine(spec, states={name: script.state() for name in spec.descriptions})
    script.machine = machine
    entered = []
    result = machine.run(on_event=lambda e: entered.append(e["state"]) if e["event"] == "transition" else None)
    return result, entered[-1]


@pytest.mark.parametrize("spec", SPECS)
def test_export_runs_like_the_runtime(spec, tmp_path):
    text = to_scxml(spec, "spec")
    ET.fromstring(text.encode("utf-8"))  # well-formed XML
    rng = random.Random(spec.sm_id)
    for _ in range(4):
        sequence = walk(spec, rng, rng.randint(1, 40))
        machine = load_scxml(text, tmp_path)
        for _, outcome in sequence:
            machine.send(event(outcome))
        result, last_state = smdl_run(spec, sequence)
        configuration = [s.id for s in machine.configuration]
        if result.result == "PREEMPTED":  # the walk stopped inside the machine
            assert configuration == [xml_id(last_state)]
            machine.send(PREEMPT_EVENT)
            assert [s.id for s in machine.configuration] == [PREEMPTED] and machine.is_terminated
        else:
            assert configuration == [xml_id(result.outcome)] and machine.is_terminated


def test_enough_specs_are_exported():
    assert len(SPECS) >= (40 if CORPUS.is_dir() else 3)


HOSTILE = """\
sm_id = "a b<c>&\\"d"
states = ["S 1", "x.y", "_x0020_", "<&>\\"'", "1st", "é"]
outcomes = ["DONE.more", "DONE", "--"]

[state_descriptions."S 1"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
initial_state = true
[state_descriptions."S 1".transitions]
"go x" = "x.y"
"DONE" = "DONE"
[state_descriptions."S 1".arguments]
"odd key\\n" = "</param><script>alert(1)</script>\\u0001"
inf = inf
nan = nan
nested = { "a-b" = [1, 2.5, true, "\\"--"] }

[state_descriptions."x.y"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
[state_descriptions."x.y".transitions]
"a.b" = "_x0020_"
"a" = "DONE.more"

[state_descriptions._x0020_]
state_module_name = "pkg.mod"
state_class_name = "Cls"
[state_descriptions._x0020_.transitions]
ok = "<&>\\"'"

[state_descriptions."<&>\\"'"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
[state_descriptions."<&>\\"'".transitions]
ok = "1st"

[state_descriptions."1st"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
[state_descriptions."1st".transitions]
ok = "é"

[state_descriptions."é"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
[state_descriptions."é".transitions]
ok = "--"
"""


def test_hostile_names_are_escaped(tmp_path):
    result = validate_text(HOSTILE, "hostile.toml")
    assert not result.errors, result.diagnostics
    text = to_scxml(result.spec, "hostile -- name.toml")
    root = ET.fromstring(text.encode("utf-8"))
    ns = {"s": "http://www.w3.org/2005/07/scxml"}
    ids = [e.get("id") for e in root.iter() if e.get("id")]
    assert len(ids) == len(set(ids))  # no collision: `_x0020_` is not the escape of a space
    assert not root.findall(".//s:script", ns)
    param = root.find(".//s:param", ns)
    assert param.get("expr").startswith('"</param><script>')
    machine = load_scxml(text, tmp_path)
    # `outcome.a` must not be taken for `outcome.a.b` (SCXML matches event prefixes by tokens)
    for outcome in ("go x", "a.b", "ok", "ok", "ok", "ok"):
        machine.send(event(outcome))
    assert [s.id for s in machine.configuration] == [xml_id("--")] and machine.is_terminated


SMDL_NAMED = """sm_id = "m"
states = ["smdl", "B"]
outcomes = ["DONE", "smdl.x"]
[state_descriptions.smdl]
state_module_name = "pkg.mod"
state_class_name = "Cls"
initial_state = true
transitions = { ok = "B", bad = "smdl.x" }
[state_descriptions.B]
state_module_name = "pkg.mod"
state_class_name = "Cls"
transitions = { ok = "DONE" }
"""


@pytest.mark.parametrize(("composed", "smdl_id"), [(False, "smdl"), (True, "_x0073_mdl")])
def test_a_state_named_smdl_is_escaped_only_where_ids_are_joined(composed, smdl_id):
    """One machine of leaves joins no ids, so `smdl` stays; a tree escapes it (a path could meet `smdl.PREEMPTED`)."""
    text = SMDL_NAMED
    if composed:  # B goes on to C, which runs a nested machine
        text = text.replace('states = ["smdl", "B"]', 'states = ["smdl", "B", "C"]').replace('transitions = { ok = "DONE" }', 'transitions = { ok = "C" }')
        text += (
            '[state_descriptions.C]\ntransitions = { OK = "DONE" }\n'
            '[state_descriptions.C.machine]\nstates = ["Q"]\noutcomes = ["OK"]\n'
            '[state_descriptions.C.machine.state_descriptions.Q]\nstate_module_name = "pkg.mod"\nstate_class_name = "Cls"\n'
            'initial_state = true\ntransitions = { ok = "OK" }\n'
        )
    result = validate_text(text, "m.toml")
    assert not result.errors and result.spec.is_composite == composed, result.diagnostics
    root = ET.fromstring(to_scxml(result.spec).encode("utf-8"))
    ids = [e.get("id") for e in root.iter() if e.get("id")]
    assert smdl_id in ids and root.get("initial") == smdl_id and len(ids) == len(set(ids))
    assert "smdl_x002E_x" in ids  # an outcome `smdl.x`: its dot escaped in both


@pytest.mark.parametrize(
    "name, escaped",
    [("GO_TO_TABLE", "GO_TO_TABLE"), ("a b", "a_x0020_b"), ("_x1", "_x005F_x1"), ("1st", "_x0031_st"), ("a.b", "a_x002E_b")],
)
def test_xml_id(name, escaped):
    assert xml_id(name) == escaped


def test_cli_writes_and_checks(tmp_path):
    out = tmp_path / "m.scxml"
    spec = str(ROOT / "examples" / "yaml" / "pick_bottle.yaml")
    runner = CliRunner()
    assert runner.invoke(cli, ["export", "scxml", spec, "-o", str(out)]).exit_code == 0
    assert runner.invoke(cli, ["export", "scxml", spec, "-o", str(out), "--check"]).exit_code == 0
    out.write_text(out.read_text().replace("DONE", "FINISHED"))
    assert runner.invoke(cli, ["export", "scxml", spec, "-o", str(out), "--check"]).exit_code == 1
    bad = ROOT / "examples" / "invalid" / "sm101_undefined_target.toml"
    result = runner.invoke(cli, ["export", "scxml", str(bad)])
    assert result.exit_code == 2 and "SM101" in result.stderr


def test_the_smdl_namespace_is_a_urn_not_an_address_on_someone_elses_host():
    spec = validate_path(str(Path(__file__).parents[1] / "examples" / "pick_and_place.toml")).spec
    text = to_scxml(spec)
    namespaces = set(re.findall(r'xmlns(?::\w+)?="([^"]+)"', text))
    assert namespaces == {"http://www.w3.org/2005/07/scxml", "urn:smdl:scxml"}
    root = ET.fromstring(text)
    assert any(key.startswith("{urn:smdl:scxml}") for element in root.iter() for key in element.attrib)
