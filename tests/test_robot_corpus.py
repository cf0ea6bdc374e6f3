"""Every ROPOD spec of the corpus, run with the real commands on the fake robot.

The specs the original loaders accepted are run as ``smdl run --legacy`` would. What
each one reaches is written below; the three that end FAILED do so because of their own
arguments, which the fake robot takes at their word (an action server publishes its
progress on ``<server>/feedback``), and ``smdl validate --source`` reports the same keys.
"""

from __future__ import annotations

import pytest
from robot_support.fixtures import SPECS, require_corpus, ros_session

from smdl.runtime import Machine
from smdl.validate.legacy import legacy_spec
from smdl.validate.pipeline import validate_path

# spec -> (outcome, why) for every spec that does not reach DONE
NOT_DONE = {
    # the Dock listens on /task_progress/dock (`dock_progress_topic`) and sends its goal to the
    # default /collect_cart (it reads `dock_action_server_name`, the spec says `dock_action_topic`):
    # it never hears the robot and gives up after its timeout
    "dock_and_enter_elevator.toml": ("FAILED", ["DOCK"]),
    # GET_PATH_PLAN_TO_ELEVATOR lists `areas` but not `use_planner = false`: the class asks the
    # planner, with no `source` or `destination`, and fails
    "agaplesion/nav_dock_ride.toml": ("FAILED", ["DOCK", "GET_PATH_PLAN_TO_ELEVATOR"]),
    "agaplesion/nav_dock_undock.toml": ("FAILED", ["DOCK", "GET_PATH_PLAN_TO_UNDOCKING_STATION"]),
}
REFUSED = {"hbrs/nav_dock_undock.toml.c069": "SM101"}  # `UNDOCK.done = "GO_HOME"`: no such state


def ropod_specs() -> list[str]:
    if not SPECS.is_dir():
        return []
    return sorted(path.relative_to(SPECS).as_posix() for path in SPECS.rglob("*") if path.is_file())


@pytest.mark.parametrize("name", ropod_specs() or ["(corpus absent)"])
def test_ropod_spec_runs_on_the_fake_robot(name):
    require_corpus()
    spec, _, errors = legacy_spec(validate_path(str(SPECS / name)))
    if name in REFUSED:
        assert spec is None and REFUSED[name] in {d.code for d in errors}
        return
    assert spec is not None, [d.message for d in errors]
    with ros_session():
        result = Machine(spec).run()
    outcome, trace = NOT_DONE.get(name, ("DONE", None))
    assert (result.result, result.outcome) == ("FINISHED" if outcome == "DONE" else "FAILED", outcome), result.message
    if trace is not None:
        assert result.trace == trace


def test_the_corpus_has_the_specs_this_test_expects():
    require_corpus()
    names = set(ropod_specs())
    assert len(names) == 44
    assert set(NOT_DONE) | set(REFUSED) <= names
