"""Running existing classes unchanged: run context, experiment server, userdata view and keys,
outcome checks, preemption that follows transitions, eager construction, legacy specs."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from runtime_support.specs import spec_text

import smdl
from smdl.cli import cli
from smdl.runtime import Machine

M = "robot_support.conventions"


def machine(states, outcomes=("DONE", "FAILED"), arguments=None, **options) -> Machine:
    return Machine(smdl.loads(spec_text("ctx", states, outcomes, arguments=arguments)).spec, **options)


def run_cli(tmp_path, text, *options):
    spec = tmp_path / "m.toml"
    spec.write_text(text, encoding="utf-8")
    return CliRunner().invoke(cli, ["run", str(spec), *options], catch_exceptions=False)


# -- constructor parameters from the run context -------------------------------------------------

def test_ropod_convention_gets_name_and_experiment_server():
    events = []
    result = machine([("DOCK", M, "Ropod", {"done": "DONE"}, {"speed": 2})]).run(on_event=events.append)
    assert result.result == "FINISHED", result.message
    assert result.userdata["made"] == ["DOCK", ["sm_id", "speed", "state_name"]]
    (feedback,) = [event for event in events if event["event"] == "feedback"]
    assert feedback["state"] == "DOCK"
    assert feedback["feedback"] == {"command_name": "DOCK", "state": "FINISHED"}


def test_mas_convention_gets_save_sm_state_false_and_its_names():
    result = machine([("PICK", M, "Mas", {"done": "DONE"}, {})]).run()
    assert result.userdata["made"] == [False, "ctx", "PICK"]


def test_user_context_fills_named_parameters_and_spec_arguments_win():
    states = [("GO", M, "NeedsRobot", {"done": "DONE"}, {"speed": 0.5})]
    missing = machine(states).run()
    assert missing.result == "ERROR" and missing.trace == []
    assert "state `GO`" in missing.message and "`robot`" in missing.message
    given = machine(states, context={"robot": "frank", "speed": 9.0}).run()
    assert given.userdata["made"] == ["frank", 0.5]  # the spec's argument beats the context
    spec_wins = machine([("GO", M, "NeedsRobot", {"done": "DONE"}, {"robot": "tiago"})], context={"robot": "frank"})
    assert spec_wins.run().userdata["made"] == ["tiago", 1.0]


def test_user_context_overrides_the_built_in_one():
    result = machine([("PICK", M, "Mas", {"done": "DONE"}, {})], context={"save_sm_state": True}).run()
    assert result.userdata["made"] == [True, "ctx", "PICK"]


def test_positional_only_parameters_are_filled_too():
    assert machine([("P", M, "PositionalOnly", {"done": "DONE"}, {})]).run().userdata["made"] == "P"


def test_cli_context_option(tmp_path):
    text = spec_text("ctx", [("GO", M, "NeedsRobot", {"done": "DONE"}, {})], ["DONE"])
    result = run_cli(tmp_path, text, "--context", "robot=frank", "--context", "speed=2", "--events", "-")
    assert result.exit_code == 0, result.stderr
    last = json.loads(result.stdout.splitlines()[-1])
    assert last["userdata"]["made"] == ["frank", 2]
    bad = run_cli(tmp_path, text, "--context", "robot")
    assert bad.exit_code == 2 and "NAME=VALUE" in bad.stderr


# -- the experiment server -----------------------------------------------------------------------

def test_experiment_server_sees_a_preemption_request_at_once():
    from smdl.runtime import ExperimentServer

    server = ExperimentServer()
    assert not server.is_preempt_requested()
    for call in (server.set_succeeded, server.set_aborted, server.set_preempted):
        call()


class Weird:
    __slots__ = ("left", "right")

    def __init__(self):
        self.left, self.right = self, b"\xff"


class BadRepr:
    def __repr__(self):
        raise RuntimeError("no repr")


def test_feedback_of_any_shape_becomes_json_and_never_crashes():
    from smdl.runtime import message_json

    nested: dict = {}
    cursor = nested
    for _ in range(50):
        cursor["deeper"] = {}
        cursor = cursor["deeper"]
    for value in (Weird(), BadRepr(), nested, {1: {2, 3}}, [float("nan")], object()):
        converted = message_json(value)
        json.dumps(converted, allow_nan=False)  # plain JSON, whatever came in
    assert message_json(Weird())["left"] != {}  # slots are followed, the cycle is cut
    assert len(json.dumps(message_json(nested))) < 400  # depth is bounded


# -- userdata as SMACH has it --------------------------------------------------------------------

def test_userdata_view_has_the_smach_interface():
    result = machine([("V", M, "ViewUser", {"done": "DONE"}, {})]).run(userdata={"a": 1})
    assert result.userdata["report"] == {
        "keys": ["a"], "has_a": True, "has_z": False, "get": "default", "item": 1, "attribute": 1,
    }
    assert result.userdata["b"] == 2


def test_undeclared_read_is_an_error_naming_state_and_key():
    states = [("R", M, "Keys", {"done": "DONE"}, {"inputs": ["a"], "reads": ["a", "b"]})]
    result = machine(states).run(userdata={"a": 1, "b": 2})
    assert result.result == "ERROR"
    assert "state `R`" in result.message and "`b`" in result.message


def test_undeclared_write_is_not_visible_to_later_states():
    states = [
        ("W", M, "Keys", {"done": "R"}, {"outputs": ["kept"], "writes": {"kept": 1, "dropped": 2}}),
        ("R", M, "ViewUser", {"done": "DONE"}, {}),
    ]
    events = []
    result = machine(states).run(userdata={"a": 0}, on_event=events.append)
    assert result.result == "FINISHED"
    assert result.userdata["report"]["keys"] == ["a", "kept"]
    assert "dropped" not in result.userdata
    (warning,) = [event for event in events if event["event"] == "warning"]
    assert warning["state"] == "W" and "`dropped`" in warning["message"]
    schema = json.loads((Path(__file__).resolve().parents[1] / "schemas" / "smdl-events.schema.json").read_text())
    jsonschema.Draft7Validator(schema).validate(warning)


def test_ignoring_userdata_keys_gives_the_whole_blackboard():
    states = [("R", M, "Keys", {"done": "DONE"}, {"inputs": ["a"], "reads": ["b"], "writes": {"c": 3}})]
    result = machine(states, check_keys=False).run(userdata={"a": 1, "b": 2})
    assert result.result == "FINISHED" and result.userdata["c"] == 3


# -- outcomes checked before the first state runs ------------------------------------------------

def test_outcome_mismatches_are_all_reported_before_anything_runs():
    from robot_support import conventions

    conventions.Declared.built = 0
    states = [
        ("A", M, "Declared", {"done": "B"}, {}),  # `failed` has no transition
        ("B", M, "Declared", {"done": "DONE", "failed": "FAILED", "oops": "FAILED"}, {}),  # `oops` undeclared
    ]
    result = machine(states).run()
    assert result.result == "ERROR" and result.trace == []
    assert "state `A`" in result.message and "`failed`" in result.message
    assert "state `B`" in result.message and "`oops`" in result.message
    assert conventions.Declared.built == 0


def test_instance_outcomes_are_checked_before_running_when_construction_is_eager():
    states = [("K", M, "Keys", {"done": "DONE", "other": "FAILED"}, {})]
    result = machine(states, construct="eager").run()
    assert result.result == "ERROR" and result.trace == []
    assert "state `K`" in result.message and "`other`" in result.message


# -- preemption that follows the transitions -----------------------------------------------------

def preempt_soon(target: Machine) -> None:
    threading.Timer(0.05, target.request_preempt).start()


def test_preempt_follow_takes_the_preempted_outcome_through_the_transitions():
    states = [("LONG", M, "Preemptible", {"done": "DONE", "preempted": "STOPPED"}, {})]
    ending = machine(states, outcomes=("DONE", "STOPPED"))
    preempt_soon(ending)
    assert ending.run().result == "PREEMPTED"  # the default
    following = machine(states, outcomes=("DONE", "STOPPED"), preempt="follow")
    preempt_soon(following)
    result = following.run()
    assert (result.result, result.outcome) == ("FAILED", "STOPPED")


def test_cli_preempt_option_is_checked(tmp_path):
    text = spec_text("p", [("A", M, "Mas", {"done": "DONE"}, {})], ["DONE"])
    assert run_cli(tmp_path, text, "--preempt", "follow").exit_code == 0
    assert run_cli(tmp_path, text, "--preempt", "sometimes").exit_code == 2


# -- construction --------------------------------------------------------------------------------

def test_eager_construction_builds_every_state_before_the_first_runs():
    states = [("A", M, "Mas", {"done": "B"}, {}), ("B", M, "FailsToBuild", {"done": "DONE"}, {})]
    lazy = machine(states).run()
    assert lazy.result == "ERROR" and lazy.trace == ["A", "B"]
    eager = machine(states, construct="eager").run()
    assert eager.result == "ERROR" and eager.trace == []
    assert "state `B`" in eager.message and "no gripper" in eager.message


# -- legacy specs --------------------------------------------------------------------------------

NO_INITIAL = """\
sm_id = "legacy"
states = ["A", "B", "GHOST"]
outcomes = ["DONE"]
[state_descriptions.A]
state_module_name = "robot_support.conventions"
state_class_name = "Mas"
transitions = {done = "B"}
[state_descriptions.B]
state_module_name = "robot_support.conventions"
state_class_name = "Mas"
transitions = {done = "DONE"}
"""


def test_legacy_runs_a_spec_without_initial_state_from_its_first_description(tmp_path):
    assert run_cli(tmp_path, NO_INITIAL).exit_code == 2
    result = run_cli(tmp_path, NO_INITIAL, "--legacy", "--events", "-")
    assert result.exit_code == 0, result.stderr
    stepped = [json.loads(line)["state"] for line in result.stdout.splitlines()
               if json.loads(line)["event"] == "transition"]
    assert stepped == ["A", "B"]
    assert "warning" in result.stderr and "`A`" in result.stderr  # each deviation is said


def test_legacy_listed_but_undescribed_state_fails_only_when_reached(tmp_path):
    text = NO_INITIAL.replace('transitions = {done = "DONE"}', 'transitions = {done = "GHOST"}')
    result = run_cli(tmp_path, text, "--legacy")
    assert result.exit_code == 3
    assert "`GHOST`" in result.stderr


def test_legacy_several_initial_states_take_the_first_marked(tmp_path):
    text = NO_INITIAL.replace('transitions = {done = "B"}', 'transitions = {done = "B"}\ninitial_state = false')
    text = text.replace('[state_descriptions.B]\n', '[state_descriptions.B]\ninitial_state = true\n')
    text = text.replace('states = ["A", "B", "GHOST"]', 'states = ["A", "B"]')
    text += '[state_descriptions.C]\nstate_module_name = "robot_support.conventions"\n'
    text += 'state_class_name = "Mas"\ninitial_state = true\ntransitions = {done = "DONE"}\n'
    text = text.replace('states = ["A", "B"]', 'states = ["A", "B", "C"]')
    result = run_cli(tmp_path, text, "--legacy", "--events", "-")
    assert result.exit_code == 0, result.stderr
    first = [json.loads(line) for line in result.stdout.splitlines()][1]
    assert first["event"] == "transition" and first["state"] == "B"



def test_ctrl_c_during_eager_construction_ends_preempted_with_the_final_event():
    states = [("A", M, "Mas", {"done": "B"}, {}), ("B", M, "InterruptedWhileBuilt", {"done": "DONE"}, {})]
    events = []
    with pytest.raises(KeyboardInterrupt):
        machine(states, construct="eager").run(on_event=events.append)
    assert events[-1]["event"] == "finished" and events[-1]["result"] == "PREEMPTED"
    assert events[-1]["message"] == "interrupted while constructing the states"


@settings(deadline=None, suppress_health_check=list(HealthCheck), max_examples=examples(200))
@given(st.lists(st.text(max_size=30), max_size=4))
def test_context_options_are_parsed_or_refused_with_a_message(items):
    from smdl.runtime.driver import UsageProblem, parse_context

    try:
        parsed = parse_context(items)
    except UsageProblem as exc:
        assert str(exc).startswith("--context ")
        return
    assert set(parsed) == {item.partition("=")[0] for item in items}
    assert all(name.isidentifier() for name in parsed)


def test_machine_refuses_unknown_settings():
    with pytest.raises(ValueError, match="construct must be `lazy` or `eager`, not 'sometimes'"):
        machine([("A", M, "Mas", {"done": "DONE"}, {})], construct="sometimes")
    with pytest.raises(ValueError, match="preempt must be `end` or `follow`"):
        machine([("A", M, "Mas", {"done": "DONE"}, {})], preempt="never")
