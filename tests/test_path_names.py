"""SM128: in a composed machine `/` separates path names, so no name there may hold one.

Many small cases: where the name is (root, inline machine, named machine, other file,
branch, nested branch), and whether the machine holding it nests anything.
"""

from __future__ import annotations

import pytest

from smdl.compose import validate

LEAF = 'state_module_name = "m.s"\nstate_class_name = "S"\n'


def machine_state(name: str, inner: str, initial: bool = True, nxt: str = "DONE") -> str:
    """A state ``name`` running an inline machine with the one leaf ``inner``."""
    mark = "initial_state = true\n" if initial else ""
    return (f'[state_descriptions."{name}"]\n{mark}transitions = {{ OUT = "{nxt}" }}\n'
            f'[state_descriptions."{name}".machine]\nstates = ["{inner}"]\noutcomes = ["OUT"]\n'
            f'[state_descriptions."{name}".machine.state_descriptions."{inner}"]\n{LEAF}'
            f'initial_state = true\ntransitions = {{ go = "OUT" }}\n')


def leaf_state(name: str, initial: bool = False, nxt: str = "DONE") -> str:
    mark = "initial_state = true\n" if initial else ""
    return f'[state_descriptions."{name}"]\n{LEAF}{mark}transitions = {{ go = "{nxt}" }}\n'


def root(states, body, sm_id="r") -> str:
    names = ", ".join(f'"{s}"' for s in states)
    return f'sm_id = "{sm_id}"\nstates = [{names}]\noutcomes = ["DONE"]\n' + body


def concurrence(name: str, branches: dict[str, str]) -> str:
    text = f'[state_descriptions."{name}"]\ninitial_state = true\ntransitions = {{ done = "DONE" }}\n'
    text += f'[state_descriptions."{name}".concurrence]\ndefault_outcome = "done"\n'
    for branch, body in branches.items():
        text += f'[state_descriptions."{name}".concurrence.branches."{branch}"]\n{body}'
    return text


CASES = {
    "flat root keeps slashes": ({"r.toml": root(["A/B", "C"], leaf_state("A/B", True, "C") + leaf_state("C"))}, []),
    "composed root: the leaf named like a path": (
        {"r.toml": root(["A", "A/B"], machine_state("A", "B", nxt="A/B") + leaf_state("A/B"))},
        [("r.toml", 15, 21, "State name `A/B`")]),
    "composed root: the machine state itself": (
        {"r.toml": root(["A/X"], machine_state("A/X", "B"))}, [("r.toml", 4, 21, "State name `A/X`")]),
    "inner flat machine keeps slashes": ({"r.toml": root(["A"], machine_state("A", "B/C"))}, []),
    "inner machine that nests: its slashed name": (
        {"r.toml": root(["A"], '[state_descriptions.A]\ninitial_state = true\ntransitions = { OUT = "DONE" }\n'
                         '[state_descriptions.A.machine]\nstates = ["I", "J/K"]\noutcomes = ["OUT"]\n'
                         '[state_descriptions.A.machine.state_descriptions.I]\ninitial_state = true\ntransitions = { OUT = "J/K" }\n'
                         '[state_descriptions.A.machine.state_descriptions.I.machine]\nstates = ["L"]\noutcomes = ["OUT"]\n'
                         f'[state_descriptions.A.machine.state_descriptions.I.machine.state_descriptions.L]\n{LEAF}initial_state = true\ntransitions = {{ go = "OUT" }}\n'
                         f'[state_descriptions.A.machine.state_descriptions."J/K"]\n{LEAF}transitions = {{ go = "OUT" }}\n')},
        [("r.toml", 21, 50, "State name `J/K`")]),
    "leaf branch": ({"r.toml": root(["P"], concurrence("P", {"M/V": LEAF, "S": LEAF}))},
                    [("r.toml", 9, 46, "Branch name `M/V`")]),
    "every slashed branch once": ({"r.toml": root(["P"], concurrence("P", {"M/V": LEAF, "S/T": LEAF}))},
                                  [("r.toml", 9, 46, "Branch name `M/V`"), ("r.toml", 12, 46, "Branch name `S/T`")]),
    "slashed concurrence state": ({"r.toml": root(["P/Q"], concurrence("P/Q", {"M": LEAF}))},
                                  [("r.toml", 4, 21, "State name `P/Q`")]),
    "referenced flat file keeps slashes": (
        {"r.toml": root(["A"], '[state_descriptions.A]\nmachine = "sub.toml"\ninitial_state = true\ntransitions = { OUT = "DONE" }\n'),
         "sub.toml": root(["B/C"], leaf_state("B/C", True, "OUT")).replace('outcomes = ["DONE"]', 'outcomes = ["OUT"]')},
        []),
    "named machine that nests": (
        {"r.toml": root(["A"], '[state_descriptions.A]\nmachine = "#m"\ninitial_state = true\ntransitions = { OUT = "DONE" }\n'
                        '[machines.m]\nstates = ["X", "Y/Z"]\noutcomes = ["OUT"]\n'
                        '[machines.m.state_descriptions.X]\ninitial_state = true\nmachine = "#n"\ntransitions = { OUT = "Y/Z" }\n'
                        f'[machines.m.state_descriptions."Y/Z"]\n{LEAF}transitions = {{ go = "OUT" }}\n'
                        '[machines.n]\nstates = ["L"]\noutcomes = ["OUT"]\n'
                        f'[machines.n.state_descriptions.L]\n{LEAF}initial_state = true\ntransitions = {{ go = "OUT" }}\n')},
        [("r.toml", 15, 32, "State name `Y/Z`")]),
}


def findings(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    results = validate(str(tmp_path / next(iter(files))))
    return [(r.path.rsplit("/", 1)[-1], d.line, d.column, d.message)
            for r in results for d in r.diagnostics if d.code == "SM128"], [
            d.code for r in results for d in r.diagnostics]


@pytest.mark.parametrize("files, expected", list(CASES.values()), ids=list(CASES))
def test_sm128(tmp_path, files, expected):
    found, codes = findings(tmp_path, files)
    assert [(f, line, col) for f, line, col, _ in found] == [(f, line, col) for f, line, col, _ in expected]
    for (_, _, _, message), (_, _, _, part) in zip(found, expected, strict=True):
        assert part in message and "separates the names of a path" in message
    assert set(codes) <= {"SM128"}, codes  # nothing else wrong in these specs, and no cascade
