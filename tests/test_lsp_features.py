"""What `smdl lsp` answers, in-process (smdl.lsp.features and smdl.lsp.positions need no pygls).

The language server's findings are those of the validation service; its columns convert
between code points and the client's units both ways; the outline, target completion and
definition read the text and the last document that parsed. Random edits never raise.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import EXAMPLES, examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.lsp import complete, features
from smdl.lsp.positions import UTF8, UTF16, UTF32, from_client, to_client

POSTER = EXAMPLES / "pick_and_place.toml"
TEXT = POSTER.read_text(encoding="utf-8")
LINES = TEXT.split("\n")


# --- positions --------------------------------------------------------------------------


@pytest.mark.parametrize("encoding, expected", [(UTF16, [0, 1, 3, 4, 5]), (UTF32, [0, 1, 2, 3, 4]), (UTF8, [0, 1, 5, 7, 10])])
def test_columns_count_the_client_units_of_each_character(encoding, expected):
    line = "a\U0001F600\u00e9\u4e2d"  # ASCII, outside the BMP, two UTF-8 bytes, three
    assert [to_client(line, column, encoding) for column in range(5)] == expected
    assert [from_client(line, units, encoding) for units in expected] == list(range(5))


def test_a_client_column_inside_a_character_is_that_character_and_past_the_end_is_the_end():
    line = "\U0001F600x"
    assert from_client(line, 1, UTF16) == 0  # between the two surrogates
    assert from_client(line, 2, UTF8) == 0
    assert from_client(line, 99, UTF16) == 2
    assert to_client("ab", 5, UTF16) == 5  # a column past the end (an end-of-line span) stays as far past


@settings(max_examples=examples(200))
@given(st.text(), st.sampled_from([UTF8, UTF16, UTF32]), st.data())
def test_the_two_conversions_are_inverse(line, encoding, data):
    line = line.replace("\n", "")
    column = data.draw(st.integers(0, len(line)))
    units = to_client(line, column, encoding)
    assert from_client(line, units, encoding) == column
    if encoding == UTF16:
        assert units == len(line[:column].encode("utf-16-le", "surrogatepass")) // 2
    if encoding == UTF8:
        assert units == len(line[:column].encode("utf-8", "surrogatepass"))


# --- diagnostics ------------------------------------------------------------------------


def validate_json(path):
    done = subprocess.run([sys.executable, "-m", "smdl", "validate", "--format", "json", str(path)],
                          capture_output=True, text=True, timeout=120)
    return json.loads(done.stdout)["files"]


def test_findings_of_a_buffer_are_those_of_smdl_validate_of_the_same_text(tmp_path):
    text = TEXT.replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1) + "\n# a suppression elsewhere: smdl: ignore[SM106]\n"
    spec = tmp_path / "spec.toml"
    spec.write_text(text, encoding="utf-8")
    found = features.findings(str(spec), text)
    (files,) = validate_json(spec)
    assert list(found.files) == [str(spec)]
    got = [(d.code, d.message, d.line, d.column, d.end_line, d.end_column) for d in found.files[str(spec)][1]]
    assert got == [(d["code"], d["message"], d["line"], d["column"], d["end_line"], d["end_column"]) for d in files["diagnostics"]]
    assert [code for code, *_ in got] == ["SM101"]


def test_an_inline_suppression_in_the_buffer_silences_the_finding(tmp_path):
    text = TEXT.replace('succeeded = "PLACE"', 'succeeded = "PLACE"\n        odd = "NOWHERE"  # smdl: ignore[SM101]', 1)
    assert features.findings(str(tmp_path / "spec.toml"), text).files[str(tmp_path / "spec.toml")][1] == []
    loud = text.replace("  # smdl: ignore[SM101]", "")
    assert [d.code for d in features.findings(str(tmp_path / "spec.toml"), loud).files[str(tmp_path / "spec.toml")][1]] == ["SM101"]


def test_the_unsaved_buffer_is_validated_not_the_file_on_disk(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(TEXT, encoding="utf-8")
    found = features.findings(str(spec), TEXT.replace('"DONE"', '"DNOE"', 1))
    assert "SM101" in [d.code for d in found.files[str(spec)][1]]


@pytest.mark.parametrize("name, text", [
    ("pyproject.toml", '[project]\nname = "x"\n[tool.smdl]\nsource = ["src"]\n'),
    ("Cargo.toml", '[package]\nname = "x"\nversion = "0.1.0"\n'),
    ("ci.yaml", "on: push\njobs:\n  test:\n    runs-on: ubuntu-latest\n"),
    ("broken.toml", "[package\nname = 1\n"),
])
def test_files_that_are_not_specs_have_no_findings(tmp_path, name, text):
    found = features.findings(str(tmp_path / name), text)
    assert not found.is_spec and found.files == {}


def test_source_roots_come_from_tool_smdl_above_the_file(tmp_path):
    (tmp_path / "pyproject.toml").write_text('[tool.smdl]\nsource = ["src"]\n', encoding="utf-8")
    package = tmp_path / "src" / "robot"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("", encoding="utf-8")
    (package / "states.py").write_text(
        "import smdl\n\n\nclass Go(smdl.State):\n    def __init__(self):\n        super().__init__(outcomes=['done'])\n\n"
        "    def execute(self, userdata):\n        return 'done'\n", encoding="utf-8")
    spec = tmp_path / "specs" / "go.toml"
    spec.parent.mkdir()
    text = ('sm_id = "go"\nstates = ["GO"]\noutcomes = ["DONE"]\n\n[state_descriptions.GO]\n'
            'state_module_name = "robot.states"\nstate_class_name = "Go"\ninitial_state = true\n'
            'transitions = { done = "DONE", crashed = "DONE" }\n')
    spec.write_text(text, encoding="utf-8")
    got = [d.code for d in features.findings(str(spec), text).files[str(spec)][1]]
    assert got == [d["code"] for d in validate_json(spec)[0]["diagnostics"]]
    assert "SM203" in got


# --- outline, completion, definition, hover ---------------------------------------------


def test_symbols_of_the_poster_are_its_four_leaf_states_in_order():
    document = features.findings(str(POSTER), TEXT).document
    got = features.symbols(str(POSTER), TEXT, document)
    assert [(s.name, s.kind) for s in got] == [(n, "leaf") for n in ("GO_TO_TABLE", "SCAN_TABLE", "PICK", "PLACE")]
    assert got[0].detail == "mdr_navigation_behaviours.move_base.MoveBase"
    assert LINES[got[2].span[0] - 1].strip() == "[state_descriptions.PICK]"


def test_symbols_nest_inline_machines_and_list_named_machines_and_parameters():
    text = (
        'sm_id = "top"\nstates = ["RUN"]\noutcomes = ["DONE"]\n\n[parameters]\nspeed = 0.5\n\n'
        '[state_descriptions.RUN]\ninitial_state = true\ntransitions = { OK = "DONE" }\n\n'
        '[state_descriptions.RUN.machine]\nstates = ["STEP"]\noutcomes = ["OK"]\n\n'
        '[state_descriptions.RUN.machine.state_descriptions.STEP]\nstate_module_name = "m"\n'
        'state_class_name = "C"\ninitial_state = true\ntransitions = { done = "OK" }\n\n'
        '[machines.helper]\nstates = ["H"]\noutcomes = ["OK"]\n\n[machines.helper.state_descriptions.H]\n'
        'state_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\ntransitions = { done = "OK" }\n'
    )
    document = features.findings("top.toml", text).document
    got = features.symbols("top.toml", text, document)
    assert [(s.name, s.kind) for s in got] == [("speed", "parameter"), ("RUN", "machine"), ("helper", "named-machine")]
    assert [(s.name, s.kind) for s in got[1].children] == [("STEP", "leaf")]
    assert [(s.name, s.kind) for s in got[2].children] == [("H", "leaf")]
    lines = text.split("\n")
    assert lines[got[0].span[0] - 1].startswith("speed")
    assert lines[got[1].children[0].span[0] - 1] == "[state_descriptions.RUN.machine.state_descriptions.STEP]"


def context_at_end(text, marker):
    lines = text.split("\n")
    line = next(i for i, row in enumerate(lines) if row.endswith(marker))
    return complete.context(text, line, len(lines[line]))


@pytest.mark.parametrize("typed_line, typed, quoted", [
    ('        succeeded = "PL', "PL", True),
    ("        succeeded = ", "", False),
    ("        succeeded = P", "P", False),
])
def test_a_transition_table_value_is_a_completion_place(typed_line, typed, quoted):
    text = TEXT.replace('        succeeded = "DONE"', typed_line, 1)
    context = context_at_end(text, typed_line)
    assert (context.kind, context.machine, context.typed, context.quoted) == ("target", (), typed, quoted)


def test_a_half_typed_inline_table_is_a_completion_place_of_its_machine():
    text = TEXT + '\n[machines.m.state_descriptions.X]\ntransitions = { ok = "DONE", bad = "F'
    context = context_at_end(text, 'bad = "F')
    assert (context.machine, context.typed) == (("machines", "m"), "F")
    assert complete.context(text, 1, 5) is None  # `states = [` is not a transition value
    assert complete.context(text, 5, 8) is None  # a state's header


def test_targets_are_the_states_then_the_outcomes_ranked_by_what_is_typed():
    document = features.findings(str(POSTER), TEXT).document
    names = complete.targets(document, ())
    assert names == [("GO_TO_TABLE", "state"), ("SCAN_TABLE", "state"), ("PICK", "state"), ("PLACE", "state"),
                     ("DONE", "outcome"), ("FAILED", "outcome")]
    assert [n for n, _ in complete.ranked(names, "PL")][:2] == ["PLACE", "PICK"]
    assert [n for n, _ in complete.ranked(names, "fa")][0] == "FAILED"
    assert complete.ranked(names, "") == names
    assert complete.targets(document, ("machines", "none")) == []
    assert complete.ranked(names, "P", 2) == [("PICK", "state"), ("PLACE", "state")]
    assert [n for n, _ in complete.ranked(names, "xx", 3)] == [n for n, _ in complete.ranked(names, "xx")][:3]


@settings(max_examples=examples(100))
@given(st.lists(st.text("ABCab_", min_size=1, max_size=6), unique=True), st.text("ABCab_", max_size=3), st.integers(1, 8))
def test_a_limited_ranking_is_the_head_of_the_whole_one(names, typed, limit):
    candidates = [(name, "state") for name in names]
    whole = complete.ranked(candidates, typed)
    assert sorted(whole) == sorted(candidates)
    assert complete.ranked(candidates, typed, limit) == whole[:limit]


def test_definition_goes_from_a_target_a_states_entry_and_an_outcome_target():
    document = features.findings(str(POSTER), TEXT).document
    place_header = LINES.index("    [state_descriptions.PLACE]") + 1
    to_place = next(i for i, row in enumerate(LINES) if row.strip() == 'succeeded = "PLACE"')
    assert features.definition(str(POSTER), TEXT, document, to_place, LINES[to_place].index("PLACE"))[0] == place_header
    assert features.definition(str(POSTER), TEXT, document, 1, LINES[1].index("PLACE") + 2)[0] == place_header
    to_done = next(i for i, row in enumerate(LINES) if row.strip() == 'succeeded = "DONE"')
    span = features.definition(str(POSTER), TEXT, document, to_done, LINES[to_done].index("DONE"))
    assert span[0] == 3 and LINES[2][span[1] - 1:span[3] - 1] == '"DONE"'
    assert features.definition(str(POSTER), TEXT, document, 0, 3) is None  # `sm_id`


def test_hover_text_is_the_rule_explanation_with_its_examples():
    text = features.rule_text("SM101")
    assert text.startswith("**SM101** `undefined-target` (error):")
    assert "Bad:" in text and "Good:" in text and "```toml" in text
    assert features.rule_text("SM999") is None


EDITS = st.lists(st.tuples(st.integers(0, len(TEXT)), st.integers(0, 40), st.text(alphabet='abcPLACE_ "=[]{}.,#\n\\\U0001F600', max_size=12)),
                 min_size=1, max_size=6)


def edit(text, edits):
    for start, length, insert in edits:
        start = min(start, len(text))
        text = text[:start] + insert + text[start + length:]
    return text


@settings(max_examples=examples(60), deadline=None)
@given(EDITS, st.data())
def test_random_edits_never_make_a_feature_raise(edits, data):
    good = features.findings(str(POSTER), TEXT).document
    text = edit(TEXT, edits)
    found = features.findings(str(POSTER), text)
    document = found.document if found.document is not None else None
    lines = text.split("\n")
    line = data.draw(st.integers(0, len(lines) - 1))
    column = data.draw(st.integers(0, len(lines[line])))
    complete.context(text, line, column)
    if document is not None:
        features.symbols(str(POSTER), text, document)
        features.definition(str(POSTER), text, document, line, column)
    context = complete.context(text, line, column)
    if context is not None:
        complete.ranked(complete.targets(good, context.machine), context.typed)
