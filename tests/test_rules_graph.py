"""Rule tests for the graph checks SM101-SM112: many small cases, exact problems and messages.

Specs are built with one state per line (see ``rulecase.M`` and ``rulecase.S``):
line 1 `sm_id`, 2 `states`, 3 `outcomes`, then one state per line from line 4.
"""

from __future__ import annotations

import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st
from rulecase import M, S, check, problems, source, subjects

from smdl.rules.diagnostics import INITIALS, OUTCOME, STATE, TRANSITION


def col(row: str, fragment: str) -> int:
    """1-based column of ``fragment`` in ``row``."""
    return row.index(fragment) + 1


T = len("state_descriptions.") + 1  # column of a one-line state's table (its key)
A_B = S("A", 'ok = "B", failed = "FAILED"', True)
B_DONE = S("B", 'ok = "DONE"')


def test_a_clean_machine_has_no_problem():
    check(M(["A", "B"], ["DONE", "FAILED"], A_B, B_DONE), [])


TIMEOUT = col('outcomes = ["DONE", "FAILED", "TIMEOUT"]', '"TIMEOUT"')

# SM101 undefined target


def test_sm101_names_the_target_and_the_probable_state():
    a = S("A", 'ok = "BB", failed = "FAILED"', True)
    check(
        M(["A", "B"], ["DONE", "FAILED"], a, B_DONE),
        [
            (
                "SM101",
                4,
                col(a, '"BB"'),
                "Transition `ok` of state `A` leads to `BB`, which is neither a state nor an outcome; did you mean `B`? "
                "`B` and the outcome `DONE` cannot be reached, which may be because of it",
            )
        ],
    )


def test_sm101_without_a_close_name_has_no_hint():
    a = S("A", 'ok = "B", odd = "ZZZZZZ"', True)
    check(
        M(["A", "B"], ["DONE"], a, B_DONE),
        [("SM101", 4, col(a, '"ZZZZZZ"'), "Transition `odd` of state `A` leads to `ZZZZZZ`, which is neither a state nor an outcome")],
    )


def test_sm101_suggests_an_outcome_too():
    a = S("A", 'ok = "B", failed = "FAILD"', True)
    check(
        M(["A", "B"], ["DONE", "FAILED"], a, B_DONE),
        [
            (
                "SM101",
                4,
                col(a, '"FAILD"'),
                "Transition `failed` of state `A` leads to `FAILD`, which is neither a state nor an outcome; did you mean `FAILED`? "
                "The outcome `FAILED` cannot be reached, which may be because of it",
            )
        ],
    )


def test_sm101_each_undefined_target_is_one_problem():
    a = S("A", 'x = "Q1", y = "Q2", ok = "B"', True)
    b = S("B", 'ok = "DONE", z = "Q3"')
    found = check(M(["A", "B"], ["DONE"], a, b), [("SM101", 4, col(a, '"Q1"')), ("SM101", 4, col(a, '"Q2"')), ("SM101", 5, col(b, '"Q3"'))])
    assert all("cannot be reached" not in d.message for d in found)  # everything is reachable


def test_sm101_a_target_that_is_a_listed_state_without_table_is_sm104_only():
    check(M(["A", "B"], ["DONE"], S("A", 'ok = "B"', True)), [("SM104", 2, 16)])


def test_sm101_target_differs_only_in_case():
    a = S("A", 'ok = "b"', True)
    message = "Transition `ok` of state `A` leads to `b`, which is neither a state nor an outcome; `B` and the outcome `DONE` cannot be reached, which may be because of it"
    check(M(["A", "B"], ["DONE"], a, B_DONE), [("SM101", 4, col(a, '"b"'), message)])


def test_sm101_in_an_unreachable_state_says_nothing_about_reachability():
    c = S("C", 'ok = "DONEE"')
    check(
        M(["A", "B", "C"], ["DONE", "FAILED"], A_B, B_DONE, c),
        [
            ("SM101", 6, col(c, '"DONEE"'), "Transition `ok` of state `C` leads to `DONEE`, which is neither a state nor an outcome; did you mean `DONE`?"),
            ("SM106", 6, T, "State `C` is unreachable from the initial state `A`"),
        ],
    )


# One root cause, one diagnostic: SM101 + SM106/SM107


