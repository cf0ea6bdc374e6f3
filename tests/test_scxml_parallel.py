"""`smdl export scxml` of concurrences: each leaf's outcome is addressed to its own region
(`_event.invokeid`), so branches that share outcome names run in python-statemachine like in
smdl's runtime (random walks replayed by the runtime); a concurrence as a branch is a nested
`<parallel>` (hand-derived expectations); `smdl.preempt` ends the run from any depth."""

from __future__ import annotations

import json
import random
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import examples
from golden_support import compare
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scxml_drive import NS, Replay, leaf_paths, leaves, load, random_walk, send

from smdl.cli import cli
from smdl.generate.export.scxml import to_scxml
from smdl.generate.export.scxml_text import PREEMPT_EVENT, PREEMPTED, xml_id
from smdl.validate.pipeline import validate_path, validate_text

pytest.importorskip("statemachine.io", reason="python-statemachine 3 (a test dependency) is not installed")

COMPOSITION = Path(__file__).parents[1] / "examples" / "composition"
MOVE = "MOVE_WHILE_SCANNING"


def spec_of(path):
    result = validate_path(str(path))
    assert result.spec is not None and not result.errors, result.diagnostics
    return result.spec


def spec_text(text):
    result = validate_text(text, "c.toml")
    assert result.spec is not None and not result.errors, result.diagnostics
    return result.spec


def configuration(machine):
    return {state.id for state in machine.configuration}


def drive(text, tmp_path, *steps):
    """Send ``(invoking state id, outcome)`` steps; the machine afterwards."""
    machine, known = load(text, tmp_path), leaves(text)
    for state, outcome in steps:
        assert state in configuration(machine), (state, configuration(machine))
        send(machine, known[state], outcome)
    return machine


def test_shared_outcome_names_reach_only_their_branch(tmp_path):
    """`succeeded` of MOVE must not move SCAN from LOOK to DETECT (and the other way round)."""
    text = to_scxml(spec_of(COMPOSITION / "move_while_scanning.toml"))
    look, run = f"{MOVE}.SCAN.LOOK", f"{MOVE}.MOVE.smdl.run"
    machine = drive(text, tmp_path, (look, "succeeded"))
    assert {f"{MOVE}.SCAN.DETECT", run} <= configuration(machine)  # MOVE still running
    machine = drive(text, tmp_path, (run, "succeeded"))
    assert configuration(machine) >= {"SEARCH_AT_GOAL", "SEARCH_AT_GOAL.LOOK"}  # arrived: SCAN was cancelled
    machine = load(text, tmp_path)
    machine.send("outcome.succeeded")  # from no invocation of the concurrence: nobody takes it
    assert {look, run} <= configuration(machine)


def test_invocations_inside_a_concurrence_are_named_and_addressed():
    root = ET.fromstring(to_scxml(spec_of(COMPOSITION / "move_while_scanning.toml")).encode("utf-8"))
    run = root.find(f".//{NS}state[@id='{MOVE}.MOVE.smdl.run']")
    assert run.find(f"{NS}invoke").get("id") == f"{MOVE}.MOVE.smdl.invoke"
    rules = [(t.get("event"), t.get("cond"), t.get("target")) for t in run.findall(f"{NS}transition")]
    guard = f'_event.invokeid === "{MOVE}.MOVE.smdl.invoke"'
    assert rules[0] == ("outcome.succeeded", guard, f"{MOVE}.MOVE.succeeded")
    assert rules[-1] == ("outcome", guard, f"{MOVE}.MOVE.smdl.other")  # any other outcome ends the branch
    pick = root.find(f".//{NS}state[@id='PICK.GRASP']")  # outside concurrences: as in a flat export
    assert pick.find(f"{NS}invoke").get("id") is None
    assert all(t.get("cond") is None for t in pick.findall(f"{NS}transition"))


