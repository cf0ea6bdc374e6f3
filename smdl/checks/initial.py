"""Checks on the initial state."""

from __future__ import annotations

from smdl.language.model import DESCRIPTIONS, INITIAL
from smdl.rules import check
from smdl.rules.diagnostics import HEADER, INITIALS, KEY, name
from smdl.rules.fixes import UNSAFE, Fix, Insert


@check(
    "SM102",
    "no-initial-state",
    summary="No state has `initial_state = true`",
    needs=(DESCRIPTIONS, INITIAL),
    silences=("SM106", "SM107"),
)
def no_initial_state(spec, facts):
    """
    No state is marked as the initial state, so the machine has nowhere to start.
    (The original ROPOD loader silently started in the first state it read.)

    Bad:
        [state_descriptions.DOCK]
        state_module_name = "ropod_experiment_executor.commands.dock"
        state_class_name = "Dock"

    Good:
        [state_descriptions.DOCK]
        state_module_name = "ropod_experiment_executor.commands.dock"
        state_class_name = "Dock"
        initial_state = true
    """
    if spec.initial_state is not None:
        return
    if spec.descriptions:
        first = name(next(iter(spec.descriptions)))
        message = f"No state has `initial_state = true`; mark the state the machine starts in (the first described is {first})"
    else:
        message = "The machine describes no states, so it has no initial state"
    yield no_initial_state.rule(message, ("state_descriptions",), HEADER, subject=(INITIALS,), fix=_mark_first(spec))


def _mark_first(spec):
    """``initial_state = true`` on the first entry of `states` when no transition enters it (unsafe:
    the machine may have been meant to start elsewhere)."""
    if not spec.states or spec.states[0] not in spec.descriptions:
        return ()
    first = spec.states[0]
    if any(first in state.transitions.values() for state in spec.descriptions.values()):
        return ()
    return Fix(f"initial_state = true on {first}", UNSAFE, (Insert("initial_state = true", 0, (first,)),))


@check("SM103", "several-initial-states", summary="More than one initial state", needs=(DESCRIPTIONS, INITIAL))
def several_initial_states(spec, facts):
    """
    More than one state has `initial_state = true`; a machine starts in exactly one
    state. Each extra one is reported, pointing at its `initial_state`.

    Bad:
        [state_descriptions.NAVIGATE]
        initial_state = true
        [state_descriptions.DOCK]
        initial_state = true

    Good:
        [state_descriptions.NAVIGATE]
        initial_state = true
        [state_descriptions.DOCK]
    """
    initial = spec.initial_states
    for state in initial[1:]:
        message = f"State {name(state)} is marked initial, but {name(initial[0])} already is; a machine has one initial state"
        yield several_initial_states.rule(
            message, ("state_descriptions", state, "initial_state"), KEY, subject=(INITIALS, *initial)
        )
