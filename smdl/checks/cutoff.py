"""What an undefined target of a reachable state hides, so that one typo gives one finding.

A reachable state whose transition leads to an undefined name (SM101) hides where the
machine was meant to go: whatever lies behind the intended target looks unreachable,
and reporting it as SM106/SM107 would be a cascade of the typo. So while a reachable
state has an undefined target, SM106 and SM107 say nothing, and each such SM101 names
what cannot be reached now, "which may be because of it": the intended target is not
known for certain (the did-you-mean is a guess), so neither is what it would reach.
"""

from __future__ import annotations

from smdl.language.model import DESCRIPTIONS, GRAPH, INITIAL
from smdl.rules import shown


class CutOff:
    """Whether reachability findings are known, and whether an SM101 holds them back."""

    __slots__ = ("known", "quiet", "broken", "hidden")

    def __init__(self, facts):
        spec = facts.spec
        seen = facts.reachable
        self.known = seen is not None and spec.sound(DESCRIPTIONS, INITIAL, GRAPH)
        # (state, outcome) of each undefined target of a reachable state
        self.broken = {(s, o) for s, o, _ in facts.undefined if s in seen} if self.known else set()
        # SM106 and SM107 say nothing, unless the SM101 that names what they would is not shown
        self.quiet = bool(self.broken) and shown("SM101")
        self.hidden: tuple = ((), ())  # listed states and outcomes that cannot be reached now
        if self.quiet:
            states = [s for s in spec.descriptions if s not in seen and s in spec.listed]
            reached = {t for s in seen for t in facts.outcome_targets.get(s, ())}
            names = spec.listed | set(spec.descriptions)
            outcomes = [o for o in dict.fromkeys(spec.outcomes) if o not in reached and o not in names]
            self.hidden = (states, outcomes)


def listing(states, outcomes, shown: int = 5) -> str:
    """``"`A`, `B` and the outcome `DONE`"``: states and outcomes named in a message."""
    from smdl.rules.diagnostics import name

    parts = [name(s) for s in states[:shown]]
    if len(states) > shown:
        parts.append(f"{len(states) - shown} more states")
    if outcomes:
        words = [name(o) for o in outcomes[:shown]]
        if len(outcomes) > shown:
            words.append(f"{len(outcomes) - shown} more")
        parts.append(("the outcome " if len(outcomes) == 1 else "the outcomes ") + _and(words))
    return _and(parts)


def _and(parts) -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