def test_sm101_cuts_off_states_and_outcomes_and_silences_sm106_and_sm107():
    # The c069 shape: UNDOCK.done = "GO_HOME" hides GET_PATH_PLAN_TO_HOME, GO_TO_HOME and DONE.
    undock = S("UNDOCK", 'done = "GO_HOME", failed = "FAILED"', True)
    found = check(
        M(
            ["UNDOCK", "GET_PATH_PLAN_TO_HOME", "GO_TO_HOME"],
            ["DONE", "FAILED"],
            undock,
            S("GET_PATH_PLAN_TO_HOME", 'done = "GO_TO_HOME", failed = "FAILED"'),
            S("GO_TO_HOME", 'done = "DONE", failed = "FAILED"'),
        ),
        [
            (
                "SM101",
                4,
                col(undock, '"GO_HOME"'),
                "Transition `done` of state `UNDOCK` leads to `GO_HOME`, which is neither a state nor an outcome; did you mean "
                "`GO_TO_HOME`? `GET_PATH_PLAN_TO_HOME`, `GO_TO_HOME` and the outcome `DONE` cannot be reached, which may be because of it",
            )
        ],
    )
    assert found[0].subject == (TRANSITION, "UNDOCK", "done", "GO_HOME")


def test_sm101_lists_at_most_five_states_then_a_count():
    rows = [S("A", 'ok = "XX"', True)] + [S(f"S{i}", f'ok = "S{i + 1}"' if i < 7 else 'ok = "DONE"') for i in range(8)]
    (finding,) = problems(M(["A"] + [f"S{i}" for i in range(8)], ["DONE"], *rows))
    assert finding.message.endswith("`S0`, `S1`, `S2`, `S3`, `S4`, 3 more states and the outcome `DONE` cannot be reached, which may be because of it")


def test_sm101_several_outcomes_cut_off():
    a = S("A", 'ok = "DONNE"', True)
    (finding,) = problems(M(["A"], ["DONE", "FAILED", "ABORTED"], a))
    assert finding.message.endswith("The outcomes `DONE`, `FAILED` and `ABORTED` cannot be reached, which may be because of it")


def test_sm106_sm107_come_back_when_no_reachable_state_has_an_undefined_target():
    c = S("C", 'ok = "C"')
    check(
        M(["A", "B", "C"], ["DONE", "FAILED", "TIMEOUT"], A_B, B_DONE, c),
        [
            ("SM106", 6, T, "State `C` is unreachable from the initial state `A`"),
            ("SM107", 3, TIMEOUT, "Outcome `TIMEOUT` can never be reached: no transition leads to it"),
        ],
    )


def test_sm107_only_unreachable_states_lead_to_it():
    c = S("C", 'ok = "TIMEOUT"')
    check(
        M(["A", "B", "C"], ["DONE", "FAILED", "TIMEOUT"], A_B, B_DONE, c),
        [
            ("SM106", 6, T),
            ("SM107", 3, TIMEOUT, "Outcome `TIMEOUT` can never be reached: only unreachable states lead to it"),
        ],
    )


def test_sm107_duplicates_and_state_names_are_left_to_sm110_and_sm109():
    check(
        M(["A", "B"], ["DONE", "FAILED", "B", "FAILED", "X"], A_B, B_DONE),
        [
            ("SM109", 3, 31, "`B` is both a state and an outcome; a transition to it is ambiguous"),
            ("SM110", 3, 36, "`FAILED` is listed twice in `outcomes` (first at entry 2)"),
            ("SM107", 3, 46, "Outcome `X` can never be reached: no transition leads to it"),
        ],
    )


# SM102 / SM103 initial states


def test_sm102_names_the_first_described_state():
    check(
        source(
            """
            sm_id = "m"
            states = ["A"]
            outcomes = ["DONE"]
            [state_descriptions.A]
            state_module_name = "m"
            state_class_name = "C"
            transitions = { ok = "DONE" }
            """
        ),
        # `state_descriptions` has no header of its own: the start of the file
        [("SM102", 1, 1, "No state has `initial_state = true`; mark the state the machine starts in (the first described is `A`)")],
    )


def test_sm102_without_any_state():
    check(
        'sm_id = "m"\nstates = []\noutcomes = ["DONE"]\n[state_descriptions]\n',
        [("SM102", 4, 1, "The machine describes no states, so it has no initial state")],  # and no SM107 without a start
    )


def test_sm102_silences_reachability_but_not_sm101_or_traps():
    a = S("A", 'ok = "B", odd = "QQQ"')
    b = S("B", 'ok = "B"')
    check(
        M(["A", "B", "C"], ["DONE", "TIMEOUT"], a, b, S("C", 'ok = "DONE"')),
        [
            ("SM101", 4, col(a, '"QQQ"'), "Transition `odd` of state `A` leads to `QQQ`, which is neither a state nor an outcome"),
            ("SM102", 1, 1),
            ("SM108", 5, T, "No outcome can be reached from state `B`: every transition leads back to it"),
        ],
    )


