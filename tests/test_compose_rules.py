"""Composition checks SM113-SM127, and SM1xx through composites: many small cases.

Each case is a set of files (the first is validated) and the exact findings expected
in every file: ``(file, code, line, column, message part)``.
"""

from __future__ import annotations

import textwrap

import pytest

from smdl.compose import validate

SUB = """\
sm_id = "sub"
states = ["X"]
outcomes = ["OK", "FAIL"]
[parameters]
speed = 0.5
[state_descriptions.X]
state_module_name = "m.x"
state_class_name = "X"
initial_state = true
transitions = { ok = "OK", fail = "FAIL" }
arguments = { v = { param = "speed" } }
"""

PARENT = """\
sm_id = "parent"
states = ["A", "B", "C"]
outcomes = ["DONE", "FAILED"]
[state_descriptions.A]
state_module_name = "m.a"
state_class_name = "A"
initial_state = true
transitions = { ok = "B", fail = "FAILED" }
[state_descriptions.B]
state_module_name = "m.b"
state_class_name = "B"
transitions = { ok = "C", fail = "FAILED" }
[state_descriptions.C]
state_module_name = "m.c"
state_class_name = "C"
transitions = { ok = "DONE", fail = "FAILED" }
arguments = { object = "bottle" }
"""


LIB = """\
[machines.m]
states = ["X"]
outcomes = ["OK", "FAIL"]
[machines.m.state_descriptions.X]
state_module_name = "m.x"
state_class_name = "X"
initial_state = true
transitions = { ok = "OK", fail = "FAIL" }
"""


def cyc(machine):
    """A machine with the outcomes OK and FAIL whose one state runs ``machine``."""
    return use(machine, '{ OK = "OK", FAIL = "FAIL" }').replace('outcomes = ["DONE", "FAILED"]', 'outcomes = ["OK", "FAIL"]')


def root(states, body):
    names = ", ".join(f'"{s}"' for s in states)
    return f'sm_id = "root"\nstates = [{names}]\noutcomes = ["DONE", "FAILED"]\n' + textwrap.dedent(body)


def use(machine, transitions='{ OK = "DONE", FAIL = "FAILED" }', extra=""):
    return root(["S"], f'[state_descriptions.S]\nmachine = "{machine}"\ninitial_state = true\ntransitions = {transitions}\n{extra}')


CONC = """\
[state_descriptions.P]
initial_state = true
transitions = {transitions}
[state_descriptions.P.concurrence]
default_outcome = "failed"
{preempt}
[state_descriptions.P.concurrence.branches.ONE]
machine = "sub.toml"
[state_descriptions.P.concurrence.branches.TWO]
state_module_name = "m.t"
state_class_name = "T"
[state_descriptions.P.concurrence.outcome_map]
"""


def conc(entries, transitions='{ done = "DONE", failed = "FAILED" }', preempt=""):
    return root(["P"], CONC.format(transitions=transitions, preempt=preempt) + entries)


