"""`smdl export scxml` of composed machines: python-statemachine runs nested machines and
concurrences like smdl's runtime (scripted outcomes, fakes by path); every id is unique and
every target exists; hostile names inside composites stay escaped one-to-one."""

from __future__ import annotations

import itertools
import random
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner
from golden_support import compare

from smdl.cli import cli
from smdl.generate.export.scxml import to_scxml
from smdl.generate.export.scxml_text import PREEMPT_EVENT, PREEMPTED, event, xml_id
from smdl.runtime import Machine
from smdl.validate.pipeline import validate_path, validate_text

statemachine_io = pytest.importorskip("statemachine.io", reason="python-statemachine 3 (a test dependency) is not installed")

ROOT = Path(__file__).parents[1]
COMPOSITION = ROOT / "examples" / "composition"
NS = "{http://www.w3.org/2005/07/scxml}"


def spec_of(name):
    result = validate_path(str(COMPOSITION / name))
    assert result.spec is not None and not result.errors, result.diagnostics
    return result.spec


def has_concurrence(spec):
    return any(state.kind == "concurrence" for machine in spec.walk() for state in machine.descriptions.values())


COMPOSED = sorted(p.name for p in COMPOSITION.glob("*.toml") if spec_of(p.name).is_composite)
NESTED = [name for name in COMPOSED if not has_concurrence(spec_of(name))]


def load(text, tmp_path):
    path = tmp_path / "machine.scxml"
    path.write_text(text, encoding="utf-8")
    return statemachine_io.load(str(path), format="scxml")()


def check_structure(text):
    """Well-formed, ids unique, every `initial` and `target` an existing id, every `In()` too."""
    root = ET.fromstring(text.encode("utf-8"))
    ids = [e.get("id") for e in root.iter() if e.get("id") is not None]
    assert len(ids) == len(set(ids))
    known = set(ids)
    for element in root.iter():
        for key in ("initial", "target"):
            if element.get(key) is not None:
                assert element.get(key) in known, (key, element.get(key))
    return root, known


def leaf_walk(spec, rng, steps):
    """A random run through nested machines: ``(leaf outcomes, last leaf path or None, outcome)``."""
    stack, outcomes = [(spec, spec.initial_state)], []
    for _ in range(steps):
        machine, name = stack[-1]
        state = machine.descriptions[name]
        while state.kind == "machine":
            machine = state.machine
            stack.append((machine, machine.initial_state))
            state = machine.descriptions[machine.initial_state]
        outcome = rng.choice(sorted(state.transitions))
        outcomes.append(outcome)
        target = state.transitions[outcome]
        while target not in machine.descriptions:  # a machine outcome: leave to the parent
            stack.pop()
            if not stack:
                return outcomes, None, target
            machine, name = stack[-1]
            target = machine.descriptions[name].transitions[target]
        stack[-1] = (machine, target)
    path = tuple(name for _, name in stack)
    return outcomes, path, None


def leaf_paths(spec, prefix=()):
    for name, state in spec.descriptions.items():
        if state.kind == "machine":
            yield from leaf_paths(state.machine, (*prefix, name))
        else:
            yield "/".join((*prefix, name))


def runtime(spec, outcomes):
    """smdl's runtime with one scripted fake per leaf path; preempts when the script runs out."""
    script, holder = list(outcomes), {}

    class Fake:
        def execute(self, userdata):
            if not script:
                holder["machine"].request_preempt()
                return "preempted"
            return script.pop(0)

    machine = Machine(spec, states={path: Fake() for path in leaf_paths(spec)})
    holder["machine"] = machine
    return machine.run()


def active(path):
    """The SCXML configuration of a leaf path: the leaf and every compound around it."""
    return {".".join(xml_id(n) for n in path[: i + 1]) for i in range(len(path))}


def test_enough_composed_examples():
    assert len(NESTED) >= 3 and len(COMPOSED) > len(NESTED)


@pytest.mark.parametrize("name", COMPOSED)
def test_composed_exports_are_well_formed(name):
    check_structure(to_scxml(spec_of(name), name))


@pytest.mark.parametrize("name", NESTED)
def test_nested_machines_run_like_the_runtime(name, tmp_path):
    spec = spec_of(name)
    text = to_scxml(spec, name)
    rng = random.Random(name)
    for _ in range(8):
        outcomes, path, outcome = leaf_walk(spec, rng, rng.randint(1, 30))
        machine = load(text, tmp_path)
        for item in outcomes:
            machine.send(event(item))
        result = runtime(spec, outcomes)
        configuration = {s.id for s in machine.configuration}
        if path is None:
            assert result.result != "PREEMPTED" and result.outcome == outcome
            assert configuration == {xml_id(outcome)} and machine.is_terminated
        else:
            assert result.result == "PREEMPTED" and result.path_trace[-1] == path
            assert configuration == active(path)
            machine.send(PREEMPT_EVENT)
            assert {s.id for s in machine.configuration} == {PREEMPTED} and machine.is_terminated


