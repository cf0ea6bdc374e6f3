"""Every legacy YAML spec of the corpus loads, and smdl reports exactly its known defects.

The defects are those the corpus README lists (TIMEOUT never reached, endless demos,
store_groceries_sm_lab's undescribed state, take_out_garbage's undeclared outcome and
unlisted states), plus what those same mistakes imply in take_out_garbage (a target and
a listed state misnamed, an empty placeholder argument the old loader would have passed
as a `None` keyword), and the loader tests' own deliberate defects.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from smdl.validate.parent import validate_file

CORPUS = Path(__file__).parents[1].parent / "shared" / "corpus"
DOMESTIC = "mas_domestic_robotics/mdr_planning/mdr_scenarios/"
TASKS = DOMESTIC + "mdr_robocup_tasks/"
LOADER = "mas_execution_manager/test/config/"

pytestmark = pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared corpus (../shared/corpus) is not present")

TIMEOUT = [("SM107", 6, 18)]
# `FAILED` is targeted by ten transitions but not declared: one cause, one SM101 (at the first; the message lists them)
GARBAGE_FAILED = [("SM101", 44, 24)]

EXPECTED = {
    DOMESTIC + "mdr_demos/mdr_demo_context_aware_hand_over/config/context_aware_hand_over_sm.yaml": [],
    DOMESTIC + "mdr_demos/mdr_demo_context_aware_receive_object/config/context_aware_receive_object_sm.yaml": [],
    DOMESTIC + "mdr_demos/mdr_demo_describe_people/config/describe_people_sm.yaml": [("SM111", 6, 11)],  # outcomes: []
    DOMESTIC + "mdr_demos/mdr_demo_lab_manager/config/lab_manager_sm.yaml": [],
    DOMESTIC + "mdr_demos/mdr_demo_patrol/config/patrol_sm.yaml": [],
    DOMESTIC + "mdr_demos/mdr_demo_simple_pick_and_place/config/pick_and_place_sm.yaml": [],
    DOMESTIC + "mdr_demos/mdr_demo_throw_table_objects/config/throw_table_objects_sm.yaml": [],
    TASKS + "mdr_find_my_mates/config/find_my_mates_sm.yaml": [],
    TASKS + "mdr_receive_and_transport_drink/config/receive_and_transport_drink_sm.yaml": [],
    TASKS + "mdr_robot_inspection/config/scenario_config.yaml": TIMEOUT,
    TASKS + "mdr_robot_inspection/config/scenario_config_lab.yaml": TIMEOUT,
    TASKS + "mdr_serve_drinks/config/serve_drinks_sm.yaml": [],
    TASKS + "mdr_speech_person_recognition/config/speech_person_recognition_sm.yaml": [("SM107", 6, 12), ("SM107", 6, 26)],
    TASKS + "mdr_store_groceries/config/store_groceries_plan_sm.yaml": TIMEOUT,
    TASKS + "mdr_store_groceries/config/store_groceries_sm.yaml": TIMEOUT,
    TASKS + "mdr_store_groceries/config/store_groceries_sm_lab.yaml": [("SM104", 5, 211), *TIMEOUT],  # EXIT undescribed
    TASKS + "mdr_take_out_garbage/config/take_out_garbage_sm.yaml": sorted(
        [
            # PICK_OBJECT listed; the description calls it PICK_GARBAGE_BAG: one finding, the two paired
            # by the word they share (it stands for PICK_GARBAGE_BAG's SM105)
            ("SM104", 5, 91),
            *GARBAGE_FAILED,  # `FAILED` is targeted but not declared
            ("SM105", 152, 15),  # FIND_COLLECTION_ZONE, PERCEIVE_COLLECTION_ZONE: not listed
            ("SM105", 173, 15),
            ("SM101", 158, 24),  # PERCEIVE_TABLE (two transitions): neither listed nor described
            ("SM004", 227, 22),  # `- argument: {name: null, value: null}`
        ],
        key=lambda f: (f[1], f[2], f[0]),
    ),
    TASKS + "mdr_where_is_this/config/where_is_this_sm.yaml": [("SM107", 6, 12)],
    TASKS + "mdr_where_is_this/config/where_is_this_sm_lab.yaml": [("SM107", 6, 12)],
    TASKS + "mdr_wrs_tidy_up/config/tidy_up_sm.yaml": [("SM107", 6, 18), ("SM107", 6, 27)],
    DOMESTIC + "mdr_utility_tasks/mdr_util_register_person/config/register_person_sm.yaml": [],
    LOADER + "valid_config.yaml": [],
    LOADER + "config_with_invalid_transition.yaml": [("SM101", 15, 24)],  # UNDECLARED_STATE
    LOADER + "config_with_undeclared_state.yaml": [("SM105", 48, 15)],  # GRASP_OBJECT described, not listed
    LOADER + "child_config_with_removed_state.yaml": [("SM115", 28, 9)],  # `remove` needs --parent
}


def corpus_files():
    folders = ("mas_domestic_robotics", "mas_execution_manager")
    return sorted(str(p.relative_to(CORPUS)) for f in folders for p in (CORPUS / f).rglob("*.y*ml"))


def test_every_corpus_yaml_file_is_expected():
    assert corpus_files() == sorted(EXPECTED)


@pytest.mark.parametrize("relative", sorted(EXPECTED))
def test_corpus_findings(relative):
    result = validate_file(str(CORPUS / relative))
    assert result.spec is not None
    assert [(d.code, d.line, d.column) for d in result.diagnostics] == EXPECTED[relative]


def test_child_resolves_under_parent_to_the_machine_the_loader_test_expects():
    result = validate_file(str(CORPUS / LOADER / "child_config_with_removed_state.yaml"), parent=str(CORPUS / LOADER / "valid_config.yaml"))
    assert result.diagnostics == []
    spec = result.spec
    # mas_execution_manager's test_child_config_state_removal: len(states) == len(state_params)
    assert spec.states == ("GO_TO_TABLE", "GRASP_OBJECT")
    assert list(spec.descriptions) == ["GO_TO_TABLE", "GRASP_OBJECT"]
    assert spec.initial_state == "GO_TO_TABLE"
    assert spec.outcomes == ("DONE", "FAILED")
    assert spec.descriptions["GO_TO_TABLE"].transitions == {
        "succeeded": "GRASP_OBJECT",
        "failed": "GO_TO_TABLE",
        "failed_after_retrying": "FAILED",
    }
    grasp = spec.descriptions["GRASP_OBJECT"]
    assert (grasp.module, grasp.class_name) == ("mdr_manipulation_states.states", "Pick")
    assert grasp.arguments == {"object": "bottle_n", "number_of_retries": 3}


def test_removal_without_redefinition_is_sm117(tmp_path):
    child = (CORPUS / LOADER / "child_config_with_removed_state.yaml").read_text()
    child = child.replace("name: succeeded\n                state: GRASP_OBJECT", "name: succeeded\n                state: FIND_OBJECT", 1)
    path = tmp_path / "child.yaml"
    path.write_text(child)
    result = validate_file(str(path), parent=str(CORPUS / LOADER / "valid_config.yaml"))
    assert [(d.code, d.line, d.column) for d in result.diagnostics] == [("SM117", 12, 24)]
    assert "FIND_OBJECT" in result.diagnostics[0].message