# A second concurrence of the runtime's shapes: `never`, a machine branch with a nested machine
# and a leaf branch, the same outcome names in both, and a loop back into the concurrence.
NEVER = """\
sm_id = "twice"
states = ["P", "AGAIN"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.P]
initial_state = true
transitions = { ok = "DONE", retry = "AGAIN", else = "FAILED" }

[state_descriptions.P.concurrence]
default_outcome = "else"

[state_descriptions.P.concurrence.branches.A]
state_module_name = "m"
state_class_name = "A"

[state_descriptions.P.concurrence.branches."B b".machine]
states = ["X", "Y"]
outcomes = ["ok", "failed"]

[state_descriptions.P.concurrence.branches."B b".machine.state_descriptions.X]
state_module_name = "m"
state_class_name = "X"
initial_state = true
transitions = { ok = "Y", failed = "failed" }

[state_descriptions.P.concurrence.branches."B b".machine.state_descriptions.Y]
transitions = { done = "ok", failed = "failed" }

[state_descriptions.P.concurrence.branches."B b".machine.state_descriptions.Y.machine]
states = ["Z"]
outcomes = ["done", "failed"]

[state_descriptions.P.concurrence.branches."B b".machine.state_descriptions.Y.machine.state_descriptions.Z]
state_module_name = "m"
state_class_name = "Z"
initial_state = true
transitions = { ok = "done", failed = "failed", again = "Z" }

[state_descriptions.P.concurrence.outcome_map]
ok = { A = "ok", "B b" = "ok" }
retry = { A = "failed" }

[state_descriptions.AGAIN]
state_module_name = "m"
state_class_name = "Again"
transitions = { ok = "P", failed = "FAILED" }
"""


def concurrent_specs():
    return [pytest.param(spec_of(COMPOSITION / "move_while_scanning.toml"), id="move_while_scanning"),
            pytest.param(spec_text(NEVER), id="never")]


def order_free(spec) -> bool:
    """Whether no decision depends on the order of two branch ends the replay cannot pin down (a
    released leaf may end before the runtime has recorded the previous one): every `on_decision`
    entry names one branch (a `never` concurrence decides once all have ended)."""
    return all(state.concurrence.preempt == "never" or all(len(e) == 1 for e in state.concurrence.outcome_map.values())
               for machine in spec.walk() for state in machine.descriptions.values() if state.kind == "concurrence")


@pytest.mark.parametrize("spec", concurrent_specs())
def test_random_walks_end_like_the_runtime(spec, tmp_path):
    assert order_free(spec)
    text = to_scxml(spec)
    paths = list(leaf_paths(spec).values())
    rng = random.Random(spec.sm_id)
    ends = set()
    for _ in range(16):
        machine, sequence = random_walk(text, spec, rng, rng.randint(1, 30), tmp_path)
        terminated = machine.is_terminated
        result = Replay(sequence, terminated).run(spec, paths)
        if terminated:
            assert result.result != "PREEMPTED" and configuration(machine) == {xml_id(result.outcome)}
        else:
            assert result.result == "PREEMPTED"
            machine.send(PREEMPT_EVENT)
            assert configuration(machine) == {PREEMPTED} and machine.is_terminated
        ends.add(result.outcome if terminated else "PREEMPTED")
    assert len(ends) >= 3  # the walks reach different ends


def test_a_leaf_branch_outcome_the_map_does_not_name_ends_the_branch(tmp_path):
    """The runtime ends a branch whatever it returns; the default decides once all have ended."""
    text = to_scxml(spec_text(NEVER))
    machine = drive(text, tmp_path, ("P.A.smdl.run", "odd"), ("P.B_x0020_b.X", "ok"), ("P.B_x0020_b.Y.Z", "ok"))
    assert configuration(machine) == {"FAILED"}


def nested_spec(outer, inner):
    """`P` (preempt `outer`): a leaf `A` and a concurrence `Q` (preempt `inner`) of leaves `B`, `C`."""
    return spec_text(f"""\
sm_id = "nested"
states = ["P", "AFTER"]
outcomes = ["DONE", "FAILED", "OTHER"]

[state_descriptions.P]
initial_state = true
transitions = {{ both = "DONE", q_only = "AFTER", else = "FAILED" }}

[state_descriptions.P.concurrence]
default_outcome = "else"
preempt = "{outer}"
outcome_map = {{ both = {{ A = "a1", Q = "qy" }}, q_only = {{ Q = "qz" }} }}

[state_descriptions.P.concurrence.branches.A]
state_module_name = "m"
state_class_name = "A"

[state_descriptions.P.concurrence.branches.Q.concurrence]
default_outcome = "qx"
preempt = "{inner}"
outcome_map = {{ qy = {{ B = "b1", C = "c1" }}, qz = {{ B = "b2" }} }}

[state_descriptions.P.concurrence.branches.Q.concurrence.branches.B]
state_module_name = "m"
state_class_name = "B"
arguments = {{ k = 1 }}

[state_descriptions.P.concurrence.branches.Q.concurrence.branches.C]
state_module_name = "m"
state_class_name = "C"

[state_descriptions.AFTER]
state_module_name = "m"
state_class_name = "After"
transitions = {{ ok = "OTHER" }}
""")