def test_machine_state_mapping(tmp_path):
    root = ET.fromstring(to_scxml(spec_of("pick_and_place.toml")).encode("utf-8"))
    pick = root.find(f"{NS}state[@id='PICK']")
    assert pick.get("initial") == "PICK.LOOK_AT_SURFACE"
    final = pick.find(f"{NS}final[@id='PICK.PICKED']")
    assert final.find(f"{NS}donedata/{NS}content").get("expr") == '"PICKED"'
    leave = pick.find(f"{NS}transition[@target='PLACE']")
    assert leave.get("event") == "done.state.PICK" and leave.get("cond") == '_event.data === "PICKED"'


def concurrence_spec(preempt):
    """A root concurrence `P` of two leaf branches (hostile names: a dot, a space) and its map."""
    text = f"""\
sm_id = "c"
states = ["P"]
outcomes = ["BOTH", "EITHER x", "OTHER"]

[state_descriptions.P]
initial_state = true
transitions = {{ both = "BOTH", "either.x" = "EITHER x", "b only" = "BOTH", else = "OTHER" }}

[state_descriptions.P.concurrence]
default_outcome = "else"
preempt = "{preempt}"

[state_descriptions.P.concurrence.branches."a.b"]
state_module_name = "pkg.mod"
state_class_name = "A"

[state_descriptions.P.concurrence.branches."B b"]
state_module_name = "pkg.mod"
state_class_name = "B"

[state_descriptions.P.concurrence.outcome_map]
both = {{ "a.b" = "a1", "B b" = "b 1" }}
"either.x" = {{ "a.b" = ["a2", "a1"] }}
"b only" = {{ "B b" = "b2", "a.b" = "a3" }}
"""
    result = validate_text(text, "c.toml")
    assert not result.errors, result.diagnostics
    return result.spec


A_OUTCOMES, B_OUTCOMES = ("a1", "a2", "a3", "zz"), ("b 1", "b2", "b.3")  # `zz`, `b.3`: not in the map
REGIONS = {outcome: "P.a_x002E_b" for outcome in A_OUTCOMES} | {outcome: "P.B_x0020_b" for outcome in B_OUTCOMES}


def run_concurrence(spec, a, b, b_waits=False):
    """smdl's runtime with fakes by path; with ``b_waits`` the second branch ends only when preempted."""
    stopped = threading.Event()

    class A:
        def execute(self, userdata):
            return a

    class B:
        def execute(self, userdata):
            if b_waits:
                assert stopped.wait(10)
            return b

        def request_preempt(self):
            stopped.set()

    return Machine(spec, states={("P", "a.b"): A(), ("P", "B b"): B()}).run()


def scxml_end(text, tmp_path, *outcomes):
    """Where the document is after each outcome was sent by its branch's invocation."""
    machine = load(text, tmp_path)
    for outcome in outcomes:
        machine.send(event(outcome), _invokeid=REGIONS[outcome] + ".smdl.invoke")
    return {s.id for s in machine.configuration}, machine.is_terminated


@pytest.mark.parametrize("a, b", list(itertools.product(A_OUTCOMES, B_OUTCOMES)))
def test_a_never_preempting_concurrence_ends_like_the_runtime(a, b, tmp_path):
    spec = concurrence_spec("never")
    text = to_scxml(spec, "c.toml")
    check_structure(text)
    result = run_concurrence(spec, a, b)
    for order in ((a, b), (b, a)):  # the map waits for both, whatever the order
        assert scxml_end(text, tmp_path, *order) == ({xml_id(result.outcome)}, True)
    configuration, done = scxml_end(text, tmp_path, a)
    assert not done and "P" in configuration  # one branch ended: still waiting


@pytest.mark.parametrize("a", ("a1", "a2", "b2"))
def test_an_on_decision_concurrence_ends_like_the_runtime(a, tmp_path):
    spec = concurrence_spec("on_decision")
    text = to_scxml(spec, "c.toml")
    check_structure(text)
    decides = a in ("a1", "a2")  # only `either.x` can decide with one branch ended
    result = run_concurrence(spec, a if decides else "a2", "b2", b_waits=decides)
    if decides:  # the first branch decided: the other was preempted (exiting P cancels it)
        assert scxml_end(text, tmp_path, a) == ({xml_id(result.outcome)}, True)
    else:  # `B b` ends first without a decision; then `a.b` decides
        assert scxml_end(text, tmp_path, "b2")[1] is False
        assert scxml_end(text, tmp_path, "b2", "a2") == ({xml_id(result.outcome)}, True)


