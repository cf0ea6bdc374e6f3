"""`--select` / `--ignore` never hide the findings that make other checks skip (SM001-SM099)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES

from smdl import lint
from smdl.cli import cli
from smdl.lint import Options, execute

POSTER = (EXAMPLES / "pick_and_place.toml").read_text()
YES = POSTER.replace("initial_state = true", 'initial_state = "yes"', 1)  # SM004; graph checks skip


def codes(path, *options):
    result = CliRunner().invoke(cli, ["validate", "--format", "json", *options, str(path)], catch_exceptions=False)
    document = json.loads(result.stdout)
    return result.exit_code, [d["code"] for f in document["files"] for d in f["diagnostics"]]


def write(tmp_path, text, name="s.toml", data=None):
    path = tmp_path / name
    if data is not None:
        path.write_bytes(data)
    else:
        path.write_text(text)
    return path


GATES = {
    "SM001": (None, b'sm_id = "d\xe9mo"\n'),
    "SM002": ('sm_id = "x\nstates = []\n', None),
    "SM003": (POSTER.replace('outcomes = ["DONE", "FAILED"]\n', ""), None),
    "SM004": (YES, None),
    "SM005": (POSTER.replace("initial_state = true", "initial_sate = true", 1), None),
}

SELECTIONS = [
    ("--select", "SM1"),
    ("--select", "SM101"),
    ("--select", "SM106,SM107"),
    ("--ignore", "SM0"),
    ("--ignore", "ALL"),
    ("--ignore", "SM001,SM002,SM003,SM004,SM005"),
    ("--select", "SM1", "--ignore", "SM0"),
    ("--select", "SM111", "--ignore", "SM1"),
]


@pytest.mark.parametrize("gate", sorted(GATES))
@pytest.mark.parametrize("selection", SELECTIONS, ids=" ".join)
def test_gate_findings_are_reported_whatever_is_selected(tmp_path, gate, selection):
    text, data = GATES[gate]
    exit_code, found = codes(write(tmp_path, text, data=data), *selection)
    assert gate in found
    assert exit_code == 1


def test_initial_state_yes_with_select_sm1_fails(tmp_path):
    path = write(tmp_path, YES)
    result = CliRunner().invoke(cli, ["validate", "--select", "SM1", str(path)], catch_exceptions=False)
    assert result.exit_code == 1
    assert "All checks passed" not in result.stderr
    assert "SM004" in result.stdout and "initial_state" in result.stdout


def test_the_fast_path_agrees(tmp_path, capsys):
    assert execute(Options(paths=[str(write(tmp_path, YES))], select=["SM1"])) == 1
    assert "SM004" in capsys.readouterr().out


@pytest.mark.parametrize(
    "selection, expected",
    [
        ((), ["SM101"]),
        (("--select", "SM1"), ["SM101"]),
        (("--select", "SM106"), []),
        (("--ignore", "SM101"), []),
        (("--ignore", "SM1"), []),
        (("--select", "ALL", "--ignore", "SM10"), []),
        (("--select", "SM0"), []),
    ],
)
def test_graph_findings_still_follow_the_selection(selection, expected):
    exit_code, found = codes(EXAMPLES / "invalid" / "sm101_undefined_target.toml", *selection)
    assert found == expected
    assert exit_code == (1 if expected else 0)


def test_gate_and_graph_findings_together(tmp_path):
    # An unknown key inside `arguments` is fine; an unknown key at the top level is SM005 and
    # the graph is still checked where it is sound: selection hides SM101, never SM005.
    text = (EXAMPLES / "invalid" / "sm101_undefined_target.toml").read_text()
    path = write(tmp_path, "colour = 1\n" + text)
    assert codes(path)[1] == sorted(codes(path)[1])
    full = codes(path)[1]
    assert "SM005" in full and "SM101" in full
    assert codes(path, "--ignore", "SM1")[1] == [c for c in full if not c.startswith("SM1")]
    assert codes(path, "--select", "SM101")[1] == [c for c in full if c in ("SM005", "SM101")]


def test_exit_zero_still_wins(tmp_path):
    assert codes(write(tmp_path, YES), "--select", "SM1", "--exit-zero")[0] == 0


@pytest.mark.parametrize("code, gate", [("SM001", True), ("SM005", True), ("SM099", True), ("SM101", False), ("SM112", False)])
def test_is_gate(code, gate):
    assert lint.is_gate(code) is gate


@pytest.mark.parametrize(
    "comment",
    ["# smdl: ignore", "# smdl: ignore[SM004]", "# smdl: ignore[SM004, SM106]"],
)
def test_an_inline_comment_never_hides_a_gate_finding(tmp_path, comment):
    from smdl.validate.pipeline import validate_text

    text = YES.replace("initial_state = \"yes\"", f"initial_state = \"yes\"  {comment}")
    assert f"initial_state = \"yes\"  {comment}" in text
    result = validate_text(text, "x.toml")
    assert [d.code for d in result.diagnostics] == ["SM004"]


def test_an_inline_comment_still_hides_a_graph_finding():
    from smdl.validate.pipeline import validate_text

    text = """sm_id = "m"