A, B, C = "P.A.smdl.run", "P.Q.smdl.run.B.smdl.run", "P.Q.smdl.run.C.smdl.run"

# (outer preempt, inner preempt, steps, where the run is then), derived by hand from rule R5:
# `never` waits for every branch, `on_decision` decides as soon as an entry holds (and cancels the
# rest); entries are tried in document order, the default when none holds once all have ended.
NESTED_CASES = [
    ("on_decision", "never", [(A, "a1"), (B, "b1"), (C, "c1")], {"DONE"}),
    ("on_decision", "never", [(B, "b1"), (C, "c1"), (A, "a1")], {"DONE"}),
    # Q ends `qz` (B = b2) once C ended too; `q_only` decides with A still running
    ("on_decision", "never", [(B, "b2"), (C, "c1")], {"AFTER"}),
    ("on_decision", "never", [(B, "b2"), (C, "c1"), ("AFTER", "ok")], {"OTHER"}),
    # no entry of Q holds: its default `qx`; then no entry of P: its default
    ("on_decision", "never", [(B, "b1"), (C, "c2"), (A, "a1")], {"FAILED"}),
    # A returns an outcome the map does not name: A has ended, `both` can no longer hold
    ("on_decision", "never", [(A, "a9"), (B, "b1"), (C, "c1")], {"FAILED"}),
    # Q waits for C although B decided nothing yet: still running, A ended
    ("on_decision", "never", [(A, "a1"), (B, "b1")], {"P", "P.A", "P.A.a1", "P.Q", "P.Q.smdl.run", "P.Q.smdl.run.B",
                                                      "P.Q.smdl.run.B.b1", "P.Q.smdl.run.C", C}),
    # the inner concurrence decides on B alone (C is cancelled); the outer one still waits for A
    ("never", "on_decision", [(B, "b2")], {"P", "P.A", A, "P.Q", "P.Q.qz"}),
    ("never", "on_decision", [(B, "b2"), (A, "a1")], {"AFTER"}),
    ("never", "on_decision", [(B, "b1"), (C, "c1"), (A, "a1")], {"DONE"}),
    ("never", "on_decision", [(A, "a2"), (B, "b1"), (C, "c1")], {"FAILED"}),
    ("never", "never", [(C, "c1"), (A, "a1"), (B, "b1")], {"DONE"}),
    ("never", "never", [(B, "b2"), (A, "a1"), (C, "c2")], {"AFTER"}),
]


@pytest.mark.parametrize(("outer", "inner", "steps", "expected"), NESTED_CASES)
def test_a_concurrence_as_a_branch_runs_as_a_nested_parallel(outer, inner, steps, expected, tmp_path):
    machine = drive(to_scxml(nested_spec(outer, inner)), tmp_path, *steps)
    assert configuration(machine) == expected
    assert machine.is_terminated == (expected <= {"DONE", "FAILED", "OTHER"})


def test_a_nested_parallel_has_its_outcome_map_and_finals():
    root = ET.fromstring(to_scxml(nested_spec("on_decision", "never")).encode("utf-8"))
    region = root.find(f"{NS}parallel[@id='P']/{NS}state[@id='P.Q']")
    assert region.get("initial") == "P.Q.smdl.run"
    assert [f.get("id") for f in region.findall(f"{NS}final")] == ["P.Q.qy", "P.Q.qz", "P.Q.qx"]
    inner = region.find(f"{NS}parallel[@id='P.Q.smdl.run']")
    rules = [(t.get("event"), t.get("cond"), t.get("target")) for t in inner.findall(f"{NS}transition")]
    assert rules == [
        ("done.state.P.Q.smdl.run", '(In("P.Q.smdl.run.B.b1")) && (In("P.Q.smdl.run.C.c1"))', "P.Q.qy"),
        ("done.state.P.Q.smdl.run", '(In("P.Q.smdl.run.B.b2"))', "P.Q.qz"),
        ("done.state.P.Q.smdl.run", None, "P.Q.qx"),
    ]
    invoke = inner.find(f".//{NS}state[@id='{B}']/{NS}invoke")
    assert invoke.get("id") == "P.Q.smdl.run.B.smdl.invoke" and invoke.find(f"{NS}param").get("expr") == "1"
    outer = [t.get("cond") for t in root.findall(f"{NS}parallel[@id='P']/{NS}transition")]
    assert outer[0] == '(In("P.A.a1")) && (In("P.Q.qy"))'


