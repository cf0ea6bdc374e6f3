"""Checks on the names a machine declares: `states`, `outcomes`, `success_outcomes`."""

from __future__ import annotations

from smdl.diagnostics import OUTCOME, STATE, TABLE, VALUE, did_you_mean, name
from smdl.model import DESCRIPTIONS, NAMES, SUCCESS
from smdl.rules import check


@check("SM104", "state-not-described", summary="State listed in `states` has no description", needs=(NAMES, DESCRIPTIONS))
def listed_without_description(spec, facts):
    """
    A name in `states` has no `[state_descriptions.NAME]` table, so the machine cannot
    build that state; a transition into it would fail at run time. Often the table's
    header has a typo; smdl then names the described state that was probably meant.

    Bad:
        states = ["GO_TO_TABLE", "PICK"]
        [state_descriptions.GO_TO_TABLE]
        # ... no [state_descriptions.PICK]

    Good:
        states = ["GO_TO_TABLE", "PICK"]
        [state_descriptions.GO_TO_TABLE]
        [state_descriptions.PICK]
    """
    unlisted = [n for n in spec.descriptions if n not in spec.listed]
    seen = set()
    for index, state in enumerate(spec.states):
        if state in seen:
            continue
        seen.add(state)
        if state not in spec.descriptions:
            message = f"State {name(state)} is listed in `states` but has no `[state_descriptions.{state}]` table"
            hint = did_you_mean(state, unlisted, "described state")
            yield listed_without_description.rule(message + hint, ("states", index), VALUE, subject=(STATE, state))


@check("SM105", "state-not-listed", summary="State described but not listed in `states`", needs=(NAMES, DESCRIPTIONS))
def described_not_listed(spec, facts):
    """
    A `[state_descriptions.NAME]` table describes a state that `states` does not list.
    Either the list is incomplete or the table is left over from an older machine.

    Bad:
        states = ["DOCK"]
        [state_descriptions.DOCK]
        [state_descriptions.UNDOCK]

    Good:
        states = ["DOCK", "UNDOCK"]
        [state_descriptions.DOCK]
        [state_descriptions.UNDOCK]
    """
    undescribed = [n for n in spec.states if n not in spec.descriptions]
    for state in spec.descriptions:
        if state not in spec.listed:
            message = f"State {name(state)} is described but not listed in `states`"
            hint = did_you_mean(state, undescribed, "listed state")
            yield described_not_listed.rule(message + hint, ("state_descriptions", state), TABLE, subject=(STATE, state))


@check("SM109", "state-and-outcome", summary="A name is both a state and an outcome", needs=(NAMES,))
def state_and_outcome(spec, facts):
    """
    The same name is used for a state and for an outcome of the machine, so a
    transition to it is ambiguous: does it enter the state or end the machine?

    Bad:
        states = ["DOCK", "DONE"]
        outcomes = ["DONE", "FAILED"]

    Good:
        states = ["DOCK", "REPORT_DONE"]
        outcomes = ["DONE", "FAILED"]
    """
    states = set(spec.listed)
    states.update(spec.descriptions)
    seen = set()
    for index, outcome in enumerate(spec.outcomes):
        if outcome in states and outcome not in seen:
            message = f"{name(outcome)} is both a state and an outcome; a transition to it is ambiguous"
            yield state_and_outcome.rule(message, ("outcomes", index), VALUE, subject=(OUTCOME, outcome))
        seen.add(outcome)


@check("SM110", "duplicate-name", summary="A name listed twice in `states` or `outcomes`", needs=(NAMES,))
def duplicate_name(spec, facts):
    """
    A name appears twice in `states` or in `outcomes`. The copy has no effect but
    hides mistakes (often one of them was meant to be another name).

    Bad:
        outcomes = ["DONE", "FAILED", "DONE"]

    Good:
        outcomes = ["DONE", "FAILED"]
    """
    for key, names in (("states", spec.states), ("outcomes", spec.outcomes)):
        first = {}
        for index, item in enumerate(names):
            if item in first:
                message = f"{name(item)} is listed twice in `{key}` (first at entry {first[item] + 1})"
                kind = STATE if key == "states" else OUTCOME
                yield duplicate_name.rule(message, (key, index), VALUE, subject=(kind, item))
            else:
                first[item] = index


@check("SM112", "unknown-success-outcome", summary="`success_outcomes` names an undeclared outcome", needs=(NAMES, SUCCESS))
def unknown_success_outcome(spec, facts):
    """
    Every entry of `success_outcomes` must be one of the machine's `outcomes`;
    otherwise `smdl run` could never report success for it.

    Bad:
        outcomes = ["DONE", "FAILED"]
        success_outcomes = ["SUCCEEDED"]

    Good:
        outcomes = ["DONE", "FAILED"]
        success_outcomes = ["DONE"]
    """
    declared = set(spec.outcomes)
    for index, outcome in enumerate(spec.success_outcomes or ()):
        if outcome not in declared:
            message = f"Success outcome {name(outcome)} is not one of the machine's `outcomes`"
            hint = did_you_mean(outcome, spec.outcomes, "outcome")
            yield unknown_success_outcome.rule(message + hint, ("success_outcomes", index), VALUE, subject=(OUTCOME, outcome))