CASES = {
    # --- clean composites -------------------------------------------------------------------
    "machine state": ({"r.toml": use("sub.toml"), "sub.toml": SUB}, []),
    "named machine": ({"r.toml": use("#m") + "[machines.m]\n" + SUB.replace('sm_id = "sub"\n', "").replace("[parameters]", "[machines.m.parameters]").replace("[state_descriptions.X]", "[machines.m.state_descriptions.X]")}, []),
    "file#name": ({"r.toml": use("lib.toml#m"), "lib.toml": "[machines.m]\n" + SUB.replace('sm_id = "sub"\n', "").replace("[parameters]", "[machines.m.parameters]").replace("[state_descriptions.X]", "[machines.m.state_descriptions.X]")}, []),
    "concurrence": ({"r.toml": conc('done = { ONE = "OK", TWO = "done" }\n'), "sub.toml": SUB}, []),
    # --- SM113 ----------------------------------------------------------------------------------
    "missing file": ({"r.toml": use("nope.toml")}, [("r.toml", "SM113", 5, 11, "does not exist")]),
    "missing #name": ({"r.toml": use("sub.toml#mm"), "sub.toml": SUB + LIB}, [("r.toml", "SM113", 5, 11, "did you mean the machine `m`")]),
    "directory": ({"r.toml": use("d"), "d/x.toml": SUB}, [("r.toml", "SM113", 5, 11, "is a directory")]),
    "not TOML": ({"r.toml": use("x.toml"), "x.toml": "this is = = not toml"}, [("r.toml", "SM113", 5, 11, "is not valid TOML")]),
    "yaml file": ({"r.toml": use("x.yaml"), "x.yaml": "sm_id: x\n"}, [("r.toml", "SM113", 5, 11, "only TOML specs")]),
    "not a spec": ({"r.toml": use("x.toml"), "x.toml": "[tool.x]\na = 1\n"}, [("r.toml", "SM113", 5, 11, "neither a spec nor a library")]),
    "library root": ({"r.toml": use("lib.toml"), "lib.toml": LIB}, [("r.toml", "SM113", 5, 11, "library without a root machine")]),
    "up two levels": ({"a/b/r.toml": use("../../sub.toml"), "sub.toml": SUB, "pyproject.toml": ""}, []),  # in the repository
    "up out of the repository": ({"a/b/r.toml": use("../../sub.toml"), "sub.toml": SUB, "a/.git": ""},
                                 [("a/b/r.toml", "SM113", 5, 11, "is outside")]),
    "up with no repository root: the spec's folder": ({"a/b/r.toml": use("../../sub.toml"), "sub.toml": SUB},
                                                      [("a/b/r.toml", "SM113", 5, 11, "the folder references must stay in")]),
    "a link out of the repository": ({"a/r.toml": use("link.toml"), "sub.toml": SUB, "a/pyproject.toml": ""},
                                     [("a/r.toml", "SM113", 5, 11, "is outside")]),
    "broken ref: no SM119/SM120": ({"r.toml": use("nope.toml", '{ WHATEVER = "DONE" }')}, [("r.toml", "SM107", 3, 21, "`FAILED`"), ("r.toml", "SM113", 5, 11, "")]),
    "extends broken": ({"r.toml": 'extends = "nope.toml"\nsm_id = "r"\n'}, [("r.toml", "SM113", 1, 11, "does not exist")]),
    # --- SM114 ----------------------------------------------------------------------------------
    "self file": ({"r.toml": use("r.toml")}, [("r.toml", "SM114", 5, 11, "`r.toml` → `r.toml`")]),
    "extends self": ({"r.toml": 'extends = "r.toml"\nsm_id = "r"\n'}, [("r.toml", "SM114", 1, 11, "extends")]),
    "two files": (
        {"r.toml": use("a.toml"), "a.toml": cyc("b.toml"), "b.toml": cyc("a.toml")},
        [("b.toml", "SM114", 5, 11, "`a.toml` → `b.toml` → `a.toml`")],
    ),
    "extends and machine mixed": (
        {"r.toml": use("#a") + '[machines.a]\nextends = "#b"\n[machines.b]\nstates = ["S"]\noutcomes = ["OK", "FAIL"]\n[machines.b.state_descriptions.S]\nmachine = "#a"\ninitial_state = true\ntransitions = { OK = "OK", FAIL = "FAIL" }\n'},
        [("r.toml", "SM114", 14, 11, "`r.toml#a` → `r.toml#b` → `r.toml#a`")],
    ),
    # --- SM115-SM117 ----------------------------------------------------------------------------
    "remove without extends": ({"r.toml": use("sub.toml").replace('states = ["S"]', 'states = ["S", "A"]') + '[state_descriptions.A]\nremove = true\n', "sub.toml": SUB}, [("r.toml", "SM115", 9, 1, "add `extends`")]),
    "remove false is SM004 only": ({"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.B]\nremove = false\n', "p.toml": PARENT}, [("r.toml", "SM004", 4, 10, "can only be `true`")]),
    "remove unknown": ({"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.Z]\nremove = true\n', "p.toml": PARENT}, [("r.toml", "SM115", 4, 1, "no such state")]),
    "remove with keys": ({"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.C]\nremove = true\narguments = {}\n[state_descriptions.B.transitions]\nok="DONE"\n', "p.toml": PARENT}, [("r.toml", "SM116", 5, 1, "`arguments`")]),
    "dangling inherited": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.C]\nremove = true\n', "p.toml": PARENT},
        [("r.toml", "SM117", 4, 1, "leads to `C`")],  # no SM106/SM107 behind it
    ),
    "dangling own, fixed by override": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.C]\nremove = true\n[state_descriptions.B]\ntransitions = { ok = "DONE" }\n', "p.toml": PARENT},
        [],
    ),
    "replace keeps nothing inherited": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.C]\nreplace = true\nstate_module_name = "m.d"\nstate_class_name = "D"\ntransitions = { ok = "DONE" }\n', "p.toml": PARENT},
        [],
    ),
    "replace incomplete": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.C]\nreplace = true\nstate_module_name = "m.d"\n', "p.toml": PARENT},
        [("r.toml", "SM003", 3, 1, "`state_class_name`"), ("r.toml", "SM003", 3, 1, "`transitions`")],
    ),
    "removed initial": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.A]\nremove = true\n', "p.toml": PARENT},
        [("r.toml", "SM102", 4, 1, "initial state `A` is removed here")],
    ),
    "child new state not listed": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n[state_descriptions.D]\nstate_module_name = "m.d"\nstate_class_name = "D"\ntransitions = { ok = "DONE" }\n', "p.toml": PARENT},
        [("r.toml", "SM105", 3, 1, "`D`")],
    ),
    "child sm_id required": ({"r.toml": 'extends = "p.toml"\n', "p.toml": PARENT}, [("r.toml", "SM003", 1, 1, "`sm_id`")]),
    "parent finding not repeated": (
        {"r.toml": 'extends = "p.toml"\nsm_id = "r"\n', "p.toml": PARENT.replace('outcomes = ["DONE", "FAILED"]', 'outcomes = ["DONE", "FAILED", "NEVER"]')},
        [("p.toml", "SM107", 3, 31, "`NEVER`")],
    ),
    # --- SM118-SM121 ----------------------------------------------------------------------------
    "two bodies": ({"r.toml": use("sub.toml", extra='state_module_name = "m.s"\n'), "sub.toml": SUB}, [("r.toml", "SM118", 4, 1, "a class and a `machine`")]),
    "unmapped": ({"r.toml": use("sub.toml", '{ OK = "DONE" }'), "sub.toml": SUB}, [("r.toml", "SM107", 3, 21, "`FAILED`"), ("r.toml", "SM119", 4, 1, "`FAIL`")]),
    "not an outcome": ({"r.toml": use("sub.toml", '{ OK = "DONE", FAIL = "FAILED", ok = "DONE" }'), "sub.toml": SUB}, [("r.toml", "SM120", 7, 47, "not an outcome of its machine `sub`")]),
    "not a parameter": ({"r.toml": use("sub.toml", extra="arguments = { sped = 1 }\n"), "sub.toml": SUB}, [("r.toml", "SM121", 8, 15, "`speed`")]),
    "no parameters at all": ({"r.toml": use("sub.toml", extra="arguments = { a = 1 }\n"), "sub.toml": SUB.replace("[parameters]\nspeed = 0.5\n", "").replace('{ param = "speed" }', "1")}, [("r.toml", "SM121", 8, 15, "declares no `[parameters]`")]),
    # --- SM122/SM123 ----------------------------------------------------------------------------
    "undeclared param": ({"r.toml": SUB.replace('param = "speed"', 'param = "sped"')}, [("r.toml", "SM122", 11, 29, "did you mean the parameter `speed`")]),  # one typo, one finding
    "undeclared param, nothing close": ({"r.toml": SUB.replace('param = "speed"', 'param = "qz"')}, [("r.toml", "SM122", 11, 29, "`qz`"), ("r.toml", "SM123", 5, 1, "`speed`")]),
    "param without [parameters] is a table": ({"r.toml": SUB.replace("[parameters]\nspeed = 0.5\n", "")}, []),
    "param nested in arrays": ({"r.toml": SUB.replace('{ v = { param = "speed" } }', '{ v = [1, { deep = [{ param = "x" }] }], w = { param = "speed" } }')}, [("r.toml", "SM122", 11, 43, "`x`")]),
    # --- SM124-SM127 ----------------------------------------------------------------------------
    "no branches": ({"r.toml": root(["P"], '[state_descriptions.P]\ninitial_state = true\ntransitions = { failed = "FAILED", x = "DONE" }\n[state_descriptions.P.concurrence]\ndefault_outcome = "failed"\n')}, [("r.toml", "SM124", 7, 1, "no branches")]),
    "entry names no branch": ({"r.toml": conc('done = { ONE = "OK", THREE = "done" }\n'), "sub.toml": SUB}, [("r.toml", "SM125", 16, 22, "`THREE`")]),
    "empty entry": ({"r.toml": conc("done = {}\n"), "sub.toml": SUB}, [("r.toml", "SM125", 16, 1, "names no branch")]),
    "unknown branch outcome": ({"r.toml": conc('done = { ONE = ["OK", "KO"] }\n'), "sub.toml": SUB}, [("r.toml", "SM126", 16, 23, "`KO`")]),
    "shadowed entry": (
        {"r.toml": conc('done = { ONE = "OK" }\nboth = { ONE = "OK", TWO = "x" }\n', '{ done = "DONE", both = "DONE", failed = "FAILED" }'), "sub.toml": SUB},
        [("r.toml", "SM127", 17, 1, "earlier entry `done`")],
    ),
    "unreachable branch outcome": (
        {"r.toml": conc('done = { ONE = "FAIL" }\n'), "sub.toml": SUB.replace('fail = "FAIL"', 'fail = "OK"')},
        [("r.toml", "SM107", 3, 13, "`DONE`"), ("sub.toml", "SM107", 3, 19, "`FAIL`"), ("r.toml", "SM127", 16, 1, "can never end with")],
    ),
    "concurrence transitions": (
        {"r.toml": conc('done = { ONE = "OK" }\n', '{ done = "DONE", fail = "FAILED" }'), "sub.toml": SUB},
        [("r.toml", "SM119", 4, 1, "`failed`"), ("r.toml", "SM120", 6, 32, "did you mean the outcome `failed`")],
    ),
    "branch with transitions": ({"r.toml": conc('done = { ONE = "OK" }\n').replace('[state_descriptions.P.concurrence.branches.TWO]\n', '[state_descriptions.P.concurrence.branches.TWO]\ntransitions = {}\n'), "sub.toml": SUB}, [("r.toml", "SM005", 13, 1, "`transitions`")]),
    # --- reachability through composites --------------------------------------------------------
    "sub-machine never ends: trap": (
        {"r.toml": use("sub.toml"), "sub.toml": SUB.replace('{ ok = "OK", fail = "FAIL" }', '{ ok = "X", fail = "X" }')},
        [("r.toml", "SM107", 3, 13, "`DONE`"), ("r.toml", "SM107", 3, 21, "`FAILED`"), ("r.toml", "SM108", 4, 1, "can never reach any of its outcomes"), ("sub.toml", "SM107", 3, 13, "`OK`"), ("sub.toml", "SM107", 3, 19, "`FAIL`"), ("sub.toml", "SM108", 6, 1, "")],
    ),
    "dead sub-outcome: unreachable state": (
        {"r.toml": root(["S", "T"], '[state_descriptions.S]\nmachine = "sub.toml"\ninitial_state = true\ntransitions = { OK = "DONE", FAIL = "T" }\n[state_descriptions.T]\nstate_module_name = "m.t"\nstate_class_name = "T"\ntransitions = { ok = "FAILED" }\n'), "sub.toml": SUB.replace('fail = "FAIL"', 'fail = "OK"')},
        [("r.toml", "SM106", 8, 1, "only outcome `FAIL` of `S`"), ("r.toml", "SM107", 3, 21, "only unreachable states"), ("sub.toml", "SM107", 3, 19, "`FAIL`")],
    ),
    "never concurrence with a dead branch": (
        {"r.toml": conc('done = { TWO = "x" }\n', '{ done = "DONE", failed = "FAILED" }'), "sub.toml": SUB.replace('{ ok = "OK", fail = "FAIL" }', '{ ok = "X" }')},
        [("r.toml", "SM107", 3, 13, ""), ("r.toml", "SM107", 3, 21, ""), ("r.toml", "SM108", 4, 1, "concurrence can never decide"), ("sub.toml", "SM107", 3, 13, ""), ("sub.toml", "SM107", 3, 19, ""), ("sub.toml", "SM108", 6, 1, "")],
    ),
    "on_decision decides without the dead branch": (
        {"r.toml": conc('done = { TWO = "x" }\n', '{ done = "DONE", failed = "FAILED" }', 'preempt = "on_decision"'), "sub.toml": SUB.replace('{ ok = "OK", fail = "FAIL" }', '{ ok = "X" }')},
        [("r.toml", "SM107", 3, 21, "`FAILED`"), ("sub.toml", "SM107", 3, 13, ""), ("sub.toml", "SM107", 3, 19, ""), ("sub.toml", "SM108", 6, 1, "")],
    ),
}