def test_export_cli_writes_a_concurrence_branch(tmp_path):
    source = tmp_path / "nested.toml"
    source.write_text('sm_id = "n"\nstates = ["P"]\noutcomes = ["DONE"]\n[state_descriptions.P]\ninitial_state = true\n'
                      'transitions = { ok = "DONE", else = "DONE" }\n[state_descriptions.P.concurrence]\n'
                      'default_outcome = "else"\noutcome_map = { ok = { Q = "y" } }\n'
                      '[state_descriptions.P.concurrence.branches.Q.concurrence]\ndefault_outcome = "x"\n'
                      'outcome_map = { y = { B = "b" } }\n'
                      'branches = { B = { state_module_name = "m", state_class_name = "B" } }\n', encoding="utf-8")
    out = tmp_path / "out.scxml"
    done = CliRunner().invoke(cli, ["export", "scxml", str(source), "-o", str(out)])
    assert done.exit_code == 0, done.stderr
    assert '<parallel id="P.Q.smdl.run">' in out.read_text(encoding="utf-8")


PREEMPT_POINTS = [
    ("move_while_scanning", [("MOVE_WHILE_SCANNING.SCAN.LOOK", "succeeded")]),  # in a parallel, a nested machine
    ("move_while_scanning", [("MOVE_WHILE_SCANNING.MOVE.smdl.run", "succeeded")]),  # in a nested machine after it
    ("move_while_scanning", [("MOVE_WHILE_SCANNING.SCAN.LOOK", "succeeded"), ("MOVE_WHILE_SCANNING.SCAN.DETECT", "found"),
                             ("PICK.LOOK_AT_SURFACE", "succeeded")]),
    ("nested", [(A, "a1")]),  # inside a nested parallel
    ("nested", [(B, "b1")]),
    ("nested", []),
]


@pytest.mark.parametrize(("name", "steps"), PREEMPT_POINTS)
def test_run_level_preemption_reaches_the_root_from_any_depth(name, steps, tmp_path):
    spec = spec_of(COMPOSITION / "move_while_scanning.toml") if name == "move_while_scanning" else nested_spec("on_decision", "never")
    machine = drive(to_scxml(spec), tmp_path, *steps)
    assert len(configuration(machine)) > 1 and not machine.is_terminated
    machine.send(PREEMPT_EVENT)
    assert configuration(machine) == {PREEMPTED} and machine.is_terminated


def test_hostile_names_in_concurrences_stay_unique(tmp_path):
    """A name `smdl` cannot meet the ids the export adds (`smdl.PREEMPTED`, `X.smdl.run`, `X.smdl.invoke`)."""
    spec = spec_text("""\
sm_id = "h"
states = ["smdl"]
outcomes = ["DONE"]

[state_descriptions.smdl]
initial_state = true
transitions = { smdl = "DONE", run = "DONE" }

[state_descriptions.smdl.machine]
states = ["PREEMPTED"]
outcomes = ["smdl", "run"]

[state_descriptions.smdl.machine.state_descriptions.PREEMPTED]
initial_state = true
transitions = { smdl = "smdl", run = "PREEMPTED" }

[state_descriptions.smdl.machine.state_descriptions.PREEMPTED.concurrence]
default_outcome = "run"
preempt = "on_decision"
outcome_map = { smdl = { smdl = ["invoke", "smdl"] } }

[state_descriptions.smdl.machine.state_descriptions.PREEMPTED.concurrence.branches.smdl]
state_module_name = "m"
state_class_name = "C"

[state_descriptions.smdl.machine.state_descriptions.PREEMPTED.concurrence.branches.run]
state_module_name = "m"
state_class_name = "C"
""")
    text = to_scxml(spec)
    root = ET.fromstring(text.encode("utf-8"))
    ids = [e.get("id") for e in root.iter() if e.get("id") is not None]
    assert len(ids) == len(set(ids))
    for element in root.iter():
        assert element.get("target") is None or element.get("target") in ids
    inner, branch = "_x0073_mdl.PREEMPTED", "_x0073_mdl.PREEMPTED._x0073_mdl"
    assert {"_x0073_mdl", inner, f"{branch}.smdl.run", f"{branch}.smdl.invoke", f"{branch}.invoke", PREEMPTED} <= set(ids)
    running = {"_x0073_mdl", inner, branch, f"{branch}.smdl.run", f"{inner}.run", f"{inner}.run.smdl.run"}
    assert configuration(drive(text, tmp_path)) == running
    assert configuration(drive(text, tmp_path, (f"{branch}.smdl.run", "invoke"))) == {"DONE"}
    machine = drive(text, tmp_path, (f"{inner}.run.smdl.run", "x"), (f"{branch}.smdl.run", "y"))
    assert configuration(machine) == running  # the default `run` enters the concurrence again
    machine.send(PREEMPT_EVENT)
    assert configuration(machine) == {PREEMPTED}