def test_sm103_each_extra_initial_is_one_problem_at_its_key():
    rows = [S("A", 'ok = "B"', True), S("B", 'ok = "C"', True), S("C", 'ok = "DONE"', True)]
    found = check(
        M(["A", "B", "C"], ["DONE"], *rows),
        [
            ("SM103", 5, col(rows[1], "initial_state"), "State `B` is marked initial, but `A` already is; a machine has one initial state"),
            ("SM103", 6, col(rows[2], "initial_state"), "State `C` is marked initial, but `A` already is; a machine has one initial state"),
        ],
    )
    assert {d.subject for d in found} == {(INITIALS, "A", "B", "C")}


def test_sm103_reachability_is_from_every_initial_state():
    # B is reached from its own initial mark: no SM106 for B or for DONE.
    rows = [S("A", 'ok = "FAILED"', True), S("B", 'ok = "DONE"', True), S("C", 'ok = "DONE"')]
    check(
        M(["A", "B", "C"], ["DONE", "FAILED"], *rows),
        [("SM103", 5, col(rows[1], "initial_state")), ("SM106", 6, T, "State `C` is unreachable from the initial states `A` and `B`")],
    )


def test_initial_state_false_is_not_initial():
    row = S("A", 'ok = "DONE"').replace('state_class_name = "C"', 'state_class_name = "C", initial_state = false')
    check(M(["A"], ["DONE"], row), [("SM102", 1, 1)])


# SM104 / SM105 names


def test_sm104_listed_without_table():
    check(
        M(["A", "B", "PLACE"], ["DONE", "FAILED"], A_B, B_DONE),
        [("SM104", 2, 21, "State `PLACE` is listed in `states` but has no `[state_descriptions.PLACE]` table")],
    )


def test_sm104_listed_twice_is_one_sm104_and_one_sm110():
    check(M(["A", "B", "X", "X"], ["DONE", "FAILED"], A_B, B_DONE), [("SM104", 2, 21), ("SM110", 2, 26)])


def test_sm104_and_sm105_of_one_typo_are_one_finding_naming_both():
    found = check(
        M(["A", "PIKC"], ["DONE"], S("A", 'ok = "PICK"', True), S("PICK", 'ok = "DONE"')),
        [
            (
                "SM104",
                2,
                16,
                "State `PIKC` is listed in `states` but has no table, and the table `[state_descriptions.PICK]` is not listed; "
                "is one of the two names misspelt?",
            )
        ],
    )
    assert found[0].subject == (STATE, "PIKC")


def test_sm104_pairs_each_described_name_once():
    found = check(
        M(["A", "PICK1", "PICK2"], ["DONE"], S("A", 'ok = "DONE"', True), S("PICK", 'ok = "DONE"')),
        [("SM104", 2, 16, HasPair := "State `PICK1` is listed in `states` but has no table, and the table `[state_descriptions.PICK]` is not listed; is one of the two names misspelt?"), ("SM104", 2, 25, "State `PICK2` is listed in `states` but has no `[state_descriptions.PICK2]` table")],
    )
    assert HasPair in [d.message for d in found]


def test_sm104_and_sm105_of_unrelated_names_are_two_findings():
    check(
        M(["A", "NAVIGATE"], ["DONE"], S("A", 'ok = "DONE"', True), S("DOCK", 'ok = "DONE"')),
        [
            ("SM104", 2, 16, "State `NAVIGATE` is listed in `states` but has no `[state_descriptions.NAVIGATE]` table"),
            ("SM105", 5, T, "State `DOCK` is described but not listed in `states`"),
        ],
    )


def test_sm104_gates_reachability_behind_it():
    # A leads to the undescribed B: where B leads is unknown, so C and DONE are not called unreachable.
    check(M(["A", "B", "C"], ["DONE"], S("A", 'ok = "B"', True), S("C", 'ok = "DONE"')), [("SM104", 2, 16)])


def test_sm104_gates_sm101_of_its_name():
    check(M(["A", "B"], ["DONE"], S("A", 'ok = "B", z = "DONE"', True)), [("SM104", 2, 16)])


