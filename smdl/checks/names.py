"""Checks on the names a machine declares: `states`, `outcomes`, `success_outcomes`."""

from __future__ import annotations

from smdl.language.model import DESCRIPTIONS, NAMES, SUCCESS
from smdl.rules import check
from smdl.rules.diagnostics import OUTCOME, STATE, TABLE, VALUE, format_key, name
from smdl.rules.fixes import rename
from smdl.rules.suggest import Suggester


@check(
    "SM104",
    "state-not-described",
    summary="State listed in `states` has no description",
    needs=(NAMES, DESCRIPTIONS),
    silences=("SM105", "SM106", "SM107"),
)
def listed_without_description(spec, facts):
    """
    A name in `states` has no `[state_descriptions.NAME]` table, so the machine cannot
    build that state; a transition into it would fail at run time. Often the entry or
    the table's header has a typo: when a described state that `states` does not list
    has a near-identical name, this one finding names both (and that table is no SM105).

    Bad:
        states = ["GO_TO_TABLE", "PICK"]
        [state_descriptions.GO_TO_TABLE]
        # ... no [state_descriptions.PICK]

    Good:
        states = ["GO_TO_TABLE", "PICK"]
        [state_descriptions.GO_TO_TABLE]
        [state_descriptions.PICK]
    """
    pairs = _pairs(spec, facts)
    seen = set()
    for index, state in enumerate(spec.states):
        if state in seen:
            continue
        seen.add(state)
        if state not in spec.descriptions:
            table = format_key(("state_descriptions", state))
            if state in pairs:
                other = format_key(("state_descriptions", pairs[state]))
                message = (
                    f"State {name(state)} is listed in `states` but has no table, and the table `[{other}]` "
                    "is not listed; is one of the two names misspelt?"
                )
            else:
                message = f"State {name(state)} is listed in `states` but has no `[{table}]` table"
            fix = rename(state, pairs[state]) if state in pairs else ()
            yield listed_without_description.rule(message, ("states", index), VALUE, subject=(STATE, state), fix=fix)


def _pairs(spec, facts) -> dict:
    """Listed name without a description -> the unlisted described name it probably is.

    A typo in one `states` entry (or in one table header) makes a listed name without
    a table and a table without a listed name: one mistake, reported once, by SM104.
    """

    def compute():
        unlisted = [n for n in spec.descriptions if n not in spec.listed]
        if not unlisted:
            return {}
        suggester = Suggester(unlisted)
        pairs, taken = {}, set()
        for state in dict.fromkeys(spec.states):
            if state not in spec.descriptions:
                meant = suggester.best(state)
                if meant is not None and meant not in taken:
                    pairs[state] = meant
                    taken.add(meant)
        return pairs

    return facts.memo("listed-described pairs", compute)


@check("SM105", "state-not-listed", summary="State described but not listed in `states`", needs=(NAMES, DESCRIPTIONS))
def described_not_listed(spec, facts):
    """
    A `[state_descriptions.NAME]` table describes a state that `states` does not list.
    Either the list is incomplete or the table is left over from an older machine. (When
    `states` lists a near-identical name that has no table, that is one typo, reported
    once as SM104.)

    Bad:
        states = ["DOCK"]
        [state_descriptions.DOCK]
        [state_descriptions.UNDOCK]

    Good:
        states = ["DOCK", "UNDOCK"]
        [state_descriptions.DOCK]
        [state_descriptions.UNDOCK]
    """
    paired = set(_pairs(spec, facts).values())  # reported with their listed name, by SM104
    for state in spec.descriptions:
        if state not in spec.listed and state not in paired:
            message = f"State {name(state)} is described but not listed in `states`"
            yield described_not_listed.rule(message, ("state_descriptions", state), TABLE, subject=(STATE, state))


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
    suggester = Suggester(spec.outcomes)
    for index, outcome in enumerate(spec.success_outcomes or ()):
        if outcome not in declared:
            message = f"Success outcome {name(outcome)} is not one of the machine's `outcomes`"
            hint = suggester.hint(outcome, "outcome")
            yield unknown_success_outcome.rule(message + hint, ("success_outcomes", index), VALUE, subject=(OUTCOME, outcome))

