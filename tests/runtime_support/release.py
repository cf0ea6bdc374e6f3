"""Scripted fakes that make a composed run with concurrences deterministic, for both engines.

Every leaf path gets a fake with a script of outcomes (then its escape outcome; and its
escape outcome once the run has used up its step budget, so every run ends). Leaves below
a concurrence are released one branch at a time, in the concurrence's scripted release order:

- no leaf below a concurrence returns before every branch of it has entered a leaf (so what
  each branch is doing when the concurrence decides is scripted, not a race);
- a leaf of branch ``b`` proceeds only once the branches released before ``b`` have ended
  (their threads have finished, so the engine has recorded their terminations in that order);
- if by then the concurrence has decided (``on_decision``) or a branch failed, the leaf blocks
  until it is preempted, as an undecided branch must;
- a leaf asked to stop while it waits returns its escape outcome (not its script's next one):
  the leaves one request wakes return in any order, so nothing they return may depend on it.

A run-level preemption request is made during the scripted leaf call ``case.preempt_at``
(through ``Release.request_run_preempt``, the engine's ``request_preempt``); with
``preempt = "end"`` every leaf returns its way out from then on (so a racy order of the
preempted branches' returns cannot change which fault is reported first). A leaf says it
serviced a request (``preempt_requested()`` false) unless it was asked during its own call.

Every wait has a deadline, so a bug fails the test instead of hanging it. Which branches ended
with what is learnt from the leaves themselves and from the ``state_exited`` events of machine
branches, which both engines emit; branch threads are found by their name (``smdl PATH``).
"""

from __future__ import annotations

import threading
import time

from composed_strategies import Case, satisfied

DEADLINE_S = 3.0  # every wait is for a few milliseconds when both engines behave
BUDGET = 40  # leaf calls before every leaf returns its escape outcome
FAILED = object()  # a branch that ended in ERROR (or PREEMPTED)
# The engines' known bug (tests/test_differential_composed.py::test_reentered_concurrence_runs_its_preempted_branch):
# a concurrence entered again after it preempted a branch skips that branch. While it stands, a run
# that re-enters such a concurrence stops at once and is not compared; set False once it is fixed.
KNOWN_REENTRY_BUG = False


class Entry:
    """One entry of one concurrence: which branches have entered a leaf, which ended with what."""

    def __init__(self) -> None:
        self.arrived: set[str] = set()
        self.ended: dict[str, object] = {}
        self.active = False  # entered and not yet exited


class Release:
    """The shared state of one run's fakes."""

    def __init__(self, case: Case) -> None:
        self.case = case
        self.cond = threading.Condition()
        self.entries = {path: Entry() for path in case.concurrences}
        self.calls = 0
        self.tainted: set[tuple] = set()  # concurrences that have preempted a branch
        self.known_bug = False
        self.broken: str | None = None  # the first wait that timed out: every later wait gives up at once
        self.counts: dict[str, int] = {"leaves preempted while blocked": 0,
                                       "leaves preempted inside a machine branch": 0}
        self.request_run_preempt = None  # the engine's request_preempt, set by the test
        self.run_requested = False
        self.machine_branches = {
            (*path, name) for path, conc in case.concurrences.items()
            for name, branch in conc.branches.items() if not hasattr(branch, "labels")
        }
        self.fakes = {case.key(path): Fake(self, path) for path in case.leaves}

    def recorder(self, sink):
        """An ``on_event`` that learns from the events before passing them on."""
        def on_event(event: dict) -> None:
            path = tuple(event.get("path") or ())
            if event.get("event") == "concurrence_decided" and event.get("preempted"):
                self.tainted.add(path)
            if event.get("event") == "state_exited" and event.get("result") == "PREEMPTED" and path in self.entries:
                self.tainted.add(path)
            if event.get("event") == "state_entered" and path in self.entries:
                with self.cond:
                    if KNOWN_REENTRY_BUG and path in self.tainted:
                        self.known_bug = True
                        self.broken = self.broken or f"known bug: `{self.case.key(path)}` entered again after preempting"
                    self.entries[path] = Entry()
                    self.entries[path].active = True
                    self.cond.notify_all()
            elif event.get("event") == "state_exited" and path in self.entries:
                with self.cond:
                    self.entries[path].active = False
            if event.get("event") == "state_exited" and path in self.machine_branches:  # also a concurrence branch
                with self.cond:
                    outcome = event.get("outcome") if event.get("result") is None else FAILED
                    self.entries[path[:-1]].ended[path[-1]] = outcome
                    self.cond.notify_all()
            sink(event)
        return on_event

    def started(self, conc_path: tuple) -> bool:
        """Every branch of the concurrence, and of every concurrence running below it, has entered
        a leaf: nothing below it is on its way into a leaf, so a preemption finds each in one."""
        for path, entry in self.entries.items():
            if path == conc_path or (path[:len(conc_path)] == conc_path and entry.active):
                if not entry.arrived >= set(self.case.concurrences[path].branches):
                    return False
        return True

    def settled(self, conc_path: tuple) -> bool:
        """The concurrence has decided or a branch failed: the branches still running get preempted."""
        ended = self.entries[conc_path].ended
        if any(outcome is FAILED for outcome in ended.values()):
            return True
        conc = self.case.concurrences[conc_path]
        return conc.preempt == "on_decision" and satisfied(conc, ended) is not None