def test_sm105_gets_no_graph_findings_of_its_own():
    # U is not listed: SM105 only, not also SM106 or SM108.
    check(M(["A"], ["DONE"], S("A", 'ok = "DONE"', True), S("U", 'ok = "U"')), [("SM105", 5, T)])


def test_sm105_table_header_position():
    text = source(
        """
        sm_id = "m"
        states = ["A"]
        outcomes = ["DONE"]
        [state_descriptions.A]
        state_module_name = "m"
        state_class_name = "C"
        initial_state = true
        transitions = { ok = "DONE" }
        [state_descriptions.UNDOCK]
        state_module_name = "m"
        state_class_name = "C"
        transitions = { ok = "DONE" }
        """
    )
    check(text, [("SM105", 9, 1, "State `UNDOCK` is described but not listed in `states`")])


# SM106 unreachable state


def test_sm106_each_unreachable_state_once():
    rows = [A_B, B_DONE, S("C", 'ok = "D"'), S("D", 'ok = "DONE"')]
    found = check(M(["A", "B", "C", "D"], ["DONE", "FAILED"], *rows), [("SM106", 6, T), ("SM106", 7, T)])
    assert [d.subject for d in found] == [(STATE, "C"), (STATE, "D")]


def test_sm106_a_self_loop_does_not_make_a_state_reachable():
    check(M(["A", "B", "C"], ["DONE", "FAILED"], A_B, B_DONE, S("C", 'again = "C", ok = "DONE"')), [("SM106", 6, T)])


def test_sm106_back_edges_reach_everything():
    rows = [S("A", 'ok = "B"', True), S("B", 'back = "A", ok = "C"'), S("C", 'ok = "DONE"')]
    check(M(["A", "B", "C"], ["DONE"], *rows), [])


# SM108 trap state


def test_sm108_no_transitions():
    check(
        M(["A", "B"], ["DONE"], S("A", 'ok = "B", done = "DONE"', True), S("B")),
        [("SM108", 5, T, "State `B` has no transitions, so no outcome can be reached from it")],
    )


def test_sm108_a_loop_of_two_names_the_loop():
    rows = [S("A", 'ok = "B", done = "DONE"', True), S("B", 'ok = "C"'), S("C", 'ok = "B"')]
    check(
        M(["A", "B", "C"], ["DONE"], *rows),
        [
            ("SM108", 5, T, "No outcome can be reached from state `B`: its transitions only lead to `C`"),
            ("SM108", 6, T, "No outcome can be reached from state `C`: its transitions only lead to `B`"),
        ],
    )


def test_sm108_an_undefined_target_counts_as_a_way_out():
    a = S("A", 'ok = "B", done = "DONE"', True)
    b = S("B", 'ok = "B", out = "NOWHERE"')
    check(M(["A", "B"], ["DONE"], a, b), [("SM101", 5, col(b, '"NOWHERE"'))])


def test_sm108_skips_unreachable_states():
    check(M(["A", "B", "C"], ["DONE", "FAILED"], A_B, B_DONE, S("C", 'ok = "C"')), [("SM106", 6, T)])


def test_sm108_skips_states_cut_off_by_an_undefined_target():
    a = S("A", 'ok = "BB", failed = "FAILED"', True)
    (finding,) = problems(M(["A", "B"], ["DONE", "FAILED"], a, S("B", 'ok = "B"')))
    assert finding.code == "SM101" and finding.message.endswith("`B` and the outcome `DONE` cannot be reached, which may be because of it")


def test_sm108_not_for_an_endless_machine():
    check(M(["A"], [], S("A", 'ok = "A"', True)), [("SM111", 3, 12)])


# SM109 / SM110 names


def test_sm109_state_and_outcome():
    found = check(
        M(["A", "DONE"], ["DONE", "FAILED"], S("A", 'ok = "DONE", failed = "FAILED"', True), S("DONE", 'ok = "FAILED"')),
        [("SM109", 3, 13, "`DONE` is both a state and an outcome; a transition to it is ambiguous")],
    )
    assert found[0].subject == (OUTCOME, "DONE")


def test_sm109_a_described_unlisted_state_counts_too():
    check(
        M(["A"], ["DONE", "X"], S("A", 'ok = "DONE", x = "X"', True), S("X", 'ok = "DONE"')),
        [("SM105", 5, T), ("SM109", 3, 21)],
    )


def test_sm109_once_per_name_with_sm110_for_the_copy():
    check(
        M(["A", "DONE"], ["DONE", "DONE"], S("A", 'ok = "DONE"', True), S("DONE", 'ok = "DONE"')),
        [("SM109", 3, 13), ("SM110", 3, 21), ("SM108", 4, T, "No outcome can be reached from state `A`: its transitions only lead to `DONE`"), ("SM108", 5, T)],
    )