def run_case(tmp_path, files):
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    if "a/r.toml" in files and "sub.toml" in files:
        (tmp_path / "a" / "link.toml").symlink_to(tmp_path / "sub.toml")  # followed: the target is judged
    first = next(iter(files))
    results = validate(str(tmp_path / first))
    found = []
    for result in results:
        rel = str(result.path).replace(str(tmp_path) + "/", "")
        for d in result.diagnostics:
            found.append((rel, d.code, d.line, d.column, d.message))
    return results, sorted(found)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_composition_case(tmp_path, case):
    files, expected = CASES[case]
    _, found = run_case(tmp_path, files)
    assert [f[:4] for f in found] == sorted(e[:4] for e in expected), found
    for (_, _, _, _, message), (_, _, _, _, part) in zip(found, sorted(expected), strict=True):
        assert part in message


def test_a_referenced_file_is_reported_once_with_the_use_as_related(tmp_path):
    bad_sub = SUB.replace('outcomes = ["OK", "FAIL"]', 'outcomes = ["OK", "FAIL", "NEVER"]')
    two_uses = root(["S", "T"], '[state_descriptions.S]\nmachine = "sub.toml"\ninitial_state = true\ntransitions = { OK = "T", FAIL = "FAILED", NEVER = "DONE" }\n[state_descriptions.T]\nmachine = "sub.toml"\ntransitions = { OK = "DONE", FAIL = "FAILED", NEVER = "DONE" }\n')
    results, found = run_case(tmp_path, {"r.toml": two_uses, "sub.toml": bad_sub})
    assert [f[:4] for f in found] == [("sub.toml", "SM107", 3, 27)]
    (sub,) = [r for r in results if r.path.endswith("sub.toml")]
    assert sub.diagnostics[0].related[0][1:3] == (5, 11)  # the first `machine = "sub.toml"`


