"""Checks on single transitions."""

from __future__ import annotations

from smdl.checks.cutoff import listing
from smdl.language.model import NAMES
from smdl.rules import check
from smdl.rules.diagnostics import TRANSITION, VALUE, name
from smdl.rules.fixes import Rename, rename


@check(
    "SM101",
    "undefined-target",
    summary="Transition target is neither a state nor an outcome",
    needs=(NAMES,),
    silences=("SM106", "SM107"),  # only the findings that cut states off (each finding says)
)
def undefined_target(spec, facts):
    """
    A transition leads to a name that is neither a state of the machine nor one of
    its outcomes. When the state returns that outcome, the machine cannot go on.
    smdl names the state or outcome that was probably meant, and, when the state is
    reachable, what cannot be reached meanwhile (instead of SM106/SM107 findings for
    each of them: one typo, one finding). Several transitions into the same undefined
    name are one finding that lists them; when that name is close to a declared outcome
    no transition leads to, the finding is at that entry of `outcomes`, where one fix
    (or one rename of the transitions) ends it.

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
    uses: dict = {}  # one finding per undefined name: every transition into it shares one cause
    for state, outcome, target in facts.undefined:
        uses.setdefault(target, []).append((state, outcome))
    targeted = {t for ts in facts.outcome_targets.values() for t in ts}
    for target, transitions in uses.items():
        state, outcome = transitions[0]
        meant = facts.meant.get((state, outcome))
        broken = next((t for t in transitions if t in cut.broken), transitions[0])
        consequence = _consequence(cut, broken, meant is not None)
        key = ("state_descriptions", state, "transitions", outcome)
        if len(transitions) == 1:
            message = f"Transition {name(outcome)} of state {name(state)} leads to {name(target)}, which is neither a state nor an outcome"
            if meant is not None:
                message += f"; did you mean {name(meant)}?"
        elif meant is not None and meant in spec.outcomes and meant not in targeted:
            # The transitions agree with each other, not with the declaration: one cause, at `outcomes`.
            key = ("outcomes", spec.outcomes.index(meant))
            message = (
                f"{len(transitions)} transitions ({_uses(transitions)}) lead to {name(target)}, which is neither a state "
                f"nor an outcome, while no transition leads to the declared outcome {name(meant)}: one of the two names "
                "is misspelt"
            )
            consequence = _consequence(cut, broken, False) if consequence else ""
        else:
            message = (
                f"{len(transitions)} transitions ({_uses(transitions)}) lead to {name(target)}, which is neither a state "
                f"nor an outcome"
            )
            if meant is not None:
                message += f"; did you mean {name(meant)}?"
        others = tuple(part for pair in transitions[1:] for part in pair)
        fix = ()
        if meant is not None and key[0] == "state_descriptions":
            more = tuple(Rename(target, meant, 3, (s, "transitions", o), VALUE) for s, o in transitions[1:])
            fix = rename(target, meant, facts.target_fix_is_safe(target, meant), more=more)
        yield undefined_target.rule(
            message + consequence,
            key,
            VALUE,
            subject=(TRANSITION, state, outcome, *others, target),
            silenced=("SM106", "SM107") if consequence else (),
            fix=fix,
        )


def _uses(transitions) -> str:
    """``A.ok``-style list of transitions, as a message shows them (at most five, then how many more)."""
    shown = [f"{name(outcome)} of {name(state)}" for state, outcome in transitions[:5]]
    if len(transitions) > 5:
        shown.append(f"{len(transitions) - 5} more")
    return ", ".join(shown)


def _consequence(cut, transition, asked) -> str:
    """What cannot be reached while the target is undefined (SM106/SM107 are silent then)."""
    if transition not in cut.broken or not any(cut.hidden):
        return ""
    what = listing(*cut.hidden)
    if asked:
        return f" {'The ' + what[4:] if what.startswith('the ') else what} cannot be reached, which may be because of it"
    return f"; {what} cannot be reached, which may be because of it"
