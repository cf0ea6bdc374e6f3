"""The ROS stubs and the fake robot, proved on the real classes of ../shared/corpus/code.

Each ROPOD command is built and executed directly, as the original executor did
(``Cls(name, experiment_server, **arguments)``), against a hand-made experiment server;
the real ``smach.StateMachine`` runs real ROPOD and mas states on the stubs.
"""

from __future__ import annotations

import sys
import time
from importlib import import_module

import pytest
from robot_support.fixtures import ros_session

COMMANDS = "ropod_experiment_executor.commands"


@pytest.fixture
def ros():
    """A fresh fake world with a fast clock; the stubs and the real code importable."""
    with ros_session() as world:
        yield world


class HandServer:
    """The experiment server of the original executor, as far as the commands use it."""

    def __init__(self) -> None:
        self.preempt = False
        self.feedback: list[tuple[str, str]] = []

    def is_preempt_requested(self) -> bool:
        return self.preempt

    def publish_feedback(self, message) -> None:
        # the commands reuse one message object: keep what it said at the time
        self.feedback.append((message.command_name, message.state))


def command(module: str, class_name: str):
    return getattr(import_module(f"{COMMANDS}.{module}"), class_name)


def states(server: HandServer) -> list[str]:
    """The distinct feedback states in order (ONGOING repeats while waiting)."""
    seen: list[str] = []
    for _, state in server.feedback:
        if not seen or seen[-1] != state:
            seen.append(state)
    return seen


def test_dock_reaches_done_and_sends_the_goal_its_arguments_say(ros):
    server = HandServer()
    dock = command("dock", "Dock")("DOCK", server, area_id="2", sub_area_id="56", load_id="cart007",
                                   dock_action_server_name="/collect_cart", timeout_s=120.0)
    assert dock.execute(None) == "done"
    (name, action_type, goal), = ros.robot.goals
    assert (name, action_type) == ("/collect_cart", "ropod_ros_msgs/DockAction")
    assert (goal.action.type, goal.load_id, goal.action.areas[0].id) == ("DOCK", "cart007", "2")
    assert goal.action.areas[0].sub_areas[0].id == "56"
    assert states(server) == ["ONGOING", "FINISHED"]
    assert {sender for sender, _ in server.feedback} == {"DOCK"}
    assert ros.bus.subscribers["/collect_cart/feedback"] == []  # cleanup unregistered it


def test_undock_reaches_done(ros):
    server = HandServer()
    undock = command("undock", "UnDock")("UNDOCK", server, timeout_s=30.0)
    assert undock.execute(None) == "done"
    assert ros.robot.goals[0][2].action.type == "UNDOCK"
    assert states(server) == ["ONGOING", "FINISHED"]


def test_dock_fails_when_the_robot_cannot_dock():
    with ros_session(fail=["DOCK"]) as world:
        server = HandServer()
        dock = command("dock", "Dock")("DOCK", server, timeout_s=5.0)
        assert dock.execute(None) == "failed"
        assert states(server) == ["ONGOING", "FAILED"]
        assert any("Docking did not finish in time" in text for level, text in world.log if level == "ERROR")


def test_dock_stops_waiting_when_the_experiment_is_preempted():
    with ros_session(silent=["/collect_cart"]) as world:
        server = HandServer()
        dock = command("dock", "Dock")("DOCK", server, timeout_s=240.0)
        started = world.clock.now()
        server.preempt = True
        assert dock.execute(None) == "done"  # ROPOD's Dock reports `done` after a preemption
        assert world.clock.now() - started < 1.0
        world.clock.sleep(0.1)
        assert dock.action_server.get_state() == 2  # PREEMPTED: cancel_all_goals reached the robot
        assert "FAILED" in states(server)


def test_base_motion_publishes_velocities_for_its_duration_on_the_fast_clock(ros):
    server = HandServer()
    started_fake, started_real = ros.clock.now(), time.perf_counter()
    motion = command("base_motion", "BaseMotion")("GO_FORWARD", server, vel_x=0.2, duration=3.0,
                                                  vel_topic="/ropod/cmd_vel")
    assert motion.execute(None) == "done"
    twists = ros.bus.messages("/ropod/cmd_vel")
    assert len(twists) >= 50
    assert twists[0].linear.x == 0.2 and twists[-1].linear.x == 0.0
    assert ros.clock.now() - started_fake >= 3.0
    assert time.perf_counter() - started_real < 3.0  # the fake clock, not a real 3 s wait
    assert states(server) == ["ONGOING", "FINISHED"]


def areas(*names: str) -> list[dict[str, str]]:
    return [
        {"area_id": str(number), "area_name": name, "area_type": "corridor",
         "subarea_id": str(100 + number), "subarea_name": f"{name}_LA1"}
        for number, name in enumerate(names, 1)
    ]


