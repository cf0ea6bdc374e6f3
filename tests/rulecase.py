"""Compact rule tests: a spec's source and exactly the problems it must give.

``check(source, expected)``: ``expected`` lists ``(code, line, column)`` or
``(code, line, column, message)``; a message is compared exactly, or as a part when
wrapped in :class:`Has`. The found problems must be exactly the expected ones, no
more, no fewer (so counts and cascade gating are pinned too).
"""

from __future__ import annotations

import textwrap

from smdl.validate.pipeline import FileResult, validate_path, validate_text


class Has(str):
    """A part the message must contain (instead of the whole message)."""


def source(text: str) -> str:
    return textwrap.dedent(text).lstrip("\n")


def problems(text: str, path=None) -> list:
    result: FileResult = validate_path(str(path)) if path is not None else validate_text(source(text))
    return result.diagnostics


def check(text, expected, path=None) -> list:
    found = problems(text, path)
    got = sorted((d.code, d.line, d.column) for d in found)
    assert got == sorted(tuple(e[:3]) for e in expected), "\n".join(f"{d.code}:{d.line}:{d.column} {d.message}" for d in found)
    for item in expected:
        if len(item) < 4:
            continue
        code, line, column, message = item
        messages = [d.message for d in found if (d.code, d.line, d.column) == (code, line, column)]
        if isinstance(message, Has):
            assert any(message in m for m in messages), (message, messages)
        else:
            assert message in messages, (message, messages)
    return found


def subjects(text) -> list:
    """``(code, subject)`` of each problem, in report order."""
    return [(d.code, d.subject) for d in problems(text)]


# A state table with the required keys, to keep the cases short: STATE.format(name, transitions).
STATE = """
[state_descriptions.{0}]
state_module_name = "m"
state_class_name = "C"
transitions = {{ {1} }}
"""


def S(state: str, transitions: str = "", initial: bool = False) -> str:
    """One state on one line: ``S("A", 'ok = "B"', initial=True)``."""
    mark = ", initial_state = true" if initial else ""
    return f'state_descriptions.{state} = {{ state_module_name = "m", state_class_name = "C"{mark}, transitions = {{ {transitions} }} }}'


def M(states, outcomes, *rows) -> str:
    """A spec: `sm_id` on line 1, `states` on 2, `outcomes` on 3, then one row per line."""
    listed = ", ".join(f'"{s}"' for s in states)
    declared = ", ".join(f'"{o}"' for o in outcomes)
    return "\n".join(['sm_id = "m"', f"states = [{listed}]", f"outcomes = [{declared}]", *rows]) + "\n"