states = ["A", "B"]
outcomes = ["DONE"]
[state_descriptions.A]  # nothing to silence here
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = { done = "DONE" }
[state_descriptions.B]  # smdl: ignore[SM106]
state_module_name = "m"
state_class_name = "C"
transitions = { done = "DONE" }
"""
    assert validate_text(text, "x.toml").diagnostics == []
    assert [d.code for d in validate_text(text.replace("# smdl: ignore[SM106]", ""), "x.toml").diagnostics] == ["SM106"]


# A finding that keeps other checks quiet is shown when one of them is selected ----------------

TYPO = POSTER.replace('succeeded = "SCAN_TABLE"', 'succeeded = "SCAN_TABEL"', 1)  # SM101; cuts off the rest
UNDESCRIBED = POSTER.replace('states = ["GO_TO_TABLE"', 'states = ["GO_TO_TABLE", "WAIT"', 1)
ENDLESS = POSTER.replace('outcomes = ["DONE", "FAILED"]', "outcomes = []", 1)


def test_the_examples_have_the_findings_the_cases_assume(tmp_path):
    assert codes(write(tmp_path, TYPO))[1] == ["SM101"]
    assert "SM104" in codes(write(tmp_path, UNDESCRIBED))[1]
    assert "SM111" in codes(write(tmp_path, ENDLESS))[1]
    assert codes(write(tmp_path, POSTER.replace("initial_state = true", "", 1)))[1] == ["SM102"]


@pytest.mark.parametrize(
    ("text", "selection", "shown"),
    [
        (TYPO, ("--select", "SM106"), "SM101"),
        (TYPO, ("--select", "SM107"), "SM101"),
        (POSTER.replace("initial_state = true", "", 1), ("--select", "SM106"), "SM102"),
        (UNDESCRIBED, ("--select", "SM105"), "SM104"),
        (ENDLESS, ("--select", "SM108"), "SM111"),
    ],
)
def test_a_finding_that_silences_a_selected_check_is_shown(tmp_path, text, selection, shown):
    exit_code, found = codes(write(tmp_path, text), *selection)
    assert shown in found


@pytest.mark.parametrize(
    ("text", "selection"),
    [
        (TYPO, ("--select", "SM108")),  # SM101 keeps SM108 working: nothing to show
        (TYPO, ("--ignore", "SM101,SM106,SM107")),
        (ENDLESS, ("--select", "SM106")),
        (EXAMPLES.joinpath("invalid", "sm101_undefined_target.toml").read_text(), ("--select", "SM106")),  # cuts nothing off
    ],
)
def test_a_silencing_finding_stays_hidden_when_nothing_it_silences_is_asked_for(tmp_path, text, selection):
    exit_code, found = codes(write(tmp_path, text), *selection)
    assert found == [] and exit_code == 0


# An ignored code is never shown; what it held back then speaks for itself ------------------


@pytest.mark.parametrize("ignore", ["SM101", "SM101,SM107", "sm101", "SM10"])
def test_an_ignored_code_is_never_shown(tmp_path, ignore):
    exit_code, found = codes(write(tmp_path, TYPO), "--ignore", ignore)
    assert not any(code.startswith("SM10") and code not in ("SM106", "SM107") for code in found)
    assert "SM101" not in found


@pytest.mark.parametrize(
    ("ignore", "expected"),
    [
        ("SM101", ["SM107", "SM106", "SM106", "SM106"]),  # DONE, then SCAN_TABLE, PICK, PLACE in file order
        ("SM101,SM107", ["SM106", "SM106", "SM106"]),
        ("SM101,SM106", ["SM107"]),
    ],
)
def test_what_an_ignored_sm101_held_back_is_reported_as_itself(tmp_path, ignore, expected):
    path = write(tmp_path, TYPO)
    exit_code, found = codes(path, "--ignore", ignore)
    assert found == expected
    assert exit_code == 0  # SM106 and SM107 are warnings
    assert codes(path, "--ignore", ignore, "--strict")[0] == 1


def test_the_states_an_ignored_sm101_cut_off_are_the_ones_it_named(tmp_path):
    path = write(tmp_path, TYPO)
    result = CliRunner().invoke(cli, ["validate", "--format", "json", str(path)], catch_exceptions=False)
    (typo,) = json.loads(result.stdout)["files"][0]["diagnostics"]
    result = CliRunner().invoke(cli, ["validate", "--format", "json", "--ignore", "SM101", str(path)], catch_exceptions=False)
    named = [d["message"].split("`")[1] for d in json.loads(result.stdout)["files"][0]["diagnostics"]]
    assert "`SCAN_TABLE`, `PICK`, `PLACE` and the outcome `DONE` cannot be reached" in typo["message"]
    assert sorted(named) == sorted(["SCAN_TABLE", "PICK", "PLACE", "DONE"])


PATROL = """sm_id = "patrol"
states = ["A", "B"]
outcomes = []
[state_descriptions.A]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = { done = "B" }
[state_descriptions.B]
state_module_name = "m"
state_class_name = "C"
transitions = { done = "A" }
"""


def test_ignoring_sm111_hides_it(tmp_path):
    # The rule's own advice for a machine meant to run until stopped; its traps are SM111's.
    path = write(tmp_path, PATROL)
    assert codes(path) == (0, ["SM111"])
    assert codes(path, "--ignore", "SM111") == (0, [])
    assert codes(path, "--ignore", "SM111", "--strict") == (0, [])


def test_ignore_in_process_leaves_later_runs_alone(tmp_path, capsys):
    path = write(tmp_path, TYPO)
    assert execute(Options([str(path)], ignore=["SM101"])) == 0
    assert execute(Options([str(path)])) == 1
    assert "SM101" in capsys.readouterr().out
