"""Running nested machines: entry at the initial state, outcomes through the using state's
transitions, instances by path, events with paths, ``smdl run --set PATH.arg --param``."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner

from smdl.cli import cli
from smdl.cli.common import check
from smdl.runtime import ERROR, FINISHED, PREEMPTED, Machine

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "composition"
SCHEMA = json.loads((ROOT / "schemas" / "smdl-events.schema.json").read_text(encoding="utf-8"))


class Scripted:
    """A ready state that returns its script's outcomes in order (and records its userdata)."""

    def __init__(self, *outcomes, action=None):
        self.outcomes = list(outcomes)
        self.action = action
        self.calls = 0

    def execute(self, userdata):
        self.calls += 1
        if self.action is not None:
            self.action(userdata)
        return self.outcomes.pop(0)


def spec_of(path):
    result = check(str(path)).result
    assert not result.errors, result.diagnostics
    return result.spec


def valid(events):
    for event in events:
        jsonschema.validate(event, SCHEMA)
    assert [e["seq"] for e in events] == list(range(len(events)))
    return events


def pick_and_place_states(grasp=("failed", "find_objects_before_picking", "succeeded")):
    return {
        "GO_TO_TABLE": Scripted("succeeded"),
        "PICK/LOOK_AT_SURFACE": Scripted("succeeded"),
        "PICK/FIND_OBJECTS": Scripted("succeeded", "succeeded"),
        "PICK/GRASP": Scripted(*grasp),
        ("PLACE", "PLACE_OBJECT"): Scripted("succeeded"),
        ("PLACE", "RETREAT"): Scripted("succeeded"),
    }


def test_pick_and_place_reaches_done_through_both_nested_machines():
    events = []
    result = Machine(spec_of(EXAMPLES / "pick_and_place.toml"), states=pick_and_place_states()).run(
        on_event=events.append)
    assert (result.result, result.outcome) == (FINISHED, "DONE")
    assert result.trace == ["GO_TO_TABLE", "PICK", "PLACE"]
    assert result.path_trace == [
        ("GO_TO_TABLE",), ("PICK",), ("PICK", "LOOK_AT_SURFACE"), ("PICK", "FIND_OBJECTS"), ("PICK", "GRASP"),
        ("PICK", "GRASP"), ("PICK", "FIND_OBJECTS"), ("PICK", "GRASP"), ("PLACE",), ("PLACE", "PLACE_OBJECT"),
        ("PLACE", "RETREAT"),
    ]
    valid(events)
    shape = [(e["event"], "/".join(e.get("path", [])), e.get("machine")) for e in events]
    assert shape[:4] == [("started", "", None), ("transition", "GO_TO_TABLE", "pick_and_place"),
                         ("state_entered", "PICK", "pick_and_place"), ("transition", "PICK/LOOK_AT_SURFACE", "pick")]
    exited = [e for e in events if e["event"] == "state_exited"]
    assert [(e["state"], e["kind"], e["outcome"], e["result"]) for e in exited] == [
        ("PICK", "machine", "PICKED", None), ("PLACE", "machine", "PLACED", None)]
    # the composite's own transition follows its state_exited, with the sub-machine's outcome
    after = events[events.index(exited[0]) + 1]
    assert (after["event"], after["state"], after["outcome"], after["target"]) == ("transition", "PICK", "PICKED", "PLACE")
    started = events[0]
    assert set(started["machines"]) == {"", "PICK", "PLACE"}
    assert {"source": "GRASP", "target": "PICKED", "name": "succeeded"} in started["machines"]["PICK"]


@pytest.mark.parametrize(("grasp", "outcome", "result"), [
    (("failed_after_retrying",), "FAILED", "FAILED"),
    (("succeeded",), "DONE", FINISHED),
])
def test_a_sub_machine_outcome_takes_the_using_state_transition(grasp, outcome, result):
    states = pick_and_place_states(grasp)
    states["PICK/FIND_OBJECTS"] = Scripted("succeeded")
    ran = Machine(spec_of(EXAMPLES / "pick_and_place.toml"), states=states).run()
    assert (ran.outcome, ran.result) == (outcome, result)


