"""A concurrence state (rule R5): its branches run in threads, the outcome map decides.

Each branch runs in a ``threading.Thread``; the engine (the thread that entered the
concurrence) waits on one condition variable, and every branch's termination is recorded
under its lock, in the order they happen. Entries are evaluated after each termination
in document order; with ``preempt = "on_decision"`` the first satisfied one decides and the
undecided branches are asked to stop and joined. A branch that raises (or returns a
non-string) ends the run ERROR after the others were preempted and joined; run-level
preemption reaches every running leaf below and ends the run PREEMPTED. A branch that is
itself a concurrence is a :class:`ConcurrentState` run inside the branch's thread: its own
branches get their own threads and its outcome is the branch's outcome. A branch that
ignores preemption cannot be killed: the concurrence then waits for it (documented in
docs/runtime.md).
"""

import threading
import time
import traceback
from typing import Any

from smdl.runtime.loading import Builder
from smdl.runtime.nested import Ended, Level, TreeRun
from smdl.runtime.prepare import call_quietly
from smdl.runtime.table import ERROR, PREEMPTED, ask_to_stop
from smdl.runtime.text import describe, plain_outcome, safe_repr
from smdl.runtime.tree import CONCURRENCE, MACHINE, Branch, Concurrence, path_key


class BranchControl:
    """Preemption of one branch: requested when the run (or the enclosing branch) is, or when
    the concurrence stops this branch after its decision or another branch's error.

    With ``--preempt follow`` a branch whose state serviced the request (``serviced``) runs on
    as usual; the request of the run is over only once every branch that saw it serviced it
    (:meth:`ConcurrentState.execute`), as SMACH's Concurrence does.
    """

    __slots__ = ("local", "parent", "serviced")

    def __init__(self, parent: Any) -> None:
        self.parent = parent
        self.local = False
        self.serviced = False

    @property
    def requested(self) -> bool:
        return self.local or (self.parent.requested and not self.serviced)

    @requested.setter
    def requested(self, value: bool) -> None:  # cleared (--preempt follow) when a state serviced the request
        self.local = value
        if not value and self.parent.requested:
            self.serviced = True

    def reset(self) -> None:
        """Before each entry of the concurrence: no stop asked, nothing serviced yet."""
        self.local = False
        self.serviced = False


