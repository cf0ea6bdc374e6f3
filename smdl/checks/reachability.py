"""Checks on the shape of the whole machine: what can be reached, and what can end."""

from __future__ import annotations

from smdl.checks.loops import smallest_reachable
from smdl.language.model import DESCRIPTIONS, GRAPH, INITIAL, NAMES
from smdl.rules import check
from smdl.rules.diagnostics import OUTCOME, STATE, TABLE, VALUE, WARNING, name

_SHOWN = 5


def _listed(spec, state) -> bool:
    # A state described but not listed is already SM105; it gets no graph findings of its own.
    return state in spec.listed


def _initials(spec) -> str:
    initial = spec.initial_states
    if len(initial) == 1:
        return f"the initial state {name(initial[0])}"
    return "the initial states " + ", ".join(name(s) for s in initial[:-1]) + f" and {name(initial[-1])}"


@check(
    "SM106",
    "unreachable-state",
    WARNING,
    "State unreachable from the initial state",
    needs=(NAMES, DESCRIPTIONS, INITIAL, GRAPH),
)
def unreachable_state(spec, facts):
    """
    No sequence of transitions leads from the initial state to this state, so it can
    never run. Usually a transition that should lead to it has a typo or was removed.
    While a reachable state has an undefined target (SM101), where the machine goes is
    unknown: that SM101 names the states that cannot be reached, and SM106 is silent.

    Bad:
        [state_descriptions.DOCK.transitions]
        done = "DONE"          # UNDOCK is never entered
        [state_descriptions.UNDOCK.transitions]
        done = "DONE"

    Good:
        [state_descriptions.DOCK.transitions]
        done = "UNDOCK"
        [state_descriptions.UNDOCK.transitions]
        done = "DONE"
    """
    cut = facts.cut
    if not cut.known or cut.quiet:  # unknown, or what is unreachable is named by an SM101
        return
    seen = facts.reachable
    start = None
    for state in spec.descriptions:
        if state not in seen and _listed(spec, state):
            start = _initials(spec) if start is None else start
            message = f"State {name(state)} is unreachable from {start}"
            yield unreachable_state.rule(message, ("state_descriptions", state), TABLE, subject=(STATE, state))


@check(
    "SM107",
    "unreachable-outcome",
    WARNING,
    "Declared outcome that no reachable state leads to",
    needs=(NAMES, DESCRIPTIONS, INITIAL, GRAPH),
)
def unreachable_outcome(spec, facts):
    """
    An outcome is declared in `outcomes`, but no transition of a reachable state leads
    to it, so the machine can never end with it. Silent, like SM106, while a reachable
    state has an undefined target: its SM101 names the outcomes that cannot be reached.

    Bad:
        outcomes = ["DONE", "FAILED", "TIMEOUT"]   # nothing leads to TIMEOUT

    Good:
        outcomes = ["DONE", "FAILED"]
    """
    cut = facts.cut
    if not cut.known or cut.quiet:  # unknown, or what is unreachable is named by an SM101
        return
    seen = facts.reachable
    reached = {t for s in seen for t in facts.outcome_targets.get(s, ())}
    targeted = {t for ts in facts.outcome_targets.values() for t in ts}
    states = spec.listed | set(spec.descriptions)
    done = set()
    for index, outcome in enumerate(spec.outcomes):
        if outcome in done or outcome in states:  # duplicates and state names are SM110 / SM109
            continue
        done.add(outcome)
        if outcome not in reached:
            why = "only unreachable states lead to it" if outcome in targeted else "no transition leads to it"
            message = f"Outcome {name(outcome)} can never be reached: {why}"
            yield unreachable_outcome.rule(message, ("outcomes", index), VALUE, subject=(OUTCOME, outcome))


@check(
    "SM108",
    "trap-state",
    summary="State from which no outcome can be reached",
    needs=(NAMES, DESCRIPTIONS, GRAPH),
)
def trap_state(spec, facts):
    """
    Once the machine enters this state, no sequence of transitions leads to any of
    its outcomes: it loops forever (livelock) or stops with nowhere to go. A machine
    that is endless by design declares `outcomes = []` instead (see SM111).

    Bad:
        [state_descriptions.WAIT.transitions]
        timeout = "WAIT"
        succeeded = "WAIT"

    Good:
        [state_descriptions.WAIT.transitions]
        timeout = "WAIT"
        succeeded = "DONE"
    """
    if not spec.outcomes:
        return
    succ = facts.successors
    # Exits: a transition to an outcome, or (optimistically, as those are other
    # findings) to an undefined name or to a listed state without a description.
    alive = facts.can_end()
    seen = facts.reachable  # an unreachable state is SM106 (or named by an SM101) only
    heads = None
    for state in spec.descriptions:
        if state in alive or not _listed(spec, state) or (seen is not None and state not in seen):
            continue
        if heads is None:  # where each trap leads; every successor of a trap is a trap
            heads = smallest_reachable([s for s in spec.descriptions if s not in alive], succ, _SHOWN + 2)
        yield trap_state.rule(_trap_message(state, succ, heads[state]), ("state_descriptions", state), TABLE, subject=(STATE, state))


def _trap_message(state, succ, heads) -> str:
    """``heads``: the smallest names reachable from ``state``, itself included (at most ``_SHOWN + 2``)."""
    if not succ.get(state):
        return f"State {name(state)} has no transitions, so no outcome can be reached from it"
    loop = [s for s in heads if s != state]
    if not loop:
        return f"No outcome can be reached from state {name(state)}: every transition leads back to it"
    shown = ", ".join(name(s) for s in loop[:_SHOWN]) + (", …" if len(heads) > _SHOWN + 1 else "")
    return f"No outcome can be reached from state {name(state)}: its transitions only lead to {shown}"


@check("SM111", "endless-machine", WARNING, "Machine declares no outcomes", needs=(NAMES,), silences=("SM108",))
def endless_machine(spec, facts):
    """
    `outcomes` is empty, so the machine can never end: it runs until it is stopped
    from outside. That is right for a patrol or a demo that loops forever; smdl says
    so once instead of reporting every state as a trap (SM108). Suppress it with
    `--ignore SM111` or an inline `# smdl: ignore[SM111]` when it is intended.

    Bad:
        outcomes = []   # by accident

    Good:
        outcomes = ["DONE", "FAILED"]
    """
    if not spec.outcomes:
        yield endless_machine.rule("The machine declares no outcomes, so it can never end", ("outcomes",), VALUE, subject=(OUTCOME,))
