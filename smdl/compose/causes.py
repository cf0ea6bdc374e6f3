"""Name the composite cause of graph findings (SM106, SM108) and a removed initial state (SM102).

The graph checks see a composite state as a node whose possible outcomes are its
machine's reachable ones; when that makes a state a trap or another state unreachable,
the finding says which nested machine or concurrence is why.
"""

from __future__ import annotations

from smdl.language.model import LEAF
from smdl.rules.diagnostics import name


def explain(found, body, spec, facts) -> list:
    dead = _dead_transitions(spec)
    removed_initial = _removed_initial(body)
    removed = body.resolution.removed if body.resolution is not None else {}
    if removed:
        found = [_removed_cause(d, removed) for d in found]
    if not dead and not removed_initial:
        return found
    out = []
    for diagnostic in found:
        state = diagnostic.subject[1] if len(diagnostic.subject) > 1 else None
        if diagnostic.code == "SM108" and state in spec.descriptions and _dead_end(spec.descriptions[state]):
            diagnostic = diagnostic._replace(message=_trap(spec.descriptions[state]))
        elif diagnostic.code == "SM106" and state is not None:
            cause = next(((s, o) for s, o, t in dead if t == state), None)
            if cause is not None and not _declared(spec.descriptions[cause[0]], cause[1]):
                continue  # entered only by a transition that is no outcome at all: SM120 says so
            if cause is not None:
                diagnostic = diagnostic._replace(
                    message=f"{diagnostic.message} (only outcome {name(cause[1])} of {name(cause[0])} leads to it, and {_what(spec.descriptions[cause[0]])} can never end with it)"
                )
        elif diagnostic.code == "SM102" and removed_initial:
            diagnostic = diagnostic._replace(
                message=f"No state has `initial_state = true`: the parent's initial state {name(removed_initial)} is removed here; mark another one",
                key=body.resolution.removed[removed_initial],
                anchor="key",
                fix=(),
            )
        out.append(diagnostic)
    return out


def _removed_cause(diagnostic, removed):
    """An undefined target that is a removed state is named as such (SM106/SM107 hints)."""
    if diagnostic.code not in ("SM106", "SM107"):
        return diagnostic
    for state in removed:
        hint = f"(the undefined target {name(state)}"
        if hint in diagnostic.message:
            return diagnostic._replace(message=diagnostic.message.replace(hint, f"(the removed state {name(state)}, still a target"))
    return diagnostic


def _dead_transitions(spec) -> list:
    dead: list = []
    for state in spec.descriptions.values():
        if state.possible is None:
            continue
        dead.extend((state.name, o, t) for o, t in state.transitions.items() if o not in state.possible)
    return dead


def _declared(state, outcome) -> bool:
    if state.kind == "machine":
        return state.machine is None or outcome in state.machine.outcomes
    return state.concurrence is None or outcome in state.concurrence.outcomes


def _what(state) -> str:
    if state.kind == "machine":
        return f"its machine {name(state.machine.sm_id)}" if state.machine is not None else "its machine"
    return "its concurrence"


def _trap(state) -> str:
    if state.kind == "machine":
        return f"No outcome can be reached from state {name(state.name)}: {_what(state)} can never reach any of its outcomes"
    return f"No outcome can be reached from state {name(state.name)}: its concurrence can never decide (a branch can never end, or no entry can be satisfied)"


def _removed_initial(body):
    resolution = body.resolution
    parent = body.extends.target if body.extends is not None else None
    if parent is None or resolution is None or not resolution.removed:
        return None
    states = parent.resolution.document.get("state_descriptions") or {}
    for state in resolution.removed:
        table = states.get(state)
        if isinstance(table, dict) and table.get("initial_state") is True:
            return state
    return None


def _dead_end(state) -> bool:
    return state.kind != LEAF and state.possible is not None and not state.possible
