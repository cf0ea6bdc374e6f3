"""Source checks on the real ROPOD specs against the real ROPOD command classes.

The expected findings below were worked out by reading the classes in
``../shared/corpus/code/ropod_experiment_executor/ros/src/ropod_experiment_executor/commands/``:
- `GoTo` reads `goto_action_server_name`, `go_to_progress_topic`, `timeout_s`: the global
  `goto_progress_topic` is read by no class, and agaplesion's `go_to_action_topic` never
  reaches it (goals go to the default `/ropod/goto`);
- `Dock` reads `dock_action_server_name`: `dock_action_topic` is ignored;
- `UnDock` reads `undock_action_server_name` / `undock_progress_topic`: the specs pass the
  `dock_...` keys, so undocking always uses the defaults;
- `GetPathPlan` reads `path_plan_action_topic`, not `plan_path_action_topic`.
Every class declares `done` and `failed`, as every spec's transitions do: no outcome finding.
"""

from __future__ import annotations

import pytest
from conftest import CORPUS

from smdl.lint import Options, collect
from smdl.source import Project
from smdl.source.check import add_findings
from smdl.validate.pipeline import validate_path

CODE = CORPUS / "code"
SPECS = CORPUS / "ropod_experiment_executor" / "config" / "experiment_definitions"

GLOBAL = ("arguments", "goto_progress_topic")


def arg(state, key):
    return ("state_descriptions", state, "arguments", key)


UNDOCK = [arg("UNDOCK", "dock_action_server_name"), arg("UNDOCK", "dock_progress_topic")]
GO_TO = [arg("GO_TO", "go_to_action_topic")]

EXPECTED = {
    "agaplesion/area_navigation.toml": GO_TO,
    "agaplesion/area_navigation_corridor_end_to_elevator.toml": GO_TO,
    "agaplesion/area_navigation_pickup_to_elevator.toml": GO_TO,
    "agaplesion/dock.toml": [],
    "agaplesion/elevator_entering.toml": [],
    "agaplesion/elevator_exiting.toml": [],
    "agaplesion/elevator_navigation.toml": [],
    "agaplesion/nav_dock_ride.toml": [GLOBAL],
    "agaplesion/nav_dock_undock.toml": [*UNDOCK, GLOBAL],
    "agaplesion/path_planner_area_navigation.toml": [arg("GET_PATH_PLAN", "plan_path_action_topic"), *GO_TO],
    "area_navigation.toml": [GLOBAL],
    "area_navigation_c022_corridor.toml": [GLOBAL],
    "area_navigation_c022_to_elevator.toml": [GLOBAL],
    "area_navigation_elevator_to_c022.toml": [GLOBAL],
    "area_navigation_hochschulstrasse.toml": [GLOBAL],
    "dock.toml": [],
    "dock_and_enter_elevator.toml": [arg("DOCK", "dock_action_topic")],
    "elevator_entering.toml": [],
    "elevator_exiting.toml": [],
    "elevator_navigation.toml": [],
    "hbrs/area_navigation.toml.hbrs": [GLOBAL],
    "hbrs/dock.toml.hbrs": [],
    "hbrs/dock_and_enter_elevator.toml.c022": [],
    "hbrs/elevator_entering.toml.c022": [],
    "hbrs/elevator_entering.toml.hbrs-ground-floor": [],
    "hbrs/elevator_entering.toml.hbrs-second-floor": [],
    "hbrs/elevator_exiting.toml.c022": [],
    "hbrs/elevator_exiting.toml.hbrs-ground-floor": [],
    "hbrs/elevator_exiting.toml.hbrs-second-floor": [],
    "hbrs/elevator_navigation.toml.hbrs": [],
    "hbrs/hochschulstrasse_navigation.toml": [GLOBAL],
    "hbrs/nav_dock_enter.toml": [GLOBAL],
    "hbrs/nav_dock_ride.toml": [GLOBAL],
    "hbrs/nav_dock_undock.toml.c022": [*UNDOCK, GLOBAL],
    "hbrs/nav_dock_undock.toml.c069": [
        arg("DOCK", "dock_action_topic"),
        arg("UNDOCK", "dock_action_topic"),
        arg("UNDOCK", "dock_progress_topic"),
        GLOBAL,
    ],
    "hbrs/undock.toml.hbrs": UNDOCK,
    "in_place_rotation.toml": [],
    "linear_motion.toml": [],
    "nav_dock_enter.toml": [GLOBAL],
    "nav_dock_ride.toml": [GLOBAL],
    "nav_dock_ride_undock.toml": [*UNDOCK, GLOBAL],
    "nav_dock_undock.toml": [*UNDOCK, GLOBAL],
    "nav_dock_undock_hochschulstrasse.toml": [*UNDOCK, GLOBAL],
    "undock.toml": UNDOCK,
}