def test_nested_concurrence_golden():
    """The whole document of a concurrence as a branch (SMDL_UPDATE_GOLDEN=1 rewrites it)."""
    compare("scxml/nested_concurrence.scxml", to_scxml(nested_spec("on_decision", "never"), "nested.toml"))


NAME = st.lists(st.sampled_from(["a", "B", "1", ".", " ", "_x", "-", "<", "&", '"', "é", "smdl", "run"]),
                min_size=1, max_size=4).map("".join)


@settings(max_examples=examples(40), deadline=None, suppress_health_check=list(HealthCheck))
@given(names=st.lists(NAME, min_size=4, max_size=4, unique=True), outcomes=st.lists(NAME, min_size=4, max_size=4, unique=True),
       preempt=st.sampled_from(["never", "on_decision"]))
def test_any_names_make_a_valid_document_that_runs(names, outcomes, preempt, tmp_path_factory):
    """Leaf branches `a`, `b` and a concurrence branch `q` of a leaf `c`: ids stay unique, every
    target and `In()` names an id, and the branches' outcomes reach the map's entry."""
    a, b, q, c = (json.dumps(n) for n in names)
    x, y, z, entry = (json.dumps(o) for o in outcomes)
    result = validate_text(f"""\
sm_id = "h"
states = ["P"]
outcomes = ["DONE", "OTHER"]
[state_descriptions.P]
initial_state = true
transitions = {{ {entry} = "DONE", "smdl other" = "OTHER" }}
[state_descriptions.P.concurrence]
default_outcome = "smdl other"
preempt = "{preempt}"
outcome_map = {{ {entry} = {{ {a} = {x}, {b} = {y}, {q} = {z} }} }}
[state_descriptions.P.concurrence.branches.{a}]
state_module_name = "m"
state_class_name = "A"
[state_descriptions.P.concurrence.branches.{b}]
state_module_name = "m"
state_class_name = "B"
[state_descriptions.P.concurrence.branches.{q}.concurrence]
default_outcome = "smdl"
outcome_map = {{ {z} = {{ {c} = {x} }} }}
[state_descriptions.P.concurrence.branches.{q}.concurrence.branches.{c}]
state_module_name = "m"
state_class_name = "C"
""", "h.toml")
    assume(result.spec is not None and not result.errors)
    text = to_scxml(result.spec)
    root = ET.fromstring(text.encode("utf-8"))
    ids = [e.get("id") for e in root.iter() if e.get("id") is not None]
    assert len(ids) == len(set(ids))
    for element in root.iter():
        assert element.get("target") is None or element.get("target") in ids
        for state in re.findall(r'In\("([^"]*)"\)', element.get("cond") or ""):
            assert state in ids
    known = leaves(text)
    assert len(known) == 3 and all(leaf.invoke in ids for leaf in known.values())
    machine = load(text, tmp_path_factory.mktemp("h"))
    for leaf, outcome in zip(known.values(), (outcomes[0], outcomes[1], outcomes[0]), strict=True):
        send(machine, leaf, xml_id(outcome))
    assert configuration(machine) == {"DONE"}
