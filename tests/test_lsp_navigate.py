"""Definition, references, hover and rename across the files of a composed spec, in-process.

`smdl.lsp.navigate` and `smdl.lsp.rename` need no pygls. The spec here is three files: a
child (`main.toml`) that extends a parent (`base.toml`), whose state `PICK_UP` uses the
machine of `pick.toml`. A rename's edits, applied, give a spec that validates and whose
diagram is the same graph with the name changed; renaming back gives the bytes back.
"""

from __future__ import annotations

import pytest
from conftest import EXAMPLES, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.lsp import navigate, rename
from smdl.lsp.navigate import Workspace

PICK = '''\
sm_id = "pick"
states = ["GRASP"]
outcomes = ["GOT_IT", "MISSED"]

[parameters]
grip_force = 10

[state_descriptions.GRASP]
state_module_name = "arm.grasp"
state_class_name = "Grasp"
initial_state = true
transitions = { succeeded = "GOT_IT", failed = "MISSED" }
arguments = { force = { param = "grip_force" } }
'''

BASE = '''\
sm_id = "fetch"
states = ["APPROACH", "PICK_UP", "STOW"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.APPROACH]
state_module_name = "nav.move"
state_class_name = "Move"
initial_state = true
transitions = { succeeded = "PICK_UP", failed = "FAILED" }

[state_descriptions.PICK_UP]
machine = "pick.toml"
arguments = { grip_force = 20 }
transitions = { GOT_IT = "STOW", MISSED = "APPROACH" }

[state_descriptions.STOW]
state_module_name = "arm.stow"
state_class_name = "Stow"

[state_descriptions.STOW.transitions]
succeeded = "DONE"
failed = "PICK_UP"
'''

MAIN = '''\
extends = "base.toml"
sm_id = "fetch_twice"
states = ["CHECK"]

[state_descriptions.PICK_UP]
transitions = { GOT_IT = "CHECK" }

[state_descriptions.CHECK]
state_module_name = "perception.check"
state_class_name = "Check"
transitions = { succeeded = "STOW", failed = "PICK_UP" }
'''

FILES = {"pick.toml": PICK, "base.toml": BASE, "main.toml": MAIN}


def write(folder, files=FILES) -> dict:
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return {name: str(folder / name) for name in files}


def workspace(paths) -> Workspace:
    found = Workspace()
    found.gather([paths["main.toml"]])
    return found


def cursor(text: str, needle: str, nth: int = 0, inside: int = 1):
    """(line, column), 0-based, of ``inside`` characters into the ``nth`` ``needle`` of ``text``."""
    position = -1
    for _ in range(nth + 1):
        position = text.index(needle, position + 1)
    position += inside
    before = text[:position]
    return before.count("\n"), position - (before.rfind("\n") + 1)


def token(path: str, span) -> str:
    """The text a 1-based span covers."""
    line, column, end_line, end_column = span
    lines = open(path, encoding="utf-8").read().split("\n")
    assert line == end_line
    return lines[line - 1][column - 1:end_column - 1]


def apply(text: str, edits) -> str:
    starts = [0]
    for row in text.split("\n"):
        starts.append(starts[-1] + len(row) + 1)
    for (line, column, end_line, end_column), new in sorted(edits, reverse=True):
        text = text[:starts[line - 1] + column - 1] + new + text[starts[end_line - 1] + end_column - 1:]
    return text


def apply_all(edits: dict) -> None:
    for path, changes in edits.items():
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(apply(text, changes))


def checked(path: str):
    from smdl.validate import Session, Source

    return Session().validate(Source(path))


def graph(path: str) -> str:
    from smdl.generate.diagram.compose import build

    done = checked(path)
    assert done.usable, [d.message for r in done.results for d in r.diagnostics]
    return repr(build(done.spec, done.results))


def findings(path: str) -> list:
    return [(d.code, d.message) for r in checked(path).results for d in r.diagnostics]


def test_the_fixture_is_a_valid_three_file_composed_spec(tmp_path):
    paths = write(tmp_path)
    assert findings(paths["main.toml"]) == []
    assert {p for p, f in workspace(paths).files.items() if f} >= {str((tmp_path / n).resolve()) for n in FILES}


