"""Checks on single transitions."""

from __future__ import annotations

from smdl.diagnostics import TRANSITION, VALUE, did_you_mean, name
from smdl.model import NAMES
from smdl.rules import check


@check("SM101", "undefined-target", summary="Transition target is neither a state nor an outcome", needs=(NAMES,))
def undefined_target(spec, facts):
    """
    A transition leads to a name that is neither a state of the machine nor one of
    its outcomes. When the state returns that outcome, the machine cannot go on.
    smdl names the state or outcome that was probably meant.

    Bad:
        states = ["UNDOCK", "GO_TO_HOME"]
        [state_descriptions.UNDOCK.transitions]
        done = "GO_HOME"

    Good:
        states = ["UNDOCK", "GO_TO_HOME"]
        [state_descriptions.UNDOCK.transitions]
        done = "GO_TO_HOME"
    """
    candidates = list(dict.fromkeys([*spec.states, *spec.descriptions, *spec.outcomes]))
    for state, outcome, target in facts.undefined:
        message = (
            f"Transition {name(outcome)} of state {name(state)} leads to {name(target)}, "
            f"which is neither a state nor an outcome{did_you_mean(target, candidates)}"
        )
        yield undefined_target.rule(
            message, ("state_descriptions", state, "transitions", outcome), VALUE, subject=(TRANSITION, state, outcome, target)
        )