@pytest.fixture(scope="module")
def project():
    if not CODE.is_dir():
        pytest.skip("the shared corpus (../shared/corpus beside the project) is not present in this checkout")
    return Project([str(CODE)])


def source_findings(path, project):
    result = validate_path(str(path))
    before = set(result.diagnostics)
    add_findings(result, project)
    return [d for d in result.diagnostics if d not in before]


def test_the_list_covers_every_ropod_spec(corpus_dir):
    files = sorted(str(p.relative_to(SPECS)) for p in SPECS.rglob("*") if p.is_file())
    assert files == sorted(EXPECTED)
    assert len(files) == 44


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_ropod_spec_findings(name, project):
    found = source_findings(SPECS / name, project)
    assert sorted(d.key for d in found) == sorted(EXPECTED[name])
    assert {d.code for d in found} <= {"SM205"}  # no outcome finding: specs and classes agree on done/failed
    for d in found:
        assert d.line > 0 and d.severity == "warning"
        if d.key[0] == "state_descriptions":
            ((path, line, column, message),) = d.related
            assert path.endswith(".py") and line > 1 and column == 1 and message.startswith("class `")


def test_messages_name_the_key_that_was_meant(project):
    (dock,) = source_findings(SPECS / "dock_and_enter_elevator.toml", project)
    assert "`dock_action_server_name`" in dock.message and dock.related[0][0].endswith("commands/dock.py")
    go_to = source_findings(SPECS / "agaplesion" / "area_navigation.toml", project)[0]
    assert "`goto_action_server_name`" in go_to.message
    undock = source_findings(SPECS / "undock.toml", project)
    assert "did you mean one of the keys it reads: `undock_action_server_name`" in undock[0].message
    (global_,) = source_findings(SPECS / "area_navigation.toml", project)
    assert global_.message.startswith("Global argument `goto_progress_topic` is read by no state's class")


def test_each_module_is_parsed_once_per_run(corpus_dir, monkeypatch):
    import smdl.source.project as project_module

    project_module.Project.forget()  # an earlier run in this process may have left its parsed modules for reuse
    parsed = []
    real = project_module.read_module
    monkeypatch.setattr(project_module, "read_module", lambda file: parsed.append(file.path) or real(file))
    results, _, internal = collect(Options([str(SPECS)], source_roots=[str(CODE)]))
    assert not internal and len(results) == 44
    assert len(parsed) == len(set(parsed))
    assert any(p.endswith("command_base.py") for p in parsed)  # the base class is read too, once
    assert sum(1 for r in results for d in r.diagnostics if d.code == "SM205") == sum(len(v) for v in EXPECTED.values())


def test_mas_classes_pass_outcomes_through_scenario_state_base(project):
    from smdl.language.model import StateSpec
    from smdl.source import lookup

    state = StateSpec("PICK", "mdr_manipulation_behaviours.pick_closest_from_surface", "PickClosestFromSurface")
    facts = lookup(project, state).facts
    assert facts.outcomes == {"succeeded", "failed", "failed_after_retrying", "find_objects_before_picking"}
    assert {"timeout", "number_of_retries", "grasping_context", "save_sm_state"} <= facts.accepted
    assert facts.signature.required() == []
    broken = StateSpec("MOVE", "mdr_find_my_mates.scenario_states.move_to_person", "MoveToPerson")
    found = lookup(project, broken)
    assert found.status == "unparsed" and "tabs and spaces" in found.module.error


def test_cli_with_source_on_the_corpus(corpus_dir):
    from click.testing import CliRunner

    from smdl.cli import cli

    result = CliRunner().invoke(cli, ["validate", "--source", str(CODE), "--select", "SM2", str(SPECS / "undock.toml")])
    assert result.exit_code == 0, result.output
    assert result.output.count("SM205") == 2
    strict = CliRunner().invoke(cli, ["validate", "--strict", "--source", str(CODE), "--select", "SM2", str(SPECS / "undock.toml")])
    assert strict.exit_code == 1