# --- definition ---------------------------------------------------------------------------


@pytest.mark.parametrize("where, needle, nth, into, expected", [
    ("main.toml", '"PICK_UP"', 0, "base.toml", "[state_descriptions.PICK_UP]"),  # a target, to the parent's table
    ("main.toml", "PICK_UP]", 0, "base.toml", "[state_descriptions.PICK_UP]"),  # an override
    ("base.toml", "GOT_IT =", 0, "pick.toml", '"GOT_IT"'),  # a used machine's outcome, to its `outcomes` entry
    ("pick.toml", '"GOT_IT",', 1, "pick.toml", '"GOT_IT"'),  # an outcome target
    ("base.toml", "grip_force =", 0, "pick.toml", "grip_force"),  # an argument key of a machine state
    ("pick.toml", '"grip_force"', 0, "pick.toml", "grip_force"),  # `{ param = "N" }`
    ("main.toml", '"base.toml"', 0, "base.toml", "s"),  # extends: the file (its first line)
    ("base.toml", '"pick.toml"', 0, "pick.toml", "s"),  # machine: the file
])
def test_definition_goes_to_the_declaration_in_its_file(tmp_path, where, needle, nth, into, expected):
    paths = write(tmp_path)
    found = workspace(paths).definition(paths[where], *cursor(FILES[where], needle, nth))
    assert len(found) == 1
    path, span = found[0]
    assert path.endswith(into)
    assert token(path, span).startswith(expected)


def test_definition_of_a_named_machine_reference_is_its_table():
    poster = EXAMPLES / "composition" / "pick_and_place.toml"
    text = poster.read_text(encoding="utf-8")
    found = Workspace()
    found.gather([str(poster)])
    ((path, span),) = found.definition(str(poster), *cursor(text, '"#place"'))
    assert token(path, span) == "[machines.place]"
    # and the other way: the references of the table are its uses
    uses = found.references(str(poster), *cursor(text, "[machines.place]", 1, inside=12), include_declaration=False)
    assert [token(p, s) for p, s in uses] == ['"#place"']


def test_nothing_is_defined_outside_names(tmp_path):
    paths = write(tmp_path)
    found = workspace(paths)
    assert found.definition(paths["base.toml"], *cursor(BASE, "initial_state")) == []
    assert found.definition(paths["base.toml"], 0, 0) == []
    assert found.definition(paths["base.toml"], 500, 3) == []


# --- references ---------------------------------------------------------------------------


def where_all(found) -> list:
    return sorted((path.rsplit("/", 1)[-1], span[0], token(path, span)) for path, span in found)


def test_references_of_a_state_are_every_target_entry_and_table_in_every_file(tmp_path):
    paths = write(tmp_path)
    found = workspace(paths).references(paths["main.toml"], *cursor(MAIN, '"PICK_UP"'))
    assert where_all(found) == [
        ("base.toml", 2, '"PICK_UP"'), ("base.toml", 9, '"PICK_UP"'), ("base.toml", 11, "PICK_UP"),
        ("base.toml", 22, '"PICK_UP"'),
        ("main.toml", 5, "PICK_UP"), ("main.toml", 11, '"PICK_UP"'),
    ]
    without = workspace(paths).references(paths["main.toml"], *cursor(MAIN, '"PICK_UP"'), include_declaration=False)
    assert len(without) == len(found) - 2  # the parent's table header and the child's override of it


def test_references_of_an_outcome_reach_the_transition_keys_of_its_users(tmp_path):
    paths = write(tmp_path)
    found = workspace(paths).references(paths["pick.toml"], *cursor(PICK, '"GOT_IT"'))
    assert where_all(found) == [
        ("base.toml", 14, "GOT_IT"), ("main.toml", 6, "GOT_IT"),
        ("pick.toml", 3, '"GOT_IT"'), ("pick.toml", 12, '"GOT_IT"'),
    ]


