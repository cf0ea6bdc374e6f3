"""Reachability over a machine's transitions.

Plain breadth-first search over dicts: validation of a spec must start and finish in
the time networkx takes to import (see docs/performance.md), and these two searches
are all the graph theory the checks need. Path covers and shortest paths for test
generation use networkx.
"""

from __future__ import annotations

from collections import deque


class GraphFacts:
    """Facts about one machine's graph, computed in one pass and shared by all checks.

    Each transition target is a described state (an edge), a machine outcome, a listed
    state without a description (SM104) or an undefined name (SM101). A transition of
    a composite state for an outcome its machine can never reach is no edge.
    """

    def __init__(self, spec):
        self.spec = spec
        described = spec.descriptions
        outcomes = set(spec.outcomes)
        listed = spec.listed
        self.successors = succ = {}
        self.predecessors = pred = {}
        self.outcome_targets = {}  # state -> outcomes its transitions lead to
        self.exits = []  # states with a transition leaving the described graph
        self.undefined = []  # (state, outcome, target) of undefined targets
        self.leads_to_undescribed = set()  # states with a transition to an SM104 state
        for name, state in described.items():
            edges = []
            leaves = False
            possible = state.possible  # a composite's outcomes that can happen (None: any)
            for outcome, target in state.transitions.items():
                if possible is not None and outcome not in possible:
                    if target not in described and target not in outcomes and target not in listed:
                        self.undefined.append((name, outcome, target))
                    continue
                if target in described:
                    edges.append(target)
                    pred.setdefault(target, []).append(name)
                    continue
                leaves = True
                if target in outcomes:
                    self.outcome_targets.setdefault(name, []).append(target)
                elif target in listed:
                    self.leads_to_undescribed.add(name)
                else:
                    self.undefined.append((name, outcome, target))
            succ[name] = edges
            if leaves:
                self.exits.append(name)
        self._reachable = False
        self._memo: dict = {}

    def memo(self, key, compute):
        """``compute()``, once per machine: results that several checks share."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    @property
    def meant(self) -> dict:
        """``(state, outcome) -> name`` probably meant by each undefined target (None when unknown)."""
        return self.memo("meant", self._meant)

    def _meant(self) -> dict:
        from smdl.rules.suggest import Suggester

        if not self.undefined:
            return {}
        spec = self.spec
        suggester = self.memo("target names", lambda: Suggester([*spec.states, *spec.descriptions, *spec.outcomes]))
        return {(state, outcome): suggester.best(target, state) for state, outcome, target in self.undefined}

    def target_fix_is_safe(self, target, meant) -> bool:
        """Whether ``meant`` is the only name close to the undefined ``target`` (SM101's fix is then safe)."""
        from smdl.rules.suggest import Suggester

        spec = self.spec
        suggester = self.memo("target names", lambda: Suggester([*spec.states, *spec.descriptions, *spec.outcomes]))
        return suggester.alone(target, meant)

    @property
    def cut(self):
        """What undefined targets of reachable states cut off (see :mod:`smdl.checks.cutoff`)."""
        from smdl.checks.cutoff import CutOff

        return self.memo("cut", lambda: CutOff(self))

    @property
    def reachable(self):
        """States reachable from the initial state(s), or None when that cannot be known.

        Unknown without an initial state (SM102), and when a reachable state leads to a
        listed state that has no description (SM104): where that state would lead is
        unknown, so claiming states or outcomes unreachable would be a cascade.
        """
        if self._reachable is False:
            start = start_states(self.spec)
            seen = reachable(start, self.successors) if start else None
            if seen is not None and not self.leads_to_undescribed.isdisjoint(seen):
                seen = None
            self._reachable = seen
        return self._reachable

    def can_end(self) -> set:
        """States from which a transition out of the described graph can be reached."""
        return reachable(self.exits, self.predecessors)


def reachable(start, succ) -> set:
    """Every node reachable from the nodes in ``start`` (included)."""
    seen = set(start)
    queue = deque(seen)
    while queue:
        for nxt in succ.get(queue.popleft(), ()):
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def start_states(spec) -> list:
    """Where runs may start: every state marked initial (several only when SM103 fires)."""
    return spec.initial_states
