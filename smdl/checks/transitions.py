"""Checks on single transitions."""

from __future__ import annotations

from smdl.checks.cutoff import listing
from smdl.language.model import NAMES
from smdl.rules import check
from smdl.rules.diagnostics import TRANSITION, VALUE, name


@check(
    "SM101",
    "undefined-target",
    summary="Transition target is neither a state nor an outcome",
    needs=(NAMES,),
)
def undefined_target(spec, facts):
    """
    A transition leads to a name that is neither a state of the machine nor one of
    its outcomes. When the state returns that outcome, the machine cannot go on.
    smdl names the state or outcome that was probably meant, and, when the state is
    reachable, what cannot be reached meanwhile (instead of SM106/SM107 findings for
    each of them: one typo, one finding).

    Bad:
        states = ["UNDOCK", "GO_TO_HOME"]
        [state_descriptions.UNDOCK.transitions]
        done = "GO_HOME"

    Good:
        states = ["UNDOCK", "GO_TO_HOME"]
        [state_descriptions.UNDOCK.transitions]
        done = "GO_TO_HOME"
    """
    cut = facts.cut
    for state, outcome, target in facts.undefined:
        message = f"Transition {name(outcome)} of state {name(state)} leads to {name(target)}, which is neither a state nor an outcome"
        meant = facts.meant.get((state, outcome))
        if meant is not None:
            message += f"; did you mean {name(meant)}?"
        consequence = _consequence(cut, (state, outcome), meant is not None)
        yield undefined_target.rule(
            message + consequence,
            ("state_descriptions", state, "transitions", outcome),
            VALUE,
            subject=(TRANSITION, state, outcome, target),
            silenced=("SM106", "SM107") if consequence else (),
        )


def _consequence(cut, transition, asked) -> str:
    """What cannot be reached while the target is undefined (SM106/SM107 are silent then)."""
    if transition not in cut.broken or not any(cut.hidden):
        return ""
    what = listing(*cut.hidden)
    if asked:
        return f" {'The ' + what[4:] if what.startswith('the ') else what} cannot be reached, which may be because of it"
    return f"; {what} cannot be reached, which may be because of it"