def test_references_of_a_parameter_and_of_a_machine(tmp_path):
    paths = write(tmp_path)
    found = workspace(paths)
    assert where_all(found.references(paths["pick.toml"], *cursor(PICK, "grip_force"))) == [
        ("base.toml", 13, "grip_force"), ("pick.toml", 6, "grip_force"), ("pick.toml", 13, '"grip_force"')]
    assert where_all(found.references(paths["base.toml"], *cursor(BASE, '"pick.toml"'))) == [
        ("base.toml", 12, '"pick.toml"')]


def test_an_unsaved_buffer_wins_over_the_file_on_disk(tmp_path):
    paths = write(tmp_path)
    edited = MAIN.replace('failed = "PICK_UP"', 'failed = "APPROACH"')
    found = Workspace({paths["main.toml"]: edited})
    found.gather([paths["main.toml"]])
    names = where_all(found.references(paths["base.toml"], *cursor(BASE, '"PICK_UP"')))
    assert ("main.toml", 11, '"PICK_UP"') not in names and ("main.toml", 5, "PICK_UP") in names


# --- rename -------------------------------------------------------------------------------


@pytest.mark.parametrize("where, needle, old, new", [
    ("main.toml", '"PICK_UP"', "PICK_UP", "LIFT"),  # a state, from a target in the child
    ("pick.toml", '"GOT_IT"', "GOT_IT", "HOLDING"),  # an outcome, from its `outcomes` entry
    ("base.toml", "MISSED =", "MISSED", "SLIPPED"),  # an outcome, from a user's transition key
    ("pick.toml", "grip_force =", "grip_force", "squeeze"),  # a parameter
])
def test_a_rename_validates_and_draws_the_same_graph(tmp_path, where, needle, old, new):
    paths = write(tmp_path)
    before = graph(paths["main.toml"])
    edits = rename.rename(workspace(paths), paths[where], *cursor(FILES[where], needle), new)
    assert len(edits) >= 2  # across files
    apply_all(edits)
    assert findings(paths["main.toml"]) == []
    for text in (open(p, encoding="utf-8").read() for p in paths.values()):
        assert old not in text
    if old != "grip_force":
        assert graph(paths["main.toml"]) == before.replace(old, new)  # the names are no part of other names
    else:
        assert graph(paths["main.toml"]) == before


def test_prepare_names_the_span_inside_the_quotes(tmp_path):
    paths = write(tmp_path)
    found = workspace(paths)
    span, name = rename.prepare(found, paths["main.toml"], *cursor(MAIN, '"PICK_UP"'))
    assert name == "PICK_UP" and token(paths["main.toml"], span) == "PICK_UP"
    assert rename.prepare(found, paths["main.toml"], *cursor(MAIN, '"base.toml"')) is None  # a machine: not renamed
    assert rename.prepare(found, paths["main.toml"], *cursor(MAIN, "sm_id")) is None


@pytest.mark.parametrize("where, needle, new, message", [
    ("base.toml", '"STOW"', "APPROACH", "`APPROACH` is already a state of this machine"),
    ("base.toml", '"STOW"', "CHECK", "`CHECK` is already a state of this machine (in `main.toml`)"),  # the child's
    ("base.toml", '"STOW"', "FAILED", "`FAILED` is already an outcome of this machine"),
    ("main.toml", '"CHECK"', "DONE", "`DONE` is already an outcome of this machine (in `base.toml`)"),
    ("pick.toml", '"GOT_IT"', "MISSED", "`MISSED` is already an outcome of this machine"),
    ("pick.toml", "grip_force =", "grip_force", None),  # the same name: nothing to do
    ("base.toml", '"STOW"', "", "`` is not a legal state name: a name is a non-empty string"),
    ("base.toml", '"STOW"', "A\nB", "'A\\nB' is not a legal state name: a name has no line break or control character"),
    ("base.toml", '"STOW"', "A/B", "`A/B` is not a legal state name in a composed spec"),
    ("base.toml", "initial_state", "X", "Nothing to rename here"),
    ("base.toml", '"pick.toml"', "X", "Nothing to rename here"),
])
def test_a_rename_is_refused_when_the_name_is_taken_or_illegal(tmp_path, where, needle, new, message):
    paths = write(tmp_path)
    found = workspace(paths)
    if message is None:
        assert rename.rename(found, paths[where], *cursor(FILES[where], needle), new) == {}
        return
    with pytest.raises(rename.Refused) as refused:
        rename.rename(found, paths[where], *cursor(FILES[where], needle), new)
    assert str(refused.value).startswith(message)


