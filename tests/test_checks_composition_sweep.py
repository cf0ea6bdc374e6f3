"""SM113 and SM118-SM127 in every kind of machine body: the same small cases, each placed
in a referenced file, a `#named` machine, an inline machine, a machine branch of a
concurrence (so a concurrence in the case is one inside a machine inside a
concurrence) and an `extends` child. Each expected finding is (code, a text that
marks its line, the text its column starts at), so one case checks exact positions
in every placement.
"""

from __future__ import annotations

import pytest
from test_compose_rules import SUB, root, run_case, use

LEAF_X = """\
[{p}state_descriptions.X]
state_module_name = "m.x"
state_class_name = "X"
initial_state = true
transitions = { ok = "OK", fail = "FAIL" }
"""

BASE = 'sm_id = "base"\nstates = ["X"]\noutcomes = ["OK", "FAIL"]\n' + LEAF_X.replace("{p}", "")


def body(p, payload, parameters=""):
    """A machine body at table prefix ``p`` (``""`` for a file root): outcomes OK and FAIL."""
    head = f"[{p[:-1]}]\n" if p else ""
    params = f"[{p}parameters]\n{parameters}\n" if parameters else ""
    return head + 'states = ["X"]\noutcomes = ["OK", "FAIL"]\n' + params + payload.replace("{p}", p)


def _file(payload, parameters):
    return {"r.toml": use("sub.toml"), "sub.toml": 'sm_id = "sub"\n' + body("", payload, parameters)}, "sub.toml"


def _named(payload, parameters):
    return {"r.toml": use("#m", '{ OK = "DONE", FAIL = "FAILED" }') + body("machines.m.", payload, parameters)}, "r.toml"


def _inline(payload, parameters):
    text = root(["S"], '[state_descriptions.S]\ninitial_state = true\ntransitions = { OK = "DONE", FAIL = "FAILED" }\n')
    return {"r.toml": text + body("state_descriptions.S.machine.", payload, parameters)}, "r.toml"


def _branch(payload, parameters):
    text = root(["P"], (
        '[state_descriptions.P]\ninitial_state = true\ntransitions = { done = "DONE", failed = "FAILED" }\n'
        '[state_descriptions.P.concurrence]\ndefault_outcome = "failed"\n'
        '[state_descriptions.P.concurrence.outcome_map]\ndone = { ONE = "OK" }\n'
    ))
    return {"r.toml": text + body("state_descriptions.P.concurrence.branches.ONE.machine.", payload, parameters)}, "r.toml"


def _child(payload, parameters):
    """The child replaces the parent's leaf `X` whole (merged, a leaf's transitions would stay)."""
    payload = payload.replace("[{p}state_descriptions.X]\n", "[{p}state_descriptions.X]\nreplace = true\n", 1)
    return {"r.toml": 'extends = "base.toml"\nsm_id = "child"\n' + body("", payload, parameters), "base.toml": BASE}, "r.toml"


PLACES = {"file": _file, "named": _named, "inline": _inline, "machine branch": _branch, "extends child": _child}

MACHINE_X = """\
[{p}state_descriptions.X]
machine = "sub2.toml"
initial_state = true
transitions = TRANSITIONS
"""


def machine_x(transitions='{ OK = "OK", FAIL = "FAIL" }', extra=""):
    return MACHINE_X.replace("TRANSITIONS", transitions) + extra


CONC_X = """\
[{p}state_descriptions.X]
initial_state = true
transitions = { ok = "OK", failed = "FAIL" }
[{p}state_descriptions.X.concurrence]
default_outcome = "failed"
[{p}state_descriptions.X.concurrence.branches.LEAF]
state_module_name = "m.l"
state_class_name = "L"
LEAF_ARGUMENTS
[{p}state_descriptions.X.concurrence.branches.SUB]
machine = "sub2.toml"
[{p}state_descriptions.X.concurrence.branches.INNER.concurrence]
default_outcome = "no"
[{p}state_descriptions.X.concurrence.branches.INNER.concurrence.branches.A]
state_module_name = "m.a"
state_class_name = "A"
INNER_ARGUMENTS
[{p}state_descriptions.X.concurrence.branches.INNER.concurrence.outcome_map]
yes = { A = "done" }
[{p}state_descriptions.X.concurrence.outcome_map]
ENTRIES
"""


def conc_x(entries='ok = { LEAF = "done", SUB = "OK", INNER = "yes" }', leaf_arguments="", inner_arguments="", transitions=None):
    text = CONC_X.replace("ENTRIES", entries).replace("LEAF_ARGUMENTS", leaf_arguments).replace("INNER_ARGUMENTS", inner_arguments)
    if transitions is not None:
        text = text.replace('transitions = { ok = "OK", failed = "FAIL" }', f"transitions = {transitions}")
    return text