def test_nothing_to_pick_maps_to_done_without_placing():
    states = pick_and_place_states()
    states["PICK/FIND_OBJECTS"] = Scripted("no_objects")
    ran = Machine(spec_of(EXAMPLES / "pick_and_place.toml"), states=states).run()
    assert (ran.outcome, ran.trace) == ("DONE", ["GO_TO_TABLE", "PICK"])
    assert states[("PLACE", "PLACE_OBJECT")].calls == 0


def test_a_ready_object_replaces_a_whole_nested_machine():
    states = {"GO_TO_TABLE": Scripted("succeeded"), "PICK": Scripted("PICKED"), "PLACE": Scripted("FAILED")}
    events = []
    ran = Machine(spec_of(EXAMPLES / "pick_and_place.toml"), states=states).run(on_event=events.append)
    assert (ran.outcome, ran.path_trace) == ("FAILED", [("GO_TO_TABLE",), ("PICK",), ("PLACE",)])
    assert not [e for e in valid(events) if e["event"] == "state_entered"]


LOOPING = """
sm_id = "looping"
states = ["WORK", "CHECK"]
outcomes = ["DONE"]

[state_descriptions.WORK]
initial_state = true
transitions = { OK = "CHECK", AGAIN = "WORK" }

[state_descriptions.WORK.machine]
states = ["FIRST", "SECOND"]
outcomes = ["OK", "AGAIN"]

[state_descriptions.WORK.machine.state_descriptions.FIRST]
state_module_name = "compose_fakes"
state_class_name = "Counted"
initial_state = true
transitions = { go = "SECOND", again = "AGAIN" }
arguments = { label = "first" }

[state_descriptions.WORK.machine.state_descriptions.SECOND]
state_module_name = "compose_fakes"
state_class_name = "Counted"
transitions = { go = "OK", again = "AGAIN" }
arguments = { label = "second" }

[state_descriptions.CHECK]
state_module_name = "compose_fakes"
state_class_name = "Counted"
transitions = { go = "DONE", again = "DONE" }
arguments = { label = "check" }
"""

FAKES = '''
BUILT = []
SCRIPT = {}

class Counted:
    def __init__(self, label, name, sm_id):
        BUILT.append((label, name, sm_id))
        self.label = label

    def execute(self, userdata):
        userdata.setdefault("seen", []) if hasattr(userdata, "setdefault") else None
        userdata["seen"] = userdata.get("seen", []) + [self.label]
        return SCRIPT[self.label].pop(0)
'''


