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

from smdl.cli import cli
from smdl.export.scxml import PREEMPT_EVENT, PREEMPTED, event, to_scxml, xml_id
from smdl.pipeline import validate_path, validate_text
from smdl.runtime import Machine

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