def test_go_to_visits_every_area_in_userdata(ros):
    import smach

    userdata = smach.UserData()
    userdata.areas = areas("C9", "C8", "C6")
    userdata.area_floor = 0
    server = HandServer()
    go_to = command("goto", "GoTo")("GO_TO", server, timeout_s=60.0)
    assert go_to.execute(userdata) == "done"
    goal = ros.robot.goals[0][2]
    assert [area.name for area in goal.action.areas] == [b"C9", b"C8", b"C6"]  # the command encodes them
    assert go_to.area_list == [b"C9", b"C8", b"C6"]


def test_go_to_without_areas_is_done_at_once(ros):
    import smach

    go_to = command("goto", "GoTo")("GO_TO", HandServer())
    assert go_to.execute(smach.UserData()) == "done"
    assert ros.robot_for().goals == []


def test_go_to_fails_when_the_destination_is_not_reached():
    with ros_session(fail=["GOTO"]):
        import smach

        userdata = smach.UserData()
        userdata.areas, userdata.area_floor = areas("C9"), 0
        go_to = command("goto", "GoTo")("GO_TO", HandServer(), timeout_s=10.0)
        assert go_to.execute(userdata) == "failed"


def test_elevator_commands_reach_done(ros):
    server = HandServer()
    arguments = {"elevator_action_server_name": "/ropod/take_elevator",
                 "elevator_progress_topic": "/ropod/take_elevator/feedback"}
    enter = command("enter_elevator", "EnterElevator")("ENTER", server, elevator_id=121, **arguments)
    ride = command("ride_elevator", "RideElevator")("RIDE", server, destination_floor=2, **arguments)
    leave = command("exit_elevator", "ExitElevator")("EXIT", server, outside_area_id=158, **arguments)
    assert [enter.execute(None), ride.execute(None), leave.execute(None)] == ["done", "done", "done"]
    kinds = [goal.action.type for _, _, goal in ros.robot.goals]
    assert kinds == ["WAIT_FOR_ELEVATOR", "ENTER_ELEVATOR", "RIDE_ELEVATOR", "EXIT_ELEVATOR"]
    assert ros.robot.goals[0][2].action.elevator.elevator_id == 121
    assert ros.robot.goals[2][2].action.goal_floor == 2


def test_exit_elevator_with_its_own_default_topic_never_hears_the_robot():
    # ExitElevator listens on /task_progress/elevator unless told otherwise; an action
    # server publishes on <server>/feedback, so the command times out (a real mismatch)
    with ros_session():
        leave = command("exit_elevator", "ExitElevator")("EXIT", HandServer(), timeout_s=2.0)
        assert leave.execute(None) == "failed"


def test_elevator_failure_is_reported_by_its_status_code():
    with ros_session(fail=["WAIT_FOR_ELEVATOR"]) as world:
        enter = command("enter_elevator", "EnterElevator")("ENTER", HandServer(), timeout_s=60.0)
        started = world.clock.now()
        assert enter.execute(None) == "failed"
        # the command notes the failure code but keeps waiting until its timeout (the real code's way)
        assert enter.action_failed and world.clock.now() - started >= 60.0


def test_get_path_plan_from_its_arguments_and_from_the_planner(ros):
    import smach

    userdata = smach.UserData()
    listed = command("get_path_plan", "GetPathPlan")("PLAN", HandServer(), use_planner=False,
                                                     areas=areas("C9"), area_floor=3)
    assert listed.execute(userdata) == "done"
    assert (userdata.areas, userdata.area_floor) == (areas("C9"), 3)

    source = {"floor": 0, "area_name": "C9", "subarea_name": "C9_LA1"}
    destination = {"floor": 0, "area_name": "C2", "subarea_name": "C2_LA2"}
    planned = command("get_path_plan", "GetPathPlan")("PLAN", HandServer(), source=source, destination=destination)
    assert planned.execute(userdata) == "done"
    assert [area["area_name"] for area in userdata.areas] == ["C9", "C2"]
    assert userdata.areas[1]["subarea_name"] == "C2_LA2"


def test_smach_runs_a_ropod_machine_with_userdata_passed_between_real_states(ros):
    import smach

    server = HandServer()
    machine = smach.StateMachine(outcomes=["DONE", "FAILED"])
    with machine:
        smach.StateMachine.add("PLAN", command("get_path_plan", "GetPathPlan")(
            "PLAN", server, use_planner=False, areas=areas("C9", "C8"), area_floor=0),
            transitions={"done": "GO_TO", "failed": "FAILED"})
        smach.StateMachine.add("GO_TO", command("goto", "GoTo")("GO_TO", server),
                               transitions={"done": "DONE", "failed": "FAILED"})
    assert machine.execute() == "DONE"
    assert [area.name for area in ros.robot.goals[0][2].action.areas] == [b"C9", b"C8"]