def _thread_named(name: str) -> threading.Thread | None:
    return next((t for t in threading.enumerate() if t.name == name), None)


class Fake:
    """One leaf path's state object (reused on every entry, as the engines reuse state objects)."""

    def __init__(self, release: Release, path: tuple) -> None:
        self.release = release
        self.path = path
        self.key = release.case.key(path)
        leaf = release.case.leaves[path]
        self.chain = leaf["chain"]
        self.escape = leaf["escape"]
        self.branch = leaf["branch"]
        self.script = list(release.case.scripts[path])
        self.preempted = False
        self.blocked = False  # waiting for its turn or for preemption
        self.calls = 0

    def _wait(self, ready, what: str) -> None:
        cond = self.release.cond
        deadline = time.monotonic() + DEADLINE_S
        self.blocked = True
        while not (self.preempted or ready()):
            if self.release.broken is None and time.monotonic() > deadline:
                self.release.broken = f"`{self.key}` waited too long for {what}"
            if self.release.broken is not None:
                raise AssertionError(self.release.broken)
            cond.wait(0.002)  # short: a branch thread's end notifies nobody
        self.blocked = False

    def _turn(self, conc_path: tuple, branch: str) -> None:
        release = self.release
        conc = release.case.concurrences[conc_path]
        self._wait(lambda: release.started(conc_path), "every branch to start")
        for earlier in conc.order[:conc.order.index(branch)]:
            name = "smdl " + release.case.key((*conc_path, earlier))
            self._wait(lambda name=name: _thread_named(name) is None, f"branch `{earlier}` to end")
        if release.settled(conc_path):
            self._wait(lambda: False, "preemption")

    def execute(self, userdata):
        release = self.release
        asks_the_run = False
        with release.cond:
            self.preempted = False
            for conc_path, branch in self.chain:
                release.entries[conc_path].arrived.add(branch)
            release.cond.notify_all()
            for conc_path, branch in self.chain:
                self._turn(conc_path, branch)
            outcome = self.script.pop(0) if self.script else self.escape
            if self.preempted:
                # Asked to stop while it waited (by a decision, a branch's fault or the run): its way
                # out. Several leaves woken by one request return in any order, and one of them may
                # be the leaf that asks the run to stop: a leaf's outcome must not depend on which
                # of them takes the lock first (it did: a scripted outcome before the run's request,
                # the escape after it, so the engines "disagreed" on a leaf neither decided).
                outcome = self.escape
            if not self.preempted:
                release.calls += 1
                if release.calls > BUDGET:
                    outcome = self.escape
            self.calls += 1
            if release.case.preempt_at == (self.path, self.calls) and release.request_run_preempt is not None:
                release.run_requested = True
                release.counts["run-level requests"] = release.counts.get("run-level requests", 0) + 1
                asks_the_run = True
            if release.run_requested and not release.case.follow:
                outcome = self.escape
            userdata[f"calls {self.key}"] = self.calls
            if self.branch:
                ended = outcome if isinstance(outcome, str) else FAILED
                release.entries[self.path[:-1]].ended[self.path[-1]] = ended
            release.cond.notify_all()
        if asks_the_run:
            # Still during the call, but with the lock let go: the engine asks each running leaf to
            # stop (request_preempt(), which takes this lock) from a helper thread that it waits
            # for up to a second; asked with the lock held, every such run waited that second out.
            release.request_run_preempt()
        if outcome is None:
            raise RuntimeError(f"scripted failure of `{self.key}`")
        return outcome

    def preempt_requested(self) -> bool:
        """Still asked to stop: only when asked during the call (a request made before it, it serviced)."""
        return self.preempted

    def request_preempt(self) -> None:
        with self.release.cond:
            if self.blocked and not self.preempted:
                self.release.counts["leaves preempted while blocked"] += 1
                if self.chain and len(self.path) > len(self.chain[-1][0]) + 1:
                    self.release.counts["leaves preempted inside a machine branch"] += 1
            self.preempted = True
            self.release.cond.notify_all()
