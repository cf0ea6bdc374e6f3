"""Rule tests for SM001-SM005 (reading, TOML syntax, schema): many small cases, exact problems."""

from __future__ import annotations

import pytest
from rulecase import M, S, check, problems

A = S("A", 'ok = "DONE"', True)


def col(text: str, fragment: str, line: int = 4) -> int:
    """1-based column of ``fragment`` in line ``line`` of ``text`` (the state's row by default)."""
    return text.splitlines()[line - 1].index(fragment) + 1


def _with(row_from, row_to, text=None):
    text = text or M(["A"], ["DONE"], A)
    assert row_from in text
    return text.replace(row_from, row_to)


# SM001 unreadable or not UTF-8


def test_sm001_not_utf8(tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes(b'sm_id = "caf\xe9"\n')
    check(None, [("SM001", 1, 13, "File is not UTF-8 text: byte 0xE9 at offset 12 cannot be decoded")], path=path)


def test_sm001_missing_file(tmp_path):
    (finding,) = problems(None, path=tmp_path / "absent.toml")
    assert finding.code == "SM001"


def test_a_bom_is_accepted(tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes(b"\xef\xbb\xbf" + M(["A"], ["DONE"], A).encode())
    check(None, [], path=path)


# SM002 TOML syntax


@pytest.mark.parametrize(
    "text, line, column",
    [
        ('sm_id = "a\n', 1, 11),
        ("sm_id = \n", 1, 9),
        ('sm_id = "a"\nsm_id = "b"\n', 2, 12),
        ("[a]\nx = 1\n[a]\n", 3, 3),
        ("states = [1,,2]\n", 1, 13),
    ],
)
def test_sm002_syntax_errors_are_one_problem_at_their_place(text, line, column):
    (finding,) = problems(text)
    assert (finding.code, finding.line, finding.column) == ("SM002", line, column)
    assert finding.message[0].isupper() and not finding.message.endswith(".")


# SM003 missing key


def test_sm003_top_level_keys_each():
    check(
        'sm_id = "m"\n',
        [
            ("SM003", 1, 1, "Missing required key `states` in the top level of the file"),
            ("SM003", 1, 1, "Missing required key `outcomes` in the top level of the file"),
            ("SM003", 1, 1, "Missing required key `state_descriptions` in the top level of the file"),
        ],
    )


def test_sm003_state_keys_point_at_the_table():
    text = 'sm_id = "m"\nstates = ["A"]\noutcomes = ["DONE"]\n[state_descriptions.A]\ninitial_state = true\n'
    check(
        text,
        [
            ("SM003", 4, 1, "Missing required key `state_module_name` in table `state_descriptions.A`"),
            ("SM003", 4, 1, "Missing required key `state_class_name` in table `state_descriptions.A`"),
            ("SM003", 4, 1, "Missing required key `transitions` in table `state_descriptions.A`"),
        ],
    )


def test_sm003_a_misspelt_required_key_is_sm005_only():
    text = _with("transitions = ", "trasitions = ")
    check(text, [("SM005", 4, col(text, "trasitions"), "Unknown key `trasitions` in table `state_descriptions.A`; did you mean `transitions`?")])


def test_sm003_silences_names_and_graph_checks():
    # No `outcomes`: every names check and every graph check depending on names is skipped.
    text = 'sm_id = "m"\nstates = ["A", "A"]\n' + A.replace('"DONE"', '"NOWHERE"') + "\n"
    check(text, [("SM003", 1, 1, "Missing required key `outcomes` in the top level of the file")])


# SM004 wrong type or form


@pytest.mark.parametrize(
    "old, new, column, message",
    [
        ("initial_state = true", 'initial_state = "yes"', '"yes"', '`state_descriptions.A.initial_state` must be a boolean (`true` or `false`), not the string `yes`'),
        ('state_class_name = "C"', "state_class_name = 7", "7, ", "`state_descriptions.A.state_class_name` must be a string, not an integer"),
        ('state_class_name = "C"', 'state_class_name = "a b"', '"a b"', "`state_descriptions.A.state_class_name` must be a Python class name such as `MoveBase`, not `a b`"),
        ('state_module_name = "m"', 'state_module_name = "m. n"', '"m. n"', "`state_descriptions.A.state_module_name` must be a dotted Python module name such as `pkg.module` (no spaces or line breaks), not `m. n`"),
        ('state_module_name = "m"', 'state_module_name = "m\\n"', '"m\\n"', "`state_descriptions.A.state_module_name` must be a dotted Python module name such as `pkg.module` (no spaces or line breaks), not `m\\n`"),
        ('ok = "DONE"', 'ok = ""', '""', "`state_descriptions.A.transitions.ok` must not be empty"),
        ('ok = "DONE"', "ok = 1", "1 }", "`state_descriptions.A.transitions.ok` must be a string, not an integer"),
        ('ok = "DONE"', '"" = "DONE"', '"" =', "Empty key in table `state_descriptions.A.transitions`: an outcome name must not be empty"),
        ("transitions = { ok = \"DONE\" }", 'transitions = ["DONE"]', '["DONE"]', "`state_descriptions.A.transitions` must be a table, not an array"),
    ],
)
def test_sm004_in_a_state(old, new, column, message):
    text = _with(old, new)
    check(text, [("SM004", 4, col(text, column), message)])


@pytest.mark.parametrize(
    "old, new, line, column, message",
    [
        ('sm_id = "m"', 'sm_id = ""', 1, 9, "`sm_id` must not be empty"),
        ('sm_id = "m"', "sm_id = 1", 1, 9, "`sm_id` must be a string, not an integer"),
        ('states = ["A"]', 'states = "A"', 2, 10, "`states` must be an array, not the string `A`"),
        ('states = ["A"]', 'states = ["A", ""]', 2, 16, "`states[1]` must not be empty"),
        ('outcomes = ["DONE"]', "outcomes = [true]", 3, 13, "`outcomes[0]` must be a string, not a boolean"),
        ('outcomes = ["DONE"]', 'outcomes = ["DONE"]\narguments = 3', 4, 13, "`arguments` must be a table, not an integer"),
    ],
)
def test_sm004_at_the_top(old, new, line, column, message):
    check(_with(old, new), [("SM004", line, column, message)])


def test_sm004_every_bad_value_once():
    text = _with('state_class_name = "C"', 'state_class_name = 7, initial_state = 1').replace(", initial_state = true", "")
    found = check(text, [("SM004", 4, col(text, "7,")), ("SM004", 4, col(text, "1, t"))])
    assert len({d.message for d in found}) == 2


def test_sm004_an_empty_state_name_is_no_state():
    text = M(["A"], ["DONE"], A, 'state_descriptions."" = { state_module_name = "m", state_class_name = "C", transitions = { ok = "DONE" } }')
    check(text, [("SM004", 5, 20, "Empty key in table `state_descriptions`: a state name must not be empty")])


# SM005 unknown key


def test_sm005_top_level_with_hint():
    check(_with('sm_id = "m"', 'sm_id = "m"\nstate = ["A"]'), [("SM005", 2, 1, "Unknown key `state` at the top level; did you mean `states`?")])


def test_sm005_in_a_state_without_hint_says_where_arguments_go():
    check(
        _with('state_class_name = "C"', 'state_class_name = "C", timeout = 3'),
        [("SM005", 4, 75, "Unknown key `timeout` in table `state_descriptions.A`; arguments of a state go in `[state_descriptions.A.arguments]`")],
    )


def test_sm005_each_unknown_key():
    text = _with('state_class_name = "C"', 'state_class_name = "C", initial_sate = true, zz = 1')
    check(
        text,
        [
            ("SM005", 4, col(text, "initial_sate"), "Unknown key `initial_sate` in table `state_descriptions.A`; did you mean `initial_state`?"),
            ("SM005", 4, col(text, "zz"), "Unknown key `zz` in table `state_descriptions.A`; arguments of a state go in `[state_descriptions.A.arguments]`"),
        ],
    )


def test_sm005_skips_graph_checks_of_that_state():
    # A misspelt initial_state (SM005) must not also give SM102.
    text = _with("initial_state = true", "initial_sate = true")
    assert [d.code for d in problems(text)] == ["SM005"]


def test_arguments_take_any_keys_and_values():
    text = _with('state_class_name = "C"', 'state_class_name = "C", arguments = { x = 1, "" = [1, { y = 2 }] }')
    check(text + "[arguments]\nanything = 1970-01-01\n", [])