def test_sm110_states_and_outcomes():
    found = check(
        M(["A", "B", "A"], ["DONE", "FAILED", "DONE"], A_B, B_DONE),
        [
            ("SM110", 2, 21, "`A` is listed twice in `states` (first at entry 1)"),
            ("SM110", 3, 31, "`DONE` is listed twice in `outcomes` (first at entry 1)"),
        ],
    )
    assert [d.subject for d in found] == [(STATE, "A"), (OUTCOME, "DONE")]


def test_sm110_three_copies_are_two_problems():
    check(M(["A", "B"], ["DONE", "FAILED", "DONE", "DONE"], A_B, B_DONE), [("SM110", 3, 31), ("SM110", 3, 39)])


# SM111 / SM112


def test_sm111_endless_machine():
    found = check(M(["A"], [], S("A", 'ok = "A"', True)), [("SM111", 3, 12, "The machine declares no outcomes, so it can never end")])
    assert found[0].subject == (OUTCOME,)


def test_sm112_unknown_success_outcome_with_hint():
    text = M(["A", "B"], ["DONE", "FAILED"], A_B, B_DONE).replace('outcomes = ["DONE", "FAILED"]\n', 'outcomes = ["DONE", "FAILED"]\nsuccess_outcomes = ["DONEE", "ZZZZ", "DONE"]\n')
    found = check(
        text,
        [
            ("SM112", 4, 21, "Success outcome `DONEE` is not one of the machine's `outcomes`; did you mean the outcome `DONE`?"),
            ("SM112", 4, 30, "Success outcome `ZZZZ` is not one of the machine's `outcomes`"),
        ],
    )
    assert [d.subject for d in found] == [(OUTCOME, "DONEE"), (OUTCOME, "ZZZZ")]


def test_sm112_empty_success_outcomes_is_fine():
    text = M(["A", "B"], ["DONE", "FAILED"], A_B, B_DONE).replace('outcomes = ["DONE", "FAILED"]\n', 'outcomes = ["DONE", "FAILED"]\nsuccess_outcomes = []\n')
    check(text, [])


# Schema errors gate the graph checks that depend on them


def test_a_schema_error_in_one_state_skips_the_graph_checks_but_not_names():
    bad = S("B", 'ok = "DONE"').replace('state_class_name = "C"', 'state_class_name = 3')
    check(
        M(["A", "B", "C", "C"], ["DONE"], S("A", 'ok = "B"', True), bad),
        [("SM004", 5, col(bad, "3")), ("SM104", 2, 21), ("SM110", 2, 26)],
    )


def test_a_schema_error_in_one_state_silences_unreachable_and_trap_findings():
    bad = S("B", 'ok = "B"').replace('state_class_name = "C"', 'initial_state = "no", state_class_name = "C"')
    check(M(["A", "B", "C"], ["DONE", "T"], S("A", 'ok = "DONE"', True), bad, S("C", 'ok = "C"')), [("SM004", 5, col(bad, '"no"'))])


def test_an_undefined_target_in_a_state_with_a_schema_error_still_is_sm101_without_reachability_claims():
    bad = S("B", 'ok = "NOPE"').replace('state_class_name = "C"', 'state_class_name = "C", extra = 1')
    found = check(
        M(["A", "B", "C"], ["DONE"], S("A", 'ok = "B"', True), bad, S("C", 'ok = "DONE"')),
        [("SM005", 5, col(bad, "extra")), ("SM101", 5, col(bad, '"NOPE"'), "Transition `ok` of state `B` leads to `NOPE`, which is neither a state nor an outcome")],
    )
    assert len(found) == 2


@pytest.mark.parametrize("broken", ['states = "A"', "states = [1]"])
def test_broken_states_skip_every_names_check(broken):
    text = M(["A"], ["DONE"], S("A", 'ok = "X"', True), S("Z", 'ok = "DONE"')).replace('states = ["A"]', broken)
    assert [d.code for d in problems(text)] == ["SM004"]


# Subjects, for consumers that must not decode key paths