def test_findings_inside_named_and_inline_machines_are_at_their_own_lines(tmp_path):
    text = use("#m") + (
        '[machines.m]\nstates = ["X", "Y"]\noutcomes = ["OK", "FAIL"]\n'
        '[machines.m.state_descriptions.X]\nstate_module_name = "m.x"\nstate_class_name = "X"\ninitial_state = true\n'
        'transitions = { ok = "OK", fail = "FAIL", odd = "Z" }\n'
        '[machines.m.state_descriptions.Y]\ninitial_state = false\n'
        '[machines.m.state_descriptions.Y.machine]\nstates = ["I"]\noutcomes = ["E"]\n'
        '[machines.m.state_descriptions.Y.machine.state_descriptions.I]\nstate_module_name = "m.i"\nstate_class_name = "I"\n'
        'transitions = { e = "E" }\n'
    )
    _, found = run_case(tmp_path, {"r.toml": text})
    assert [f[:4] for f in found] == [
        ("r.toml", "SM003", 16, 1),  # Y has a body but no transitions (schema)
        ("r.toml", "SM101", 15, 49),  # X.odd -> Z
        ("r.toml", "SM102", 21, 42),  # the inline machine has no initial state: at its `state_descriptions`
    ]


def test_reading_each_file_once(tmp_path, monkeypatch):
    from smdl.language import read

    calls = []
    original = read.read_bytes
    monkeypatch.setattr(read, "read_bytes", lambda path: calls.append(path) or original(path))
    files = {"r.toml": root(["S", "T"], '[state_descriptions.S]\nmachine = "sub.toml"\ninitial_state = true\ntransitions = { OK = "T", FAIL = "FAILED" }\n[state_descriptions.T]\nmachine = "./sub.toml"\ntransitions = { OK = "DONE", FAIL = "FAILED" }\n'), "sub.toml": SUB}
    run_case(tmp_path, files)
    assert [p.rsplit("/", 1)[-1] for p in calls] == ["r.toml", "sub.toml"]