def test_an_outcome_rename_is_refused_when_a_user_already_maps_the_new_key(tmp_path):
    files = dict(FILES, **{"base.toml": BASE.replace('MISSED = "APPROACH" }', 'MISSED = "APPROACH", SLIPPED = "STOW" }')})
    paths = write(tmp_path, files)
    with pytest.raises(rename.Refused, match="State `PICK_UP` in `.*base.toml` already has `SLIPPED` in its transitions"):
        rename.rename(workspace(paths), paths["pick.toml"], *cursor(PICK, '"MISSED"'), "SLIPPED")


def test_a_name_that_cannot_be_a_bare_key_is_quoted_and_escaped(tmp_path):
    paths = write(tmp_path)
    apply_all(rename.rename(workspace(paths), paths["base.toml"], *cursor(BASE, '"STOW"'), 'put "it" away'))
    text = open(paths["base.toml"], encoding="utf-8").read()
    assert '[state_descriptions."put \\"it\\" away"]' in text
    assert '[state_descriptions."put \\"it\\" away".transitions]' in text
    assert 'GOT_IT = "put \\"it\\" away"' in text
    assert findings(paths["main.toml"]) == []


NAMES = st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=12).filter(
    lambda n: "/" not in n and n not in {"APPROACH", "PICK_UP", "STOW", "CHECK", "DONE", "FAILED", "GOT_IT", "MISSED"})


