"""Completion of `smdl lsp`, in-process (smdl.lsp.complete needs no pygls).

Each kind of place of the design's table: transition values, transition keys (from the
class's declared outcomes under `[tool.smdl] source`, else the keys other states map), the
entries of `states`, `machine` references, `{ param = }`, argument keys and class names; each
from the text as it is now (which need not parse) and the last document that parsed. A `‸`
in a case marks the cursor.
"""

from __future__ import annotations

import shutil

import pytest
from conftest import EXAMPLES, examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.lsp import complete, features

CURSOR = "\u2038"
FETCH = EXAMPLES / "source" / "fetch.toml"
COMPOSED = EXAMPLES / "composition"


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """examples/source as a project whose pyproject.toml names the source root."""
    folder = tmp_path_factory.mktemp("project")
    shutil.copy(FETCH, folder / "fetch.toml")
    shutil.copytree(EXAMPLES / "source" / "fetch_states", folder / "fetch_states")
    (folder / "pyproject.toml").write_text('[tool.smdl]\nsource = ["."]\n', encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def composed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("composed")
    for path in COMPOSED.glob("*.toml"):
        shutil.copy(path, folder / path.name)
    (folder / "lib").mkdir()
    (folder / "lib" / "carry.toml").write_text(
        'sm_id = "carry"\nstates = ["C"]\noutcomes = ["CARRIED"]\n[parameters]\nload = 1\nspeed = 2\n'
        '[state_descriptions.C]\nstate_module_name = "m"\nstate_class_name = "K"\ninitial_state = true\n'
        'transitions = { done = "CARRIED" }\n', encoding="utf-8")
    (folder / "lib" / "notes.toml").write_text('title = "not a spec"\n', encoding="utf-8")
    return folder


def ask(path, old, new, limit=None):
    """Complete at the cursor of ``new``, written over ``old`` in the file ``path``, the
    document being the file as it was (its last good parse)."""
    text = path.read_text(encoding="utf-8")
    assert old in text, old
    document = features.findings(str(path), text).document
    assert document is not None
    edited = text.replace(old, new, 1)
    index = edited.index(CURSOR)
    edited = edited.replace(CURSOR, "", 1)
    line = edited.count("\n", 0, index)
    column = index - (edited.rfind("\n", 0, index) + 1)
    return complete.complete(str(path), edited, line, column, document, None, limit)


def labels(answer):
    assert answer is not None
    return [item.label for item in answer[1]]


# --- transition values ------------------------------------------------------------------


def test_a_target_in_a_half_typed_inline_table_is_ranked_for_what_is_typed(project):
    answer = ask(project / "fetch.toml", '[state_descriptions.PLACE.transitions]\nsucceeded = "DONE"',
                 f'transitions = {{ succeeded = "D{CURSOR}')
    where, items, total = answer
    assert where.kind == complete.TARGET and where.typed == "D" and where.quoted
    assert [i.label for i in items][0] == "DONE" and total == 6
    assert {i.label for i in items} == {"GO_TO_TABLE", "PICK", "GO_TO_SHELF", "PLACE", "DONE", "FAILED"}


# --- transition keys --------------------------------------------------------------------


def test_a_transition_key_offers_the_class_outcomes_not_yet_mapped(project):
    answer = ask(project / "fetch.toml", 'succeeded = "GO_TO_SHELF"\nfailed = "PICK"\nfailed_after_retrying = "FAILED"',
                 f'failed = "PICK"\n{CURSOR}')
    where, items, _ = answer
    assert where.kind == complete.OUTCOME and where.state == ("state_descriptions", "PICK")
    assert [i.label for i in items] == ["failed_after_retrying", "succeeded"]  # the class's; `failed` is mapped
    assert items[0].text == "failed_after_retrying" and items[0].detail == "outcome of Pick"


def test_a_transition_key_is_ranked_for_what_is_typed_and_keys_below_the_cursor_count_as_mapped(project):
    old = 'succeeded = "GO_TO_SHELF"\nfailed = "PICK"\nfailed_after_retrying = "FAILED"'
    assert labels(ask(project / "fetch.toml", old, f'fa{CURSOR}\nfailed = "PICK"')) == ["failed_after_retrying", "succeeded"]
    assert labels(ask(project / "fetch.toml", old, f'su{CURSOR}\nsucceeded = "X"')) == ["failed", "failed_after_retrying"]


def test_an_inline_transition_key_in_a_half_typed_table(project):
    old = '[state_descriptions.GO_TO_TABLE.transitions]\narrived = "PICK"\nfailed = "FAILED"'
    assert labels(ask(project / "fetch.toml", old, f'transitions = {{ arrived = "PICK", {CURSOR}')) == ["failed"]
    assert labels(ask(project / "fetch.toml", old, f'transitions = {{ {CURSOR}, failed = "X" }}')) == ["arrived"]


def test_without_source_roots_a_key_offers_what_other_states_map_most_used_first():
    # examples/source/fetch.toml itself: no [tool.smdl] source above it
    answer = ask(FETCH, 'succeeded = "GO_TO_SHELF"\nfailed = "PICK"\nfailed_after_retrying = "FAILED"', f'{CURSOR}')
    assert labels(answer) == ["failed", "arrived", "succeeded"]
    assert answer[1][0].detail == "mapped by 3 other states"


def test_a_machine_state_key_offers_the_outcomes_of_its_machine(composed):
    old = 'transitions = { PICKED = "PLACE", NOTHING_TO_PICK = "DONE", FAILED = "FAILED" }'
    answer = ask(composed / "pick_and_place.toml", old, f'transitions = {{ PICKED = "PLACE", {CURSOR} }}')
    assert labels(answer) == ["NOTHING_TO_PICK", "FAILED"]  # pick.toml's, in its order


# --- states, machines, parameters, arguments, classes -----------------------------------


def test_a_states_entry_offers_the_described_states_not_listed(project):
    old = 'states = ["GO_TO_TABLE", "PICK", "GO_TO_SHELF", "PLACE"]'
    answer = ask(project / "fetch.toml", old, f'states = ["GO_TO_TABLE", "G{CURSOR}", "PLACE"]')
    assert answer[0].kind == complete.STATE
    assert labels(answer) == ["GO_TO_SHELF", "PICK"]
    assert answer[1][0].text == "GO_TO_SHELF" and answer[1][0].detail == "fetch_states.navigation.GoTo"
    spread = ask(project / "fetch.toml", old, f'states = [\n    "GO_TO_TABLE",\n    {CURSOR}\n]')
    assert labels(spread) == ["PICK", "GO_TO_SHELF", "PLACE"]
    assert spread[1][0].text == '"PICK"'  # no quote typed: the item brings both


def test_a_machine_reference_offers_spec_files_by_relative_path_and_named_machines(composed):
    old = 'machine = "pick.toml"'
    got = labels(ask(composed / "pick_and_place.toml", old, f'machine = "{CURSOR}"'))
    assert got[0] == "#place"  # this file's own named machine first
    assert "pick.toml" in got and "lib/carry.toml" in got
    assert "pick_and_place.toml" not in got and "lib/notes.toml" not in got  # itself, and a file that is no spec
    assert labels(ask(composed / "pick_and_place.toml", old, f'machine = "li{CURSOR}"'))[0] == "lib/carry.toml"
    named = ask(composed / "pick_and_place.toml", old, f'machine = "in_file_extends.toml#pick_{CURSOR}"')
    assert labels(named) == ["in_file_extends.toml#pick_carefully", "in_file_extends.toml#pick"]


def test_a_param_reference_offers_the_parameters_of_its_machine(composed):
    old = 'arguments = { target = { param = "surface" } }'
    answer = ask(composed / "pick.toml", old, f'arguments = {{ target = {{ param = "num{CURSOR}')
    assert answer[0].kind == complete.PARAM
    assert labels(answer) == ["number_of_retries", "surface"]
    assert answer[1][0].detail == "parameter = 3"


def test_an_argument_key_offers_the_constructor_parameters_not_yet_given(project):
    old = '[state_descriptions.GO_TO_TABLE.arguments]\ndestination = "table"'
    answer = ask(project / "fetch.toml", old, f'[state_descriptions.GO_TO_TABLE.arguments]\n{CURSOR}\ndestination = "table"')
    assert answer[0].kind == complete.ARGUMENT
    assert labels(answer) == ["timeout_s"]  # read from **kwargs; `save_sm_state` and the like are the runtime's
    answer = ask(project / "fetch.toml", old, f'[state_descriptions.GO_TO_TABLE.arguments]\n{CURSOR}')
    assert labels(answer) == ["destination", "timeout_s"]


def test_a_machine_state_argument_key_offers_its_machine_parameters(composed):
    old = 'arguments = { surface = "table", number_of_retries = 5 }'
    answer = ask(composed / "pick_and_place.toml", old, f'arguments = {{ surface = "table", {CURSOR}')
    assert labels(answer) == ["number_of_retries"]


def test_a_class_name_offers_the_classes_of_the_module_named(project):
    old = 'state_class_name = "Pick"'
    assert labels(ask(project / "fetch.toml", old, f'state_class_name = "P{CURSOR}')) == ["Pick", "Place"]  # re-exported
    old = 'state_module_name = "fetch_states.navigation"\nstate_class_name = "GoTo"\ninitial_state = true'
    new = f'state_module_name = "fetch_states.manipulation"\nstate_class_name = "{CURSOR}"\ninitial_state = true'
    answer = ask(project / "fetch.toml", old, new)  # the module as typed now, not as it parsed
    assert labels(answer) == ["Pick", "Place", "RobotState"]  # its own classes, then those it imports
    assert answer[1][2].detail == "class imported from fetch_states.base"


def test_no_completion_outside_a_place_or_before_any_parse(project):
    assert ask(project / "fetch.toml", 'sm_id = "fetch"', f'sm_id = "fe{CURSOR}"') is None
    text = (project / "fetch.toml").read_text(encoding="utf-8")
    assert complete.complete(str(project / "fetch.toml"), text, 3, 12, None) is None


def test_a_limit_keeps_the_best_and_counts_all(project):
    answer = ask(project / "fetch.toml", '[state_descriptions.PLACE.transitions]\nsucceeded = "DONE"',
                 f'[state_descriptions.PLACE.transitions]\nsucceeded = "{CURSOR}', limit=2)
    assert len(answer[1]) == 2 and answer[2] == 6


# --- legacy YAML ------------------------------------------------------------------------


def test_a_yaml_transition_state_offers_states_and_outcomes_as_plain_scalars():
    path = EXAMPLES / "yaml" / "pick_bottle.yaml"
    answer = ask(path, "                state: FIND_OBJECT", f"                state: FI{CURSOR}")
    where, items, _ = answer
    assert where.kind == complete.TARGET and where.yaml
    assert items[0].label == "FIND_OBJECT" and items[0].text == "FIND_OBJECT"
    assert {i.label for i in items} == {"GO_TO_TABLE", "FIND_OBJECT", "GRASP_OBJECT", "DONE", "FAILED"}
    assert ask(path, "                name: succeeded", f"                name: su{CURSOR}") is None


# --- properties -------------------------------------------------------------------------

TEXT = FETCH.read_text(encoding="utf-8")
DOCUMENT = features.findings(str(FETCH), TEXT).document


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(0, len(TEXT)), st.text(alphabet='abP_ "=[]{},#\n\\\U0001F600', max_size=12), st.data())
def test_completion_anywhere_in_any_edit_never_raises_and_replaces_only_what_is_typed(at, insert, data):
    text = TEXT[:at] + insert + TEXT[at:]
    lines = text.split("\n")
    line = data.draw(st.integers(0, len(lines) - 1))
    column = data.draw(st.integers(0, len(lines[line])))
    answer = complete.complete(str(FETCH), text, line, column, DOCUMENT)
    if answer is not None:
        where, items, total = answer
        assert 0 <= where.start <= column and lines[line][where.start:column] == where.typed
        assert len(items) == total and len({i.label for i in items}) == len(items)