# The good counterpart of each new code's bad example: a clean example that uses the feature.
GOOD = {
    "SM113": ("pick_and_place.toml", 'machine = "pick.toml"'),
    "SM114": ("in_file_extends.toml", 'extends = "#pick"'),
    "SM115": ("pick_bottle_lucy.toml", "remove = true"),
    "SM116": ("pick_bottle_lucy.toml", "remove = true"),
    "SM117": ("pick_bottle_lucy.toml", 'transitions = { succeeded = "GRASP_OBJECT" }'),
    "SM118": ("inline_nested.toml", "[state_descriptions.PICK.machine]"),
    "SM119": ("pick_and_place.toml", 'NOTHING_TO_PICK = "DONE"'),
    "SM120": ("move_while_scanning.toml", 'transitions = { found = "PICK"'),
    "SM121": ("pick_and_place.toml", 'arguments = { surface = "table", number_of_retries = 5 }'),
    "SM122": ("pick.toml", '{ param = "surface" }'),
    "SM123": ("scan.toml", '{ param = "object_class" }'),
    "SM124": ("move_while_scanning.toml", "concurrence.branches.MOVE]"),
    "SM125": ("move_while_scanning.toml", 'found   = { SCAN = "OBJECT_FOUND" }'),
    "SM126": ("move_while_scanning.toml", 'SCAN = "OBJECT_FOUND"'),
    "SM127": ("move_while_scanning.toml", 'arrived = { MOVE = "succeeded" }'),
}


def test_every_new_code_has_a_clean_good_example():
    from conftest import EXAMPLES

    from smdl.rules import all_rules

    assert set(GOOD) == {r.code for r in all_rules() if "SM113" <= r.code <= "SM127"}
    for code, (name, used) in GOOD.items():
        path = EXAMPLES / "composition" / name
        assert used in path.read_text(encoding="utf-8"), code
        assert [d for r in validate(str(path)) for d in r.diagnostics] == [], code


def test_the_parts_the_bad_examples_reference_are_clean():
    """A bad example's finding must be its own: the files it references have none."""
    from conftest import EXAMPLES

    parts = sorted((EXAMPLES / "invalid" / "parts").glob("*.toml"))
    assert parts
    for path in parts:
        assert [d for r in validate(str(path)) for d in r.diagnostics] == [], path.name