@pytest.fixture
def fakes(tmp_path, monkeypatch):
    (tmp_path / "compose_fakes.py").write_text(FAKES, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib
    import sys

    sys.modules.pop("compose_fakes", None)
    module = importlib.import_module("compose_fakes")
    yield module
    sys.modules.pop("compose_fakes", None)


def write(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_re_entry_restarts_at_the_initial_state_with_the_same_instances(tmp_path, fakes):
    fakes.SCRIPT.update(first=["go", "again", "go"], second=["again", "go"], check=["go"])
    ran = Machine(spec_of(write(tmp_path, LOOPING))).run()
    assert ran.result == FINISHED
    assert ran.userdata["seen"] == ["first", "second", "first", "first", "second", "check"]
    assert ran.trace == ["WORK", "WORK", "WORK", "CHECK"]
    # constructed on first entry, once per path, with their own name and innermost sm_id
    assert fakes.BUILT == [("first", "FIRST", "WORK"), ("second", "SECOND", "WORK"), ("check", "CHECK", "looping")]


def test_eager_construction_builds_every_depth_before_the_first_state(tmp_path, fakes):
    fakes.SCRIPT.update(first=["go"], second=["go"], check=["go"])
    machine = Machine(spec_of(write(tmp_path, LOOPING)), construct="eager")
    assert machine.run().result == FINISHED
    assert sorted(label for label, _, _ in fakes.BUILT) == ["check", "first", "second"]


def test_arguments_by_path_override_the_spec(tmp_path, fakes):
    fakes.SCRIPT.update(first=["go"], second=["go"], check=["go"])
    machine = Machine(spec_of(write(tmp_path, LOOPING)), arguments={"WORK/SECOND": {"label": "changed"},
                                                                     ("CHECK",): {"label": "check"}})
    fakes.SCRIPT["changed"] = ["go"]
    ran = machine.run()
    assert ran.userdata["seen"] == ["first", "changed", "check"]


def test_a_state_that_raises_inside_a_sub_machine_ends_the_run_error_once():
    def boom(userdata):
        raise ValueError("gripper lost")

    states = pick_and_place_states()
    states["PICK/GRASP"] = Scripted(action=boom)
    events = []
    ran = Machine(spec_of(EXAMPLES / "pick_and_place.toml"), states=states).run(on_event=events.append)
    assert ran.result == ERROR
    assert ran.message == "state `PICK/GRASP` raised ValueError: gripper lost"
    errors = [e for e in valid(events) if e["event"] == "error"]
    assert [(e["path"], e["machine"]) for e in errors] == [(["PICK", "GRASP"], "pick")]
    exited = [e for e in events if e["event"] == "state_exited"]
    assert [(e["state"], e["outcome"], e["result"]) for e in exited] == [("PICK", None, ERROR)]
    assert events[-1]["event"] == "finished" and events[-1]["result"] == ERROR


def test_an_outcome_without_transition_inside_a_sub_machine_is_an_error():
    states = pick_and_place_states(("dropped",))
    states["PICK/FIND_OBJECTS"] = Scripted("succeeded")
    ran = Machine(spec_of(EXAMPLES / "pick_and_place.toml"), states=states).run()
    assert ran.result == ERROR and "`dropped`" in ran.message
    assert ran.message.startswith("state `PICK/GRASP` returned `dropped`, which has no transition")


def test_run_level_preemption_reaches_the_leaf_inside_a_sub_machine():
    spec = spec_of(EXAMPLES / "pick_and_place.toml")
    asked = []

    class Grasp:
        def execute(self, userdata):
            machine.request_preempt()
            return "succeeded"

        def request_preempt(self):
            asked.append("GRASP")

    states = pick_and_place_states()
    states["PICK/FIND_OBJECTS"] = Scripted("succeeded")
    states["PICK/GRASP"] = Grasp()
    machine = Machine(spec, states=states)
    events = []
    ran = machine.run(on_event=events.append)
    assert (ran.result, ran.message) == (PREEMPTED, "preempted in state `PICK/GRASP`")
    assert asked == ["GRASP"]
    valid(events)
    exited = [e for e in events if e["event"] == "state_exited"]
    assert [(e["state"], e["result"]) for e in exited] == [("PICK", PREEMPTED)]


def test_check_imports_every_depth_and_names_paths():
    problems = Machine(spec_of(EXAMPLES / "pick_and_place.toml")).check()
    assert any(p.startswith("state `PICK/GRASP`: cannot import module") for p in problems)
    assert any(p.startswith("state `PLACE/RETREAT`:") for p in problems)


def test_a_flat_run_has_paths_equal_to_its_names():
    ran = Machine(spec_of(EXAMPLES / "pick.toml"), states={
        "LOOK_AT_SURFACE": Scripted("succeeded"), "FIND_OBJECTS": Scripted("no_objects"),
        "GRASP": Scripted()}).run()
    assert ran.path_trace == [("LOOK_AT_SURFACE",), ("FIND_OBJECTS",)]


def test_a_flat_machine_runs_the_root_table_of_its_tree():
    """A flat spec is a tree of one machine of leaves: the machine's table is that tree's root table."""
    from smdl.runtime.tree import TreeTable

    spec = spec_of(EXAMPLES / "pick.toml")
    table = Machine(spec, arguments={"GRASP": {"speed": 2}}).table
    root = TreeTable(spec, {"GRASP": {"speed": 2}}).root.table
    assert (table.transitions, table.plan, table.initial, table.outcomes, table.success) == (
        root.transitions, root.plan, root.initial, root.outcomes, root.success)
    assert table.plan["GRASP"][2]["speed"] == 2 and list(table.plan) == list(spec.descriptions)


def test_table_of_a_composed_spec_is_its_root_machine_of_leaves():
    """Composite states have no class to build: they are not in the root table's plan."""
    from smdl.runtime import table_of

    table = table_of(spec_of(EXAMPLES / "pick_and_place.toml"))
    assert list(table.plan) == ["GO_TO_TABLE"]
    assert set(table.transitions) == {"GO_TO_TABLE", "PICK", "PLACE"}


# -- smdl run --------------------------------------------------------------------------

PARAMETERISED = """
sm_id = "outer"
states = ["INNER"]
outcomes = ["DONE"]

[parameters]
label = "outer-default"

[state_descriptions.INNER]
initial_state = true
machine = "#inner"
arguments = { label = { param = "label" } }
transitions = { OK = "DONE", AGAIN = "DONE" }

[machines.inner]
states = ["FIRST"]
outcomes = ["OK", "AGAIN"]

[machines.inner.parameters]
label = "inner-default"

[machines.inner.state_descriptions.FIRST]
state_module_name = "compose_fakes"
state_class_name = "Counted"
initial_state = true
transitions = { go = "OK", again = "AGAIN" }
arguments = { label = { param = "label" } }
"""


def invoke(*args):
    return CliRunner().invoke(cli, ["run", *map(str, args)], catch_exceptions=False)


def events_of(path):
    return valid([json.loads(line) for line in Path(path).read_text(encoding="utf-8").splitlines()])


def test_cli_runs_a_composed_spec_and_sets_a_nested_argument_by_path(tmp_path, fakes):
    fakes.SCRIPT.update(changed=["go"], second=["go"], check=["go"])
    spec = write(tmp_path, LOOPING)
    out = tmp_path / "events.jsonl"
    ran = invoke(spec, "--set", "WORK/FIRST.label=changed", "--events", out)
    assert ran.exit_code == 0, ran.output
    seen = [e["path"] for e in events_of(out) if e["event"] == "transition"]
    assert seen == [["WORK", "FIRST"], ["WORK", "SECOND"], ["WORK"], ["CHECK"]]


def test_cli_set_names_the_paths_when_the_state_is_unknown(tmp_path, fakes):
    ran = invoke(write(tmp_path, LOOPING), "--set", "WORK/THIRD.label=x")
    assert ran.exit_code == 2
    assert "no state `WORK/THIRD`" in ran.output and "WORK/FIRST" in ran.output


@pytest.mark.parametrize(("options", "label"), [
    ((), "outer-default"),
    (("--param", "label=from-cli"), "from-cli"),
])
def test_cli_param_binds_the_root_parameters_down_the_tree(tmp_path, fakes, options, label):
    fakes.SCRIPT[label] = ["go"]
    ran = invoke(write(tmp_path, PARAMETERISED), *options, "--userdata", "{}", "-q")
    assert ran.exit_code == 0, ran.output
    assert fakes.BUILT == [(label, "FIRST", "inner")]


@pytest.mark.parametrize(("text", "message"), [
    (PARAMETERISED, "machine `outer` declares no parameter `colour` (its parameters: `label`)"),
    (LOOPING, "machine `looping` declares no `[parameters]`"),
])
def test_cli_unknown_param_is_a_usage_error(tmp_path, fakes, text, message):
    ran = invoke(write(tmp_path, text), "--param", "colour=red")
    assert ran.exit_code == 2
    assert message in ran.output
    assert fakes.BUILT == []


def test_cli_param_needs_name_equals_value(tmp_path, fakes):
    ran = invoke(write(tmp_path, PARAMETERISED), "--param", "label")
    assert ran.exit_code == 2 and "--param 'label': expected NAME=VALUE" in ran.output


# -- every design example (the concurrence one is in test_runtime_compose_concurrent.py) --------

class FirstOutcome:
    """Always returns the first outcome of its state's transitions."""

    def __init__(self, row):
        self.outcome = next(iter(row))

    def execute(self, userdata):
        return self.outcome


def first_outcome_states(machine):
    from smdl.runtime.tree import TreeTable

    if not isinstance(machine.table, TreeTable):
        return {name: FirstOutcome(row) for name, row in machine.table.transitions.items()}
    return {(*node.path, name): FirstOutcome(row) for node in machine.table.root.walk()
            for name, row in node.table.transitions.items() if node.kinds[name] == "leaf"}


@pytest.mark.parametrize(("name", "outcome", "paths"), [
    ("in_file_extends.toml", "DONE", ["PICK_CUP", "PICK_CUP/GRASP", "PICK_GLASS", "PICK_GLASS/GRASP"]),
    ("inline_nested.toml", "DONE", ["PICK", "PICK/GRASP"]),
    ("pick.toml", "PICKED", ["LOOK_AT_SURFACE", "FIND_OBJECTS", "GRASP"]),
    ("pick_and_place.toml", "DONE", ["GO_TO_TABLE", "PICK", "PICK/LOOK_AT_SURFACE", "PICK/FIND_OBJECTS",
                                     "PICK/GRASP", "PLACE", "PLACE/PLACE_OBJECT", "PLACE/RETREAT"]),
    ("pick_bottle.toml", "DONE", ["GO_TO_TABLE", "FIND_OBJECT", "GRASP_OBJECT"]),
    ("pick_bottle_lucy.toml", "HANDED_OVER", ["GO_TO_TABLE", "GRASP_OBJECT", "HANDOVER"]),
    ("scan.toml", "OBJECT_FOUND", ["LOOK", "DETECT"]),
])
def test_every_design_example_runs_with_scripted_states(name, outcome, paths):
    spec = spec_of(EXAMPLES / name)
    machine = Machine(spec)
    events = []
    ran = Machine(spec, states=first_outcome_states(machine)).run(on_event=events.append)
    assert (ran.result, ran.outcome) == (FINISHED, outcome)
    assert ["/".join(path) for path in ran.path_trace] == paths
    valid(events)
    assert any("path" in e for e in events) == spec.is_composite  # flat runs keep their events


@pytest.mark.parametrize(("name", "path", "expected"), [
    ("pick_and_place.toml", "PICK/GRASP", {"picking_surface_prefix": "table", "number_of_retries": 5}),
    ("pick_and_place.toml", "PLACE/PLACE_OBJECT", {"placing_surface_prefix": "table", "number_of_retries": 3}),
    ("in_file_extends.toml", "PICK_CUP/GRASP", {"number_of_retries": 3}),
    ("in_file_extends.toml", "PICK_GLASS/GRASP", {"number_of_retries": 10, "max_velocity": 0.1}),
    ("move_while_scanning.toml", "PICK/GRASP", {"picking_surface_prefix": "kitchen_counter", "number_of_retries": 3}),
    ("move_while_scanning.toml", "MOVE_WHILE_SCANNING/SCAN/DETECT", {"object_class": "cup"}),
])
def test_each_leaf_gets_its_bound_arguments_by_path(name, path, expected):
    assert dict(Machine(spec_of(EXAMPLES / name)).table.plan[path][2]) == expected