def test_every_graph_finding_has_its_subject():
    rows = [S("A", 'ok = "B", x = "QQQQ"', True), S("B", 'ok = "B"'), S("C", 'ok = "DONE"'), S("D", 'ok = "DONE"', True)]
    text = M(["A", "B", "C", "D", "C", "NOPE"], ["DONE", "A"], *rows)
    got = subjects(text)
    assert ("SM101", (TRANSITION, "A", "x", "QQQQ")) in got
    assert ("SM103", (INITIALS, "A", "D")) in got
    assert ("SM104", (STATE, "NOPE")) in got
    assert ("SM109", (OUTCOME, "A")) in got
    assert ("SM110", (STATE, "C")) in got
    assert ("SM108", (STATE, "B")) in got
    assert all(subject for _, subject in got)


def test_sm102_subject_is_the_empty_initials():
    assert subjects(M(["A"], ["DONE"], S("A", 'ok = "DONE"'))) == [("SM102", (INITIALS,))]


def test_sm101_list_leaves_out_unlisted_states_and_outcome_names_that_are_states():
    # U is SM105 (not listed), B is both a state and an outcome (SM109): neither is named as cut off.
    a = S("A", 'ok = "CC"', True)
    rows = [a, S("B", 'ok = "DONE"'), S("C", 'ok = "B"'), S("U", 'ok = "DONE"')]
    found = check(M(["A", "B", "C"], ["DONE", "B"], *rows), [("SM101", 4, col(a, '"CC"')), ("SM105", 7, T), ("SM109", 3, 21)])
    sm101 = next(d for d in found if d.code == "SM101")
    assert sm101.message.endswith("did you mean `C`? `B`, `C` and the outcome `DONE` cannot be reached, which may be because of it")


def test_sm101_in_an_unreachable_state_names_nothing_while_a_reachable_one_does():
    a = S("A", 'ok = "BB"', True)
    c = S("C", 'ok = "DONEE"')
    found = check(M(["A", "B", "C"], ["DONE"], a, B_DONE, c), [("SM101", 4, col(a, '"BB"')), ("SM101", 6, col(c, '"DONEE"'))])
    assert found[0].message.endswith("`B`, `C` and the outcome `DONE` cannot be reached, which may be because of it")
    assert found[1].message == "Transition `ok` of state `C` leads to `DONEE`, which is neither a state nor an outcome; did you mean `DONE`?"


def test_sm108_names_every_state_of_the_loop():
    rows = [S("A", 'ok = "B", done = "DONE"', True), S("B", 'x = "C", y = "D"'), S("C", 'ok = "D"'), S("D", 'ok = "B"')]
    found = problems(M(["A", "B", "C", "D"], ["DONE"], *rows))
    assert [d.message for d in found][0] == "No outcome can be reached from state `B`: its transitions only lead to `C`, `D`"
    assert len(found) == 3


def test_sm105_sm106_sm107_subjects():
    rows = [A_B, B_DONE, S("C", 'ok = "DONE"'), S("U", 'ok = "DONE"')]
    got = subjects(M(["A", "B", "C"], ["DONE", "FAILED", "LATE"], *rows))
    assert got == [("SM107", (OUTCOME, "LATE")), ("SM106", (STATE, "C")), ("SM105", (STATE, "U"))]


def _brute_heads(state, succ, keep):
    seen, todo = {state}, [state]
    while todo:
        for nxt in succ.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return sorted(seen)[:keep]


@settings(max_examples=examples(200), deadline=None)
@given(st.dictionaries(st.sampled_from("ABCDEFGHIJKL"), st.lists(st.sampled_from("ABCDEFGHIJKL"), max_size=3), min_size=1))
def test_smallest_reachable_equals_a_search_from_every_state(graph):
    from smdl.checks.loops import smallest_reachable

    succ = {node: [n for n in targets if n in graph] for node, targets in graph.items()}
    got = smallest_reachable(list(succ), succ, 4)
    assert got == {node: _brute_heads(node, succ, 4) for node in succ}


def test_sm108_in_one_long_loop_names_the_first_states_and_counts_every_trap():
    names = [f"S{i:04d}" for i in range(3_000)]
    rows = [S(names[i], f'ok = "{names[(i + 1) % len(names)]}"', i == 0) for i in range(len(names))]
    found = problems(M(names, ["DONE"], *rows))
    assert [d.code for d in found] == ["SM107"] + ["SM108"] * len(names)
    traps = [d for d in found if d.code == "SM108"]
    assert traps[0].message == "No outcome can be reached from state `S0000`: its transitions only lead to `S0001`, `S0002`, `S0003`, `S0004`, `S0005`, …"
    assert traps[3].message == "No outcome can be reached from state `S0003`: its transitions only lead to `S0000`, `S0001`, `S0002`, `S0004`, `S0005`, …"
