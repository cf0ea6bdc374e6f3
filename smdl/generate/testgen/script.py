"""One scripted run of a machine definition run alone: what each fake returns, and what to expect.

A :class:`Script` is built step by step while walking the definition (and, for one
composite, the level inside it): every key is a path relative to the definition
(``"PICK"``, ``"PICK/GRASP"``), every fake returns its outcomes one per visit, and the
expected states entered (paths), transitions taken and ending are recorded alongside.
"""

from __future__ import annotations

from smdl.generate.testgen.paths import PREEMPT, Step, _Machine


def key(*names) -> str:
    return "/".join(names)


class Script:
    def __init__(self, definition):
        self.spec = definition
        self.machine = _Machine(definition)
        self.outcomes: dict = {}  # key -> outcomes per visit (PREEMPT: ask the machine to preempt)
        self.fakes: list = []  # every key that gets a fake (states replaced whole, leaves)
        self.paths: list = []  # paths entered, in order
        self.steps: list = []  # (path, outcome, target) of every transition taken, in order
        self.held: dict = {}  # key -> what it returns once asked to preempt
        self.gated: list = []  # keys that first wait until every held fake has started
        self.outcome = None
        self.result = None
        self.covers: list = []  # what the test covers, as text for the header
        self.decided: dict | None = None  # the expected `concurrence_decided` event's fields

    def fake(self, name: str) -> None:
        if name not in self.fakes:
            self.fakes.append(name)

    def visit(self, name: str, outcome, target, enter: bool = True) -> None:
        """The fake ``name`` returns ``outcome`` on its next visit (and is entered, unless said)."""
        self.fake(name)
        self.outcomes.setdefault(name, []).append(outcome)
        if enter:
            self.paths.append(name)
        if outcome is not PREEMPT and target is not None:
            self.steps.append((name, outcome, target))

    def scripted(self, names) -> None:
        """Every state of the definition not in ``names`` gets a fake (composites whole)."""
        for name in self.spec.descriptions:
            if name not in names:
                self.fake(name)

    def walk(self, steps, prefix=()) -> None:
        for step in steps:
            self.visit(key(*prefix, step.state), step.outcome, step.target)

    def to(self, state: str) -> list | None:
        """The steps of a shortest way from the initial state to ``state``, or None."""
        path = self.machine.nearest(self.machine.initial, lambda s: s == state)
        return None if path is None else self.machine.walk(path)

    def finish(self, target: str, avoid: str, inner_initial: str | None) -> None:
        """After a composite ``avoid`` took its transition to ``target``: end the run.

        A machine outcome ends it; else the shortest way out that does not enter ``avoid``
        again, else the run is preempted in ``target`` (inside ``avoid``, at its initial state,
        when ``target`` is ``avoid`` itself).
        """
        machine = self.machine
        if target not in machine.rows:
            self._end(target)
            return
        if target != avoid:
            path = _nearest_exit(machine, target, avoid)
            if path is not None:
                steps = machine.walk(path)
                last = path[-1]
                outcome, out = next((o, t) for o, t in machine.rows[last] if t not in machine.rows)
                self.walk([*steps, Step(last, outcome, out)])
                self._end(out)
                return
            self.visit(target, PREEMPT, None)
        else:
            self.paths.append(avoid)
            self.visit(key(avoid, inner_initial), PREEMPT, None)
        self.result = "PREEMPTED"

    def _end(self, outcome: str) -> None:
        self.outcome = outcome
        self.result = "FINISHED" if outcome in set(self.spec.default_success_outcomes()) else "FAILED"

    def context(self, name: str) -> dict:
        """The test's values for the template (``left`` is always expected empty)."""
        return {
            "name": name,
            "script": [(k, self.outcomes[k]) for k in self.fakes if k in self.outcomes],
            "fakes": list(self.fakes),
            "held": list(self.held.items()),
            "gated": list(self.gated),
            "paths": self.paths,
            "steps": self.steps,
            "outcome": self.outcome,
            "result": self.result,
            "decided": self.decided,
            "concurrent": self.decided is not None,
        }


def _nearest_exit(machine, start: str, avoid: str) -> list | None:
    """The shortest path from ``start`` to a state with a transition into an outcome, not through ``avoid``."""
    from collections import deque

    parent: dict[str, str | None] = {start: None}
    queue = deque([start])
    while queue:
        here = queue.popleft()
        if any(t not in machine.rows for _, t in machine.rows[here]):
            path: list = [here]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return path[::-1]
        for _, target in machine.rows[here]:
            if target in machine.rows and target != avoid and target not in parent:
                parent[target] = here
                queue.append(target)
    return None