def test_smach_runs_the_mas_pick_and_place_behaviours(ros):
    pytest.importorskip("numpy", reason="the mas picking behaviour imports numpy")
    import smach

    def behaviour(module: str, class_name: str, **arguments):
        return getattr(import_module(module), class_name)(save_sm_state=False, **arguments)

    retry = {"number_of_retries": 1}
    machine = smach.StateMachine(outcomes=["DONE", "FAILED"])
    with machine:
        smach.StateMachine.add("GO", behaviour("mdr_navigation_behaviours.move_base", "MoveBase",
                                               destination_locations=["table"], **retry),
                               transitions={"succeeded": "PERCEIVE", "failed": "GO", "failed_after_retrying": "FAILED"})
        smach.StateMachine.add("PERCEIVE", behaviour("mdr_perception_behaviours.perceive_planes", "PerceivePlanes",
                                                     plane_prefix="table", **retry),
                               transitions={"succeeded": "PICK", "failed": "PERCEIVE",
                                            "failed_after_retrying": "FAILED"})
        smach.StateMachine.add("PICK", behaviour("mdr_manipulation_behaviours.pick_closest_from_surface",
                                                 "PickClosestFromSurface", picking_surface_prefix="table", **retry),
                               transitions={"succeeded": "PLACE", "failed": "PICK", "failed_after_retrying": "FAILED",
                                            "find_objects_before_picking": "PERCEIVE"})
        smach.StateMachine.add("PLACE", behaviour("mdr_manipulation_behaviours.place", "Place",
                                                  placing_surface_prefix="shelf", **retry),
                               transitions={"succeeded": "DONE", "failed": "PLACE", "failed_after_retrying": "FAILED"})
    assert machine.execute() == "DONE"
    model = ros.robot.model
    assert (model.robot_location, model.surfaces["table"], model.surfaces["shelf"]) == ("table", ["mug"], ["cup"])
    assert machine.userdata.grasped_object == "cup"  # the closest object, written through SMACH's remapper
    assert [message.name for message in ros.robot.dispatched] == ["move_base", "perceive_plane", "pickup", "place"]


def test_smach_refuses_an_undeclared_userdata_read_by_a_real_state(ros):
    import smach

    # GoTo declares `areas` and `area_floor` as input; a state reading an undeclared key fails in SMACH
    class ReadsOther(smach.State):
        def __init__(self):
            smach.State.__init__(self, outcomes=["done"], input_keys=["areas"])

        def execute(self, userdata):
            return "done" if userdata.area_floor is not None else "done"

    machine = smach.StateMachine(outcomes=["DONE"])
    machine.userdata.area_floor = 0
    with machine:
        smach.StateMachine.add("READ", ReadsOther(), transitions={"done": "DONE"})
    with pytest.raises(smach.InvalidUserCodeError, match="area_floor"):
        machine.execute()


def test_a_session_leaves_nothing_behind():
    real_time = time.time
    with ros_session() as world:
        import rospy  # noqa: F401
        import smach  # noqa: F401

        command("dock", "Dock")
        assert time.time == world.clock.now
    assert time.time is real_time
    assert not any(name in sys.modules for name in ("rospy", "smach", "fakeros", "ropod_ros_msgs.msg", COMMANDS))


def test_real_clock_sleeps_really():
    with ros_session(clock="real") as world:
        import rospy

        assert time.time != world.clock.now
        started = time.perf_counter()
        rospy.sleep(0.05)
        assert time.perf_counter() - started >= 0.05
        assert abs(rospy.Time.now().to_sec() - time.time()) < 0.5


def test_messages_refuse_unknown_fields_and_compare_by_value(ros):
    from ropod_ros_msgs.msg import Area, Status, SubArea

    with pytest.raises(AttributeError):
        Area().colour = "red"
    with pytest.raises(AttributeError):
        Area(colour="red")
    first, second = Area(id="1"), Area(id="1")
    first.sub_areas.append(SubArea(id="s"))
    assert Area().sub_areas == [] and first != second
    second.sub_areas.append(SubArea(id="s"))
    assert first == second
    assert Status.GOAL_REACHED != Status.DOCKING_SEQUENCE_SUCCEEDED


def test_times_and_durations(ros):
    import rospy

    stamp = rospy.Time(5, 500_000_000)
    assert stamp.to_sec() == 5.5
    assert (stamp + rospy.Duration(1.5)).to_sec() == 7.0
    assert (rospy.Time(7) - stamp).to_sec() == 1.5
    assert rospy.Duration.from_sec(0.25).to_sec() == 0.25
    before = rospy.Time.now()
    rospy.sleep(rospy.Duration(2))
    assert (rospy.Time.now() - before).to_sec() == pytest.approx(2.0)


def test_topics_deliver_on_the_next_sleep_and_latched_messages_reach_late_subscribers(ros):
    import rospy
    from std_msgs.msg import String

    heard: list[str] = []
    rospy.Subscriber("/say", String, lambda message: heard.append(message.data))
    rospy.Publisher("/say", String, latch=True).publish(String(data="hello"))
    assert heard == []  # asynchronous, as in ROS
    rospy.sleep(0.01)
    assert heard == ["hello"]
    late: list[tuple[str, str]] = []
    rospy.Subscriber("/say", String, lambda message, tag: late.append((tag, message.data)), callback_args="late")
    rospy.sleep(0.01)
    assert late == [("late", "hello")]
    assert rospy.get_param("/missing", 7) == 7
    with pytest.raises(KeyError):
        rospy.get_param("/missing")