class BranchRunner:
    """One branch at run time: a leaf object, a nested machine's level or an inner concurrence,
    and how it ended."""

    def __init__(self, owner: "ConcurrentState", branch: Branch) -> None:
        self.branch = branch
        self.control = BranchControl(owner.control)
        self.level: Level | None = None
        self.inner: ConcurrentState | None = None
        self.state: Any = None
        self.run: TreeRun | None = None
        self.saw = False  # the run's preemption request was set when this branch ended
        parent = owner.level
        self.paths = parent.shared.paths
        self.sm_id = parent.node.sm_id  # the machine the concurrence (and so each branch) is in
        key = path_key(branch.path)
        composite = key not in owner.ready  # a ready object replaces a whole composite branch
        if composite and branch.kind == CONCURRENCE:
            assert branch.concurrence is not None
            events = TreeRun(parent.shared, owner.path, self.sm_id, parent.run.board, parent.run.seq, [], self.control)
            self.inner = ConcurrentState(parent, branch.name, branch.concurrence, events, self.control)
        elif composite and branch.kind == MACHINE:
            assert branch.node is not None
            self.level = parent.below(branch.node, self.control)
            if parent.shared.settings.construct == "eager":
                fault = self.level.prepare()
                if fault is not None:
                    raise fault
        else:
            self.run = TreeRun(parent.shared, owner.path, parent.node.sm_id, parent.run.board, parent.run.seq,
                               [branch.name], self.control)
            self.state = owner.ready[key] if key in owner.ready else self._build(owner)

    def _build(self, owner: "ConcurrentState") -> Any:
        key = path_key(self.branch.path)
        shared = owner.level.shared
        server = owner.level.server
        builder = Builder({self.branch.name: shared.plan[key]}, {self.branch.name: shared.classes[key]},
                          owner.level.node.sm_id, server, shared.settings.context, shared.settings.save_state)
        return builder(self.branch.name)

    def preempt(self) -> None:
        self.control.local = True
        if self.level is not None:
            self.level.preempt()
        elif self.inner is not None:
            self.inner.request_preempt()
        else:
            ask_to_stop(self.state)

    def go(self) -> tuple[str | None, str | None, str | None]:
        """Run the branch once: ``(outcome, ERROR / PREEMPTED or None, message)``; never raises."""
        self.paths.append(self.branch.path)
        if self.level is not None:
            done = self._machine(self.level)
        elif self.inner is not None:
            done = self._concurrence(self.inner)
        else:
            done = self._leaf()
        self.saw = bool(self.control.parent.requested)
        return done

    def _concurrence(self, inner: "ConcurrentState") -> tuple[str | None, str | None, str | None]:
        try:
            return inner.execute(None), None, None
        except Ended as ended:  # its own events (error, state_exited) are written already
            _, failure, message, _ = ended.ending
            return None, failure, message

    def _machine(self, level: Level) -> tuple[str | None, str | None, str | None]:
        bracket = _Bracket(level, self.branch, self.sm_id)
        bracket.enter()
        outcome, failure, message, _ = level.steps()
        bracket.exit(outcome, failure)
        return outcome, failure, message if failure else None

    def _leaf(self) -> tuple[str | None, str | None, str | None]:
        run, name = self.run, self.branch.name
        assert run is not None
        follow = run.settings.preempt == "follow"
        if self.control.requested:
            if not follow:
                return None, PREEMPTED, f"preempted in state `{path_key(self.branch.path)}`"
            ask_to_stop(self.state)  # as the loop does: asked to stop before it runs
        entered = time.time()
        try:
            returned = self.state.execute(run.view(name, self.state))
        except KeyboardInterrupt:  # as in a flat machine: the run ends PREEMPTED (ConcurrentState.execute)
            raise
        except BaseException as exc:  # noqa: BLE001 -- a branch's fault ends the run as data
            message = f"state `{path_key(self.branch.path)}` raised {describe(exc)}"
            run.fault(name, message, traceback.format_exc())
            return None, ERROR, message
        outcome = plain_outcome(returned)
        run.stopped(name, returned, entered)
        if follow and self.control.requested and call_quietly(self.state, "preempt_requested") is False:
            self.control.requested = False
        if outcome is None:
            message = (f"state `{path_key(self.branch.path)}` returned {safe_repr(returned)} "
                       f"({type(returned).__name__}) instead of an outcome name")
            run.fault(name, message, None)
            return None, ERROR, message
        return outcome, None, None


class _Bracket:
    """``state_entered``/``state_exited`` of a machine branch, tagged with the branch's path."""

    def __init__(self, level: Level, branch: Branch, sm_id: str) -> None:
        self.run = TreeRun(level.shared, branch.path[:-1], sm_id, level.run.board, level.run.seq, [], level.control)
        self.name = branch.name

    def enter(self) -> None:
        self.run.bracket(self.name, MACHINE)

    def exit(self, outcome: str | None, failure: str | None) -> None:
        self.run.bracket(self.name, MACHINE, outcome, failure)