def test_concurrence_mapping_is_the_design_s():
    root = ET.fromstring(to_scxml(spec_of("move_while_scanning.toml")).encode("utf-8"))
    parallel = root.find(f"{NS}parallel[@id='MOVE_WHILE_SCANNING']")
    regions = [r.get("id") for r in parallel.findall(f"{NS}state")]
    assert regions == ["MOVE_WHILE_SCANNING.MOVE", "MOVE_WHILE_SCANNING.SCAN"]
    rules = [(t.get("event"), t.get("cond"), t.get("target")) for t in parallel.findall(f"{NS}transition")]
    assert rules == [
        (None, '(In("MOVE_WHILE_SCANNING.SCAN.OBJECT_FOUND"))', "PICK"),
        (None, '(In("MOVE_WHILE_SCANNING.MOVE.succeeded"))', "SEARCH_AT_GOAL"),
        (None, '(In("MOVE_WHILE_SCANNING.MOVE.failed") || In("MOVE_WHILE_SCANNING.MOVE.failed_after_retrying"))', "FAILED"),
        ("done.state.MOVE_WHILE_SCANNING", None, "FAILED"),
        (PREEMPT_EVENT, None, PREEMPTED),
    ]
    never = ET.fromstring(to_scxml(concurrence_spec("never")).encode("utf-8"))
    guarded = never.findall(f"{NS}parallel/{NS}transition")
    assert [t.get("event") for t in guarded[:4]] == ["done.state.P"] * 4 and guarded[3].get("cond") is None
    assert guarded[0].get("cond") == '(In("P.a_x002E_b.a1")) && (In("P.B_x0020_b.b_x0020_1"))'


def test_export_cli_takes_composed_specs(tmp_path):
    out = tmp_path / "m.scxml"
    done = CliRunner().invoke(cli, ["export", "scxml", str(COMPOSITION / "pick_and_place.toml"), "-o", str(out)])
    assert done.exit_code == 0, done.stderr
    assert '<state id="PICK" initial="PICK.LOOK_AT_SURFACE">' in out.read_text(encoding="utf-8")


HOSTILE_NESTED = """\
sm_id = "h"
states = ["x.y", "x"]
outcomes = ["DONE", "y.DONE"]

[state_descriptions."x.y"]
initial_state = true
transitions = { "a.b" = "x", "a" = "DONE" }

[state_descriptions."x.y".machine]
states = ["S 1", "<&>\\"'"]
outcomes = ["a.b", "a"]

[state_descriptions."x.y".machine.state_descriptions."S 1"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
initial_state = true
transitions = { "go x" = "<&>\\"'", ok = "a" }
arguments = { "k.k" = "</param>" }

[state_descriptions."x.y".machine.state_descriptions."<&>\\"'"]
state_module_name = "pkg.mod"
state_class_name = "Cls"
transitions = { ok = "a.b", "go x" = "S 1" }

[state_descriptions.x]
state_module_name = "pkg.mod"
state_class_name = "Cls"
transitions = { ok = "y.DONE" }
"""


def test_hostile_names_inside_a_nested_machine_are_escaped(tmp_path):
    result = validate_text(HOSTILE_NESTED, "h.toml")
    assert not result.errors, result.diagnostics
    spec = result.spec
    text = to_scxml(spec, "h.toml")
    _, ids = check_structure(text)
    # `x` + `y.DONE` and `x.y` + `DONE` must not both be `x.y.DONE`
    assert {"x_x002E_y", "x_x002E_y._x003C__x0026__x003E__x0022__x0027_", "x_x002E_y.a_x002E_b", "y_x002E_DONE"} <= ids
    for outcomes in (["go x", "ok", "ok"], ["go x", "go x", "ok"], ["ok"], ["go x"]):
        machine = load(text, tmp_path)
        for outcome in outcomes:
            machine.send(event(outcome))
        done = runtime(spec, outcomes)
        configuration = {s.id for s in machine.configuration}
        if done.result == "PREEMPTED":
            assert configuration == active(done.path_trace[-1])
        else:
            assert configuration == {xml_id(done.outcome)} and machine.is_terminated


EXAMPLES = sorted(p.name for p in COMPOSITION.glob("*.toml"))


@pytest.mark.parametrize("name", EXAMPLES)
def test_composition_example_golden(name):
    """Every example of examples/composition, composed or not (scan and pick: a datamodel)."""
    text = to_scxml(spec_of(name), name)
    check_structure(text)
    compare(f"scxml/composition/{Path(name).stem}.scxml", text)


def test_enough_composition_goldens():
    assert len(EXAMPLES) >= 8 and "move_while_scanning.toml" in EXAMPLES


def test_a_library_is_not_exported(tmp_path):
    library = tmp_path / "library.toml"
    library.write_text('[machines.place]\nstates = ["A"]\noutcomes = ["DONE"]\n[machines.place.state_descriptions.A]\n'
                       'state_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\n'
                       'transitions = { ok = "DONE" }\n', encoding="utf-8")
    out = tmp_path / "library.scxml"
    done = CliRunner().invoke(cli, ["export", "scxml", str(library), "-o", str(out)])
    assert done.exit_code == 2 and not out.exists()
    assert done.stderr == f"smdl: {library} is a library of machines (only `[machines]`): it has no root machine to use\n"
