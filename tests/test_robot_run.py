"""The real ROPOD specs and mas' real pick-and-place (its legacy YAML spec, its behaviours)
under ``smdl run``, on the ROS stubs.

The specs and classes are read from ../shared/corpus unchanged; the fake robot of
``robot_support/stubs`` answers their goals (see ``tests/test_robot_stubs.py``).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner
from robot_support.fixtures import MAS_SPECS, SPECS, require_corpus, robot_env, robot_paths, ros_session

from smdl.cli import cli


def path_options() -> list[str]:
    return [option for folder in robot_paths() for option in ("--path", folder)]


def run_in_process(spec: Path, folder: Path, *options: str, **session):
    """``smdl run`` through click, inside a fresh fake world; (result, events, world)."""
    require_corpus()
    events = folder / "events.jsonl"
    with ros_session(**session) as world:
        result = CliRunner().invoke(
            cli, ["run", str(spec), *path_options(), "--events", str(events), *options], catch_exceptions=False,
        )
    return result, [json.loads(line) for line in events.read_text(encoding="utf-8").splitlines()], world


def entered(events) -> list[str]:
    """The states that ran, in order (each step is one `transition` event)."""
    return [event["state"] for event in events if event["event"] == "transition"]


def finished(events) -> dict:
    (last,) = [event for event in events if event["event"] == "finished"]
    return last


def feedback_states(events, state: str) -> list[str]:
    seen: list[str] = []
    for event in events:
        if event["event"] == "feedback" and event["state"] == state:
            said = event["feedback"]["state"]
            if not seen or seen[-1] != said:
                seen.append(said)
    return seen


def check_events(events) -> None:
    """Every event validates against the shipped schema; seq counts 0, 1, 2, ..."""
    schema = json.loads((Path(__file__).resolve().parents[1] / "schemas" / "smdl-events.schema.json").read_text())
    validator = jsonschema.Draft7Validator(schema)
    assert [event["seq"] for event in events] == list(range(len(events)))
    for event in events:
        assert not list(validator.iter_errors(event)), event


def test_dock_reaches_done(tmp_path):
    result, events, world = run_in_process(SPECS / "dock.toml", tmp_path)
    check_events(events)
    assert result.exit_code == 0, result.stderr
    assert "dock: FINISHED with outcome `DONE`" in result.stderr
    assert entered(events) == ["DOCK"]
    assert feedback_states(events, "DOCK") == ["ONGOING", "FINISHED"]
    feedback = next(event for event in events if event["event"] == "feedback")
    assert feedback["type"] == "ropod_ros_msgs/ExecuteExperimentFeedback"
    assert set(feedback["feedback"]) == {"command_name", "state", "stamp"}
    assert set(feedback["feedback"]["stamp"]) == {"secs", "nsecs"}
    (server, _, goal), = world.robot.goals
    assert (server, goal.action.areas[0].name, goal.action.areas[0].sub_areas[0].id) == (
        "/collect_cart", "BRSU_C_L0_C11", "56")


def test_linear_motion_reaches_done(tmp_path):
    result, events, world = run_in_process(SPECS / "linear_motion.toml", tmp_path)
    assert result.exit_code == 0, result.stderr
    assert entered(events) == ["GO_FORWARD", "GO_RIGHT", "GO_BACKWARD", "GO_LEFT"]
    moving = [(t.linear.x, t.linear.y) for t in world.bus.messages("/ropod/cmd_vel") if t.linear.x or t.linear.y]
    assert sorted(set(moving)) == [(-0.2, 0.0), (0.0, -0.2), (0.0, 0.2), (0.2, 0.0)]


def test_elevator_navigation_reaches_done(tmp_path):
    result, events, world = run_in_process(SPECS / "elevator_navigation.toml", tmp_path)
    assert result.exit_code == 0, result.stderr
    assert entered(events) == ["ENTER_ELEVATOR", "RIDE_ELEVATOR", "EXIT_ELEVATOR"]
    kinds = [goal.action.type for _, _, goal in world.robot.goals]
    assert kinds == ["WAIT_FOR_ELEVATOR", "ENTER_ELEVATOR", "RIDE_ELEVATOR", "EXIT_ELEVATOR"]
    assert world.robot.goals[0][2].action.elevator.elevator_id == 121


def test_area_navigation_reaches_done_with_userdata_between_the_states(tmp_path):
    result, events, world = run_in_process(SPECS / "area_navigation.toml", tmp_path)
    check_events(events)
    assert result.exit_code == 0, result.stderr
    assert entered(events) == ["GET_PATH_PLAN", "GO_TO"]
    (server, _, goal), = world.robot.goals
    assert server == "/ropod/goto" and len(goal.action.areas) == 21
    assert goal.action.areas[0].sub_areas[0].name == b"BRSU_C_L0_C9_LA1"
    assert finished(events)["userdata"]["area_floor"] == 0


def test_a_failing_robot_ends_dock_with_failed(tmp_path):
    result, events, _ = run_in_process(SPECS / "dock.toml", tmp_path, "--set", "DOCK.timeout_s=5", fail=["DOCK"])
    assert result.exit_code == 1
    assert finished(events)["outcome"] == "FAILED"


def test_dock_as_a_subprocess_with_only_path_options(tmp_path):
    require_corpus()
    events = tmp_path / "events.jsonl"
    done = subprocess.run(
        [sys.executable, "-m", "smdl", "run", str(SPECS / "dock.toml"), *path_options(), "--events", str(events)],
        capture_output=True, text=True, env=robot_env(), timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert finished([json.loads(line) for line in events.read_text().splitlines()])["outcome"] == "DONE"


def test_ctrl_c_stops_a_ropod_dock_within_a_second(tmp_path):
    require_corpus()
    events = tmp_path / "events.jsonl"
    process = subprocess.Popen(
        [sys.executable, "-m", "smdl", "run", str(SPECS / "dock.toml"), *path_options(), "--events", str(events)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=robot_env(clock="real", silent=["/collect_cart"]),
    )
    try:
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:  # wait until Dock is in its waiting loop (it sends feedback)
            if events.exists() and '"event": "feedback"' in events.read_text(encoding="utf-8"):
                break
            time.sleep(0.02)
        else:
            pytest.fail("Dock never started waiting for the robot")
        asked = time.monotonic()
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=10)
        stopped = time.monotonic() - asked
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert stopped < 1.0  # behaviour bound: without the experiment server it took the 120 s timeout
    last = finished([json.loads(line) for line in events.read_text().splitlines()])
    assert last["result"] == "PREEMPTED" and last["state"] == "DOCK"


def test_request_preempt_reaches_a_dock_through_its_experiment_server():
    require_corpus()
    import smdl

    with ros_session(clock="real", silent=["/collect_cart"]):
        machine = smdl.load(SPECS / "dock.toml")
        timer = None

        def on_event(event):
            nonlocal timer
            if event["event"] == "feedback" and timer is None:
                timer = time.monotonic()
                machine.request_preempt()

        result = machine.run(on_event=on_event)
        assert result.result == "PREEMPTED"
        assert time.monotonic() - timer < 1.0


PICK_AND_PLACE = MAS_SPECS / "mdr_planning" / "mdr_scenarios" / "mdr_demos" / "mdr_demo_simple_pick_and_place" \
    / "config" / "pick_and_place_sm.yaml"


def test_mas_pick_and_place_with_the_real_behaviours(tmp_path):
    pytest.importorskip("numpy", reason="the mas picking behaviour imports numpy")
    result, events, world = run_in_process(PICK_AND_PLACE, tmp_path, fail=["place"])
    check_events(events)
    assert entered(events) == ["GO_TO_TABLE", "PERCEIVE_TABLE", "PICK_OBJECT"] + ["PLACE_OBJECT"] * 4
    assert finished(events)["outcome"] == "FAILED"
    assert finished(events)["userdata"]["grasped_object"] == "cup"
    assert world.robot.model.gripper == "cup"
    assert result.exit_code == 0  # FAILED is the machine's only outcome, so it counts as success


def test_mas_pick_and_place_cycles_until_preempted():
    pytest.importorskip("numpy", reason="the mas picking behaviour imports numpy")
    import smdl

    require_corpus()
    with ros_session() as world:
        machine = smdl.load(PICK_AND_PLACE)
        places = []

        def on_event(event):
            if event["event"] == "transition" and event["target"] == "PLACE_OBJECT":
                places.append(event)
                if len(places) == 2:
                    machine.request_preempt()

        result = machine.run(on_event=on_event)
        assert result.result == "PREEMPTED"
        assert result.trace == ["GO_TO_TABLE", "PERCEIVE_TABLE", "PICK_OBJECT", "PLACE_OBJECT",
                                "PERCEIVE_TABLE", "PICK_OBJECT", "PLACE_OBJECT"]
        # the cup (closest) was picked, put back, picked again; the preemption came before placing it again
        assert (world.robot.model.surfaces["table"], world.robot.model.gripper) == (["mug"], "cup")
        assert [message.name for message in world.robot.dispatched] == [
            "move_base", "perceive_plane", "pickup", "place", "perceive_plane", "pickup"]


def test_mas_behaviours_save_their_state_into_the_run_store(tmp_path):
    """The mas bridge: with --store the real behaviours get save_sm_state=True, and each
    save_current_state() writes a checkpoint and still writes the knowledge base's current_state."""
    pytest.importorskip("numpy", reason="the mas picking behaviour imports numpy")
    from smdl.store import open_store

    db = tmp_path / "runs.db"
    result, events, world = run_in_process(PICK_AND_PLACE, tmp_path, "--store", str(db), "--robot", "bot",
                                           fail=["place"])
    assert entered(events) == ["GO_TO_TABLE", "PERCEIVE_TABLE", "PICK_OBJECT"] + ["PLACE_OBJECT"] * 4
    saved = world.robot.model.instances["current_state"]
    assert (saved.state_machine, saved.state) == ("mdr_demo_simple_pick_and_place", "PLACE_OBJECT")
    with open_store(str(db)) as store:
        (row,) = store.runs()
        assert row.outcome == "FAILED" and store.checkpoint(row.run_id).paths == [["PLACE_OBJECT"]]
    assert result.exit_code == 0


def test_mas_behaviours_without_a_store_do_not_save_their_state(tmp_path):
    pytest.importorskip("numpy", reason="the mas picking behaviour imports numpy")
    result, events, world = run_in_process(PICK_AND_PLACE, tmp_path, fail=["place"])
    assert "current_state" not in world.robot.model.instances
    assert result.exit_code == 0