class ConcurrentState:
    """A concurrence state of a machine (built on first entry, its branch objects with it), or a
    concurrence that is a branch of another: then ``spec``, the ``run`` its own events are written
    with (tagged with the outer concurrence's path) and the branch's preemption ``control`` are given."""

    def __init__(self, level: Level, name: str, spec: Concurrence | None = None, run: TreeRun | None = None,
                 control: Any = None) -> None:
        self.level = level
        self.name = name
        self.spec = spec if spec is not None else level.node.concurrences[name]
        self.run = run if run is not None else level.run
        self.control = control if control is not None else level.control
        self.path = self.spec.path
        self.ready = level.shared.ready
        self.runners = [BranchRunner(self, branch) for branch in self.spec.branches.values()]
        self.running: list[BranchRunner] = []
        self.interrupted: list[str] = []  # branches a KeyboardInterrupt ended, on the last entry

    def get_registered_outcomes(self) -> list[str]:
        return list(dict.fromkeys(self.spec.outcomes))

    def request_preempt(self) -> None:
        for runner in list(self.running):
            runner.preempt()

    def execute(self, userdata: Any) -> str:
        run = self.run
        run.bracket(self.name, CONCURRENCE)
        ended, entry, outcome, asked, failure = self._run_branches()
        follow = self.level.shared.settings.preempt == "follow"
        if failure is None and self.control.requested and not follow:
            failure = (PREEMPTED, f"preempted in state `{path_key(self.path)}`")
        saw = [runner for runner in self.runners if runner.saw]
        if follow and saw and all(runner.control.serviced for runner in saw):
            self.control.requested = False  # every branch that saw the request serviced it
        if failure is not None:
            run.bracket(self.name, CONCURRENCE, None, failure[0])
            if self.interrupted:  # one rule at every depth: a KeyboardInterrupt ends the run PREEMPTED and propagates
                raise KeyboardInterrupt(failure[1])
            raise Ended((None, failure[0], failure[1], self.name))
        if run.emit is not None:
            run.emit({
                "event": "concurrence_decided", "seq": next(run.seq), "stamp": time.time(),
                "state": self.name, "outcome": outcome, "entry": entry,
                "branch_outcomes": {r.branch.name: ended[r.branch.name][0] for r in self.runners},
                "preempted": asked,
            })
        run.bracket(self.name, CONCURRENCE, outcome)
        return outcome

    def _run_branches(self) -> tuple[dict, str | None, str, list[str], tuple[str, str | None] | None]:
        """Start every branch, wait on one condition, decide; every thread has ended on return."""
        condition = threading.Condition()
        ended: dict[str, tuple[str | None, str | None, str | None]] = {}
        order: list[str] = []
        interrupted = self.interrupted = []

        def body(runner: BranchRunner) -> None:
            try:
                done = runner.go()
            except KeyboardInterrupt:  # raised in the branch's thread: the engine's thread raises it again
                done = (None, PREEMPTED, f"interrupted in state `{path_key(runner.branch.path)}`")
                interrupted.append(runner.branch.name)
            except BaseException as exc:  # noqa: BLE001 -- never lose a branch's end: the engine waits on it
                done = (None, ERROR, f"branch `{path_key(runner.branch.path)}` failed: {describe(exc)}")
            with condition:
                ended[runner.branch.name] = done
                order.append(runner.branch.name)
                condition.notify_all()

        for runner in self.runners:
            runner.control.reset()  # a stop asked of a branch on the previous entry is not asked again
        self.running = list(self.runners)
        threads = [threading.Thread(target=body, args=(r,), name=f"smdl {path_key(r.branch.path)}", daemon=True)
                   for r in self.runners]
        for thread in threads:
            thread.start()
        decision, asked, failure = self._wait(condition, ended, order)
        for thread in threads:
            thread.join()
        self.running = []
        entry = decision if decision is not None else self._first_satisfied(ended)
        outcome = entry if entry is not None else self.spec.default
        return ended, entry, outcome, asked, failure

    def _wait(self, condition: threading.Condition, ended: dict, order: list[str]):
        """Evaluate after each termination, in order; stop the others on a decision or an error."""
        decision: str | None = None
        failure: tuple[str, str | None] | None = None
        asked: list[str] = []
        checked = 0
        with condition:
            while True:
                while checked < len(order):
                    name = order[checked]
                    checked += 1
                    _, failed, message = ended[name]
                    if failure is None and (failed == ERROR or name in self.interrupted):
                        failure = (failed, message)  # type: ignore[assignment]
                    elif decision is None and failure is None and self.spec.preempt == "on_decision":
                        decision = self._first_satisfied({n: ended[n] for n in order[:checked]})
                    if (failure is not None or decision is not None) and not asked:
                        asked = [r.branch.name for r in self.runners if r.branch.name not in ended]
                        for runner in self.runners:
                            if runner.branch.name in asked:
                                runner.preempt()
                if len(ended) == len(self.runners):
                    return decision, asked, failure
                condition.wait(0.5)  # a timeout so that signals (Ctrl-C) are handled while waiting

    def _first_satisfied(self, ended: dict) -> str | None:
        """The first entry (document order) whose every named branch ended with a listed outcome."""
        for entry, wanted in self.spec.outcome_map.items():
            if all(branch in ended and ended[branch][0] in outcomes for branch, outcomes in wanted.items()):
                return entry
        return None