@settings(max_examples=examples(15), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(new=NAMES, which=st.sampled_from([("main.toml", '"PICK_UP"'), ("pick.toml", '"MISSED"'), ("base.toml", '"STOW"'),
                                         ("pick.toml", '"grip_force"')]))
def test_any_legal_name_renames_cleanly_and_renaming_back_restores_the_bytes(tmp_path_factory, new, which):
    folder = tmp_path_factory.mktemp("spec")
    paths = write(folder)
    where, needle = which
    line, column = cursor(FILES[where], needle)
    old = navigate.Workspace()
    old.gather([paths["main.toml"]])
    old_name = old.at(paths[where], line, column).name
    if new == old_name:
        return
    apply_all(rename.rename(workspace(paths), paths[where], line, column, new))
    assert findings(paths["main.toml"]) == []
    again = workspace(paths)
    kind, owner, _name = old.at(paths[where], line, column).symbol
    place = next(o for o in again.uses((kind, owner, new)) if o.role in (navigate.DECLARATION, navigate.LISTED))
    start_line, start_column, _, _ = place.span
    apply_all(rename.rename(again, place.file.path, start_line - 1, start_column, old_name))
    assert {name: open(p, encoding="utf-8").read() for name, p in paths.items()} == FILES


# --- hover --------------------------------------------------------------------------------


def test_hover_on_a_state_shows_its_body_arguments_and_transitions(tmp_path):
    paths = write(tmp_path)
    found = workspace(paths)
    text = found.hover(paths["base.toml"], *cursor(BASE, '"PICK_UP"'))
    assert text.startswith('**PICK_UP**: machine state: `machine = "pick.toml"`')
    assert "- `grip_force = 20`" in text and "- `GOT_IT` → `STOW`" in text
    leaf = found.hover(paths["main.toml"], *cursor(MAIN, "[state_descriptions.CHECK]", inside=22))
    assert leaf.startswith("**CHECK**: `perception.check.Check`") and "- `failed` → `PICK_UP`" in leaf
    assert found.hover(paths["base.toml"], *cursor(BASE, "sm_id")) is None
    inherited = found.hover(paths["main.toml"], *cursor(MAIN, "PICK_UP]"))  # the child's override, merged
    assert inherited.startswith('**PICK_UP**: machine state: `machine = "pick.toml"`')
    assert "- `GOT_IT` → `CHECK`" in inherited and "- `MISSED` → `APPROACH`" in inherited


CLASSES = '''\
import smach


class Grasp(smach.State):
    """Close the gripper on what is between its fingers."""

    def __init__(self, force=10, timeout=5.0):
        smach.State.__init__(self, outcomes=["succeeded", "failed"])
        self.force = force
        self.timeout = timeout

    def execute(self, userdata):
        return "succeeded"
'''


def with_source(folder) -> dict:
    paths = write(folder)
    (folder / "pyproject.toml").write_text('[tool.smdl]\nsource = ["src"]\n', encoding="utf-8")
    (folder / "src" / "arm").mkdir(parents=True)
    (folder / "src" / "arm" / "__init__.py").write_text("", encoding="utf-8")
    (folder / "src" / "arm" / "grasp.py").write_text(CLASSES, encoding="utf-8")
    return paths


def test_hover_and_definition_of_a_class_read_it_from_the_source_roots(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    paths = with_source(tmp_path)
    found = workspace(paths)
    at = cursor(PICK, '"Grasp"')
    text = found.hover(paths["pick.toml"], *at)
    assert text.startswith("```python\nclass Grasp(smach.State)\n    def __init__(self, force=10, timeout=5.0)\n```")
    assert "outcomes: `failed`, `succeeded`" in text
    assert "Close the gripper on what is between its fingers." in text
    ((path, span),) = found.definition(paths["pick.toml"], *at)
    assert path.endswith("grasp.py") and span[:2] == (4, 1)
    ((_, module_span),) = found.definition(paths["pick.toml"], *cursor(PICK, '"arm.grasp"'))
    assert module_span == span
    assert found.definition(paths["base.toml"], *cursor(BASE, '"Move"')) == []  # not under the roots


def test_a_class_outside_any_source_root_has_no_hover(tmp_path):
    paths = write(tmp_path)
    assert workspace(paths).hover(paths["pick.toml"], *cursor(PICK, '"Grasp"')) is None


# --- reuse between requests ---------------------------------------------------------------


def test_a_reused_workspace_sees_a_changed_buffer_and_a_file_changed_on_disk(tmp_path):
    paths = write(tmp_path)
    first = Workspace.reuse({paths["main.toml"]: MAIN}, [paths["main.toml"]])
    assert Workspace.reuse({paths["main.toml"]: MAIN}, [paths["main.toml"]]) is first  # nothing changed
    edited = MAIN.replace('failed = "PICK_UP"', 'failed = "APPROACH"')
    second = Workspace.reuse({paths["main.toml"]: edited}, [paths["main.toml"]])
    assert second is not first
    assert ("main.toml", 11, '"PICK_UP"') not in where_all(second.references(paths["base.toml"], *cursor(BASE, '"PICK_UP"')))
    import os

    (tmp_path / "base.toml").write_text(BASE.replace('failed = "PICK_UP"', 'failed = "STOW"'), encoding="utf-8")
    os.utime(tmp_path / "base.toml", ns=(1, 1))  # a new stamp even within the file system's time resolution
    third = Workspace.reuse({paths["main.toml"]: edited}, [paths["main.toml"]])
    assert third is not second
    assert len(third.references(paths["base.toml"], *cursor(BASE, '"PICK_UP"'))) == len(
        second.references(paths["base.toml"], *cursor(BASE, '"PICK_UP"'))) - 1


def test_a_reference_outside_the_repository_root_is_not_followed(tmp_path):
    inside = tmp_path / "repo"
    inside.mkdir()
    (inside / ".git").mkdir()
    (tmp_path / "pick.toml").write_text(PICK, encoding="utf-8")
    (inside / "base.toml").write_text(BASE.replace('"pick.toml"', '"../pick.toml"'), encoding="utf-8")
    found = Workspace()
    found.gather([str(inside / "base.toml")])
    assert found.file(str(tmp_path / "pick.toml")) is None
    assert found.definition(str(inside / "base.toml"), *cursor(BASE, '"pick.toml"')) == []


def test_renaming_the_outcome_of_a_concurrence_branch_machine_renames_its_outcome_map_entry(tmp_path):
    import shutil

    for name in ("move_while_scanning.toml", "scan.toml", "pick.toml"):
        shutil.copy(EXAMPLES / "composition" / name, tmp_path / name)
    spec = str(tmp_path / "move_while_scanning.toml")
    assert findings(spec) == []
    text = (tmp_path / "move_while_scanning.toml").read_text(encoding="utf-8")
    found = Workspace()
    found.gather([spec])
    uses = where_all(found.references(spec, *cursor(text, '"OBJECT_FOUND"')))
    assert ("move_while_scanning.toml", 24, '"OBJECT_FOUND"') in uses  # the outcome map
    assert ("move_while_scanning.toml", 35, "OBJECT_FOUND") in uses  # SEARCH_AT_GOAL's transition key
    assert any(name == "scan.toml" for name, _, _ in uses)
    apply_all(rename.rename(found, spec, *cursor(text, '"OBJECT_FOUND"'), "SEEN"))
    assert findings(spec) == []
    assert "OBJECT_FOUND" not in (tmp_path / "scan.toml").read_text(encoding="utf-8")


def every_name(folder) -> list:
    """``(file name, line, column)`` of the first declaration of every state, outcome and parameter."""
    found = Workspace()
    found.gather([str(p) for p in sorted(folder.glob("*.toml"))])
    found.index()
    out = {}
    for file in found.files.values():
        if file is None:
            continue
        for occurrence in file.occurrences:
            if occurrence.symbol[0] in (navigate.STATE, navigate.OUTCOME, navigate.PARAMETER):
                if occurrence.role in (navigate.DECLARATION, navigate.LISTED):
                    line, column, _, _ = occurrence.span
                    out.setdefault(occurrence.symbol, (file.path.rsplit("/", 1)[-1], line - 1, column))
    return sorted(out.values())


@pytest.mark.slow
def test_every_name_of_every_composition_example_renames_to_a_spec_that_validates_alike(tmp_path):
    import shutil

    source = EXAMPLES / "composition"
    names = every_name(source)
    assert len(names) > 40
    specs = sorted(p.name for p in source.glob("*.toml"))
    expected = {name: findings(str(source / name)) for name in specs}
    for number, (where, line, column) in enumerate(names):
        folder = tmp_path / str(number)
        shutil.copytree(source, folder)
        found = Workspace()
        found.gather([str(folder / where)])
        apply_all(rename.rename(found, str(folder / where), line, column, f"RENAMED_{number}"))
        for name in specs:
            assert [code for code, _ in findings(str(folder / name))] == [code for code, _ in expected[name]], (where, line, name)


# --- any buffer ---------------------------------------------------------------------------

EDIT = st.tuples(st.integers(0, len(BASE)), st.integers(0, 6),
                 st.text(alphabet='abPICK_UP "=[]{}.,#\n\\\'/\u00e9\U0001F600', max_size=8))


@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(EDIT, max_size=4), data=st.data(), new=st.text(max_size=6))
def test_random_edits_never_make_navigation_raise(tmp_path_factory, edits, data, new):
    paths = write(tmp_path_factory.mktemp("spec"))
    text = BASE
    for start, length, insert in edits:
        text = text[:start] + insert + text[start + length:]
    found = Workspace({paths["base.toml"]: text})
    found.gather([paths["main.toml"], paths["base.toml"]])
    lines = text.split("\n")
    line = data.draw(st.integers(0, len(lines)))
    column = data.draw(st.integers(0, len(lines[line]) + 2 if line < len(lines) else 3))
    path = paths["base.toml"]
    found.definition(path, line, column)
    found.references(path, line, column)
    found.hover(path, line, column)
    rename.prepare(found, path, line, column)
    try:
        edits_made = rename.rename(found, path, line, column, new)
    except rename.Refused:
        return
    for changes in edits_made.values():
        for (start_line, start_column, end_line, end_column), _text in changes:
            assert (start_line, start_column) <= (end_line, end_column)