OUTCOMES = 'outcomes = ["OK", "FAIL"]'

# name: (payload, [parameters] lines, [(code, line marker, column marker)])
CASES = {
    "clean leaf": (LEAF_X, "", []),
    "clean machine state": (machine_x(), "", []),
    "clean concurrence": (conc_x(), "", []),
    "SM113 missing file": (machine_x().replace("sub2.toml", "nope.toml"), "", [("SM113", 'machine = "nope.toml"', '"nope.toml"')]),
    "SM118 two bodies": (machine_x(extra='state_module_name = "m.x"\n'), "", [("SM118", "state_descriptions.X]", "[")]),
    "SM118 branch with two bodies": (
        conc_x().replace('machine = "sub2.toml"\n', 'machine = "sub2.toml"\nstate_module_name = "m.s"\n'), "",
        [("SM118", "branches.SUB]", "[")],
    ),
    "SM119 unmapped": (machine_x('{ OK = "OK" }'), "", [("SM107", OUTCOMES, '"FAIL"'), ("SM119", "state_descriptions.X]", "[")]),
    "SM119 concurrence unmapped": (conc_x(transitions='{ ok = "OK" }'), "", [("SM107", OUTCOMES, '"FAIL"'), ("SM119", "state_descriptions.X]", "[")]),
    "SM120 not an outcome": (machine_x('{ OK = "OK", FAIL = "FAIL", ok = "OK" }'), "", [("SM120", "FAIL = \"FAIL\", ok", "ok =")]),
    "SM120 concurrence": (conc_x(transitions='{ ok = "OK", failed = "FAIL", fail = "FAIL" }'), "", [("SM120", "transitions = { ok", "fail =")]),
    "SM121 not a parameter": (machine_x(extra="arguments = { sped = 1 }\n"), "", [("SM121", "arguments = { sped", "sped")]),
    "SM121 machine branch": (
        conc_x().replace('machine = "sub2.toml"\n', 'machine = "sub2.toml"\narguments = { sped = 1 }\n'), "",
        [("SM121", "arguments = { sped", "sped")],
    ),
    "passing a parameter on": (machine_x(extra='arguments = { speed = { param = "speed" } }\n'), "speed = 1", []),
    "SM122 in a leaf": (LEAF_X + 'arguments = { v = { param = "sped" }, w = { param = "speed" } }\n', "speed = 1", [("SM122", "arguments = { v", '"sped"')]),
    "SM122 on a machine state": (machine_x(extra='arguments = { speed = { param = "sped" } }\n'), "speed = 1", [("SM122", "arguments = { speed", '"sped"')]),
    "SM122 in a leaf branch": (conc_x(leaf_arguments='arguments = { v = { param = "sped" } }'), "speed = 1", [("SM122", "arguments = { v", '"sped"')]),
    "SM122 in a nested concurrence's branch": (conc_x(inner_arguments='arguments = { v = [{ param = "sped" }] }'), "speed = 1", [("SM122", "arguments = { v", '"sped"')]),
    "SM123 unused": (LEAF_X, "speed = 1", [("SM123", "speed = 1", "speed")]),
    "SM122 names nothing close: SM123 too": (
        machine_x(extra='arguments = { speed = { param = "xyz" } }\n'), "speed = 1",
        [("SM122", "arguments = { speed", '"xyz"'), ("SM123", "speed = 1", "speed")],
    ),
    "SM123 used in global arguments": (LEAF_X.replace("[{p}state_descriptions.X]", '[{p}arguments]\nv = { param = "speed" }\n[{p}state_descriptions.X]'), "speed = 1", []),
    "SM123 used by a leaf branch": (conc_x(leaf_arguments='arguments = { v = { param = "speed" } }'), "speed = 1", []),
    "SM123 used by a nested concurrence's branch": (conc_x(inner_arguments='arguments = { v = { deep = { param = "speed" } } }'), "speed = 1", []),
    "SM123 used by a machine branch": (
        conc_x().replace('machine = "sub2.toml"\n', 'machine = "sub2.toml"\narguments = { speed = { param = "speed" } }\n'), "speed = 1", [],
    ),
    "whole arguments of a leaf": (LEAF_X + 'arguments = { param = "speed" }\n', "speed = { v = 1 }", []),
    "whole arguments of a machine state": (machine_x(extra='arguments = { param = "speed" }\n'), "speed = { speed = 1 }", []),
    "whole arguments of a branch": (conc_x(leaf_arguments='arguments = { param = "speed" }'), "speed = { v = 1 }", []),
    "whole global arguments": (LEAF_X.replace("[{p}state_descriptions.X]", '[{p}arguments]\nparam = "speed"\n[{p}state_descriptions.X]'), "speed = { v = 1 }", []),
    "whole arguments, default not a table": (LEAF_X + 'arguments = { param = "speed" }\n', "speed = 1", [("SM004", "speed = 1", "1")]),
    "whole arguments, undeclared": (LEAF_X + 'arguments = { param = "sped" }\n', "speed = { v = 1 }", [("SM122", "arguments = { param", '"sped"')]),
    "whole arguments of a machine state, not its parameter": (machine_x(extra='arguments = { param = "speed" }\n'), "speed = { sped = 1 }", [("SM121", "speed = {", "sped")]),
    "a param table without [parameters] is an argument": (LEAF_X + 'arguments = { param = "speed" }\n', "", []),
    "SM124 no branches": (
        '[{p}state_descriptions.X]\ninitial_state = true\ntransitions = { failed = "FAIL", x = "OK" }\n[{p}state_descriptions.X.concurrence]\ndefault_outcome = "failed"\n', "",
        [("SM124", "X.concurrence]", "[")],
    ),
    "SM124 nested concurrence without branches": (
        conc_x().replace(
            '[{p}state_descriptions.X.concurrence.branches.INNER.concurrence.branches.A]\nstate_module_name = "m.a"\nstate_class_name = "A"\n', ""
        ).replace("yes = { A = \"done\" }\n", "").replace('INNER = "yes"', 'INNER = "no"'), "",
        [("SM124", "INNER.concurrence]", "[")],
    ),
    "SM125 unknown branch": (conc_x('ok = { LEAF = "done", SUBB = "OK" }'), "", [("SM125", "ok = { LEAF", "SUBB")]),
    "SM125 unknown branch in the nested concurrence": (
        conc_x().replace('yes = { A = "done" }', 'yes = { B = "done" }'), "", [("SM125", "yes = { B", "B =")],
    ),
    "SM125 empty entry": (conc_x("ok = {}"), "", [("SM125", "ok = {}", "ok")]),
    "SM126 machine branch": (conc_x('ok = { SUB = "KO" }'), "", [("SM126", "ok = { SUB", '"KO"')]),
    "SM126 machine branch, array": (conc_x('ok = { SUB = ["OK", "OKK"] }'), "", [("SM126", "ok = { SUB", '"OKK"')]),
    "SM126 concurrence branch": (conc_x('ok = { INNER = "yess" }'), "", [("SM126", "ok = { INNER", '"yess"')]),
    "SM126 concurrence branch, array": (conc_x('ok = { INNER = ["no", "nope"] }'), "", [("SM126", "ok = { INNER", '"nope"')]),
    "SM126 concurrence branch, its default is an outcome": (conc_x('ok = { INNER = "no" }'), "", []),
    "SM126 leaf branch: any name": (conc_x('ok = { LEAF = "whatever" }'), "", []),
    "SM126 and a later shadowed entry": (
        conc_x('ok = { INNER = "yess" }\nfailed2 = { SUB = "OK" }\nlate = { SUB = "OK", LEAF = "x" }', transitions='{ ok = "OK", failed2 = "FAIL", late = "OK", failed = "FAIL" }'), "",
        [("SM126", "ok = { INNER", '"yess"'), ("SM127", "late = {", "late")],
    ),
    "SM127 shadowed": (
        conc_x('ok = { SUB = "OK" }\nboth = { SUB = "OK", LEAF = "done" }', transitions='{ ok = "OK", both = "OK", failed = "FAIL" }'), "",
        [("SM127", "both = {", "both")],
    ),
}



def _position(text, line_mark, column_mark):
    lines = text.splitlines()
    (index,) = [i for i, line in enumerate(lines) if line_mark in line]
    return index + 1, lines[index].index(column_mark) + 1


@pytest.mark.parametrize("place", list(PLACES))
@pytest.mark.parametrize("case", list(CASES))
def test_composite_rule_in_every_body(tmp_path, case, place):
    payload, parameters, expected = CASES[case]
    files, where = PLACES[place](payload, parameters)
    files["sub2.toml"] = SUB
    _, found = run_case(tmp_path, files)
    # only the body's file; an unreachable body outcome also leaves the root's outcome unreachable
    found = [f for f in found if f[0] == where and not (f[1] == "SM107" and f[2] == 3 and where == "r.toml")]
    want = sorted((where, code, *_position(files[where], line, column)) for code, line, column in expected)
    assert [f[:4] for f in found] == want, found
