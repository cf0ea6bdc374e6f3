"""A runnable machine built from a validated :class:`smdl.language.model.MachineSpec`."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from smdl.runtime.errors import SpecError
from smdl.runtime.loading import load_classes, run_context
from smdl.runtime.loop import run_machine
from smdl.runtime.prepare import declared_problems
from smdl.runtime.table import Preemption, Result, Settings, Table
from smdl.runtime.tree import TreeTable, path_keys


def table_of(spec) -> Table:
    """The engine's view of ``spec``'s root machine: its transitions, and how to build each leaf.

    For a flat spec (a tree of one machine of leaves) this is every state; a composed
    spec's nested machines and concurrences are its :class:`TreeTable`'s.
    """
    return TreeTable(spec).root.table


class Machine:
    """A machine ready to run, any number of times.

    ``states`` maps state names to ready objects with ``execute(userdata) -> str``;
    those states are neither imported nor constructed. ``arguments`` maps state names
    to constructor arguments that override the spec's. In a composed spec both take
    paths too (``"PICK/GRASP"`` or ``("PICK", "GRASP")``), and a ready object may replace
    a whole nested machine. ``context`` adds run-context
    entries (constructor parameters filled by name); ``construct`` (``lazy``/``eager``),
    ``preempt`` (``end``/``follow``) and ``check_keys`` are explained in docs/runtime.md.
    ValueError for an unknown ``construct`` or ``preempt``.
    """

    def __init__(
        self,
        spec,
        states: Mapping[str, Any] | None = None,
        arguments: Mapping[str, Mapping[str, Any]] | None = None,
        context: Mapping[str, Any] | None = None,
        construct: str = "lazy",
        preempt: str = "end",
        check_keys: bool = True,
    ) -> None:
        self.spec = spec
        self.states = path_keys(states)
        tree = TreeTable(spec, arguments)
        # a tree of one machine of leaves runs its root table in the flat loop (as executors do)
        self.table: Table | TreeTable = tree if spec.is_composite else tree.root.table
        self.settings = Settings(context, construct, preempt, check_keys)
        self.preemption = Preemption()

    @property
    def sm_id(self) -> str:
        return self.spec.sm_id

    def check(self) -> list[str]:
        """Import every state class now; the problems a run would report before its first state
        (empty when none): imports, signatures, outcomes declared on the classes."""
        if isinstance(self.table, TreeTable):
            from smdl.runtime.composed import check_tree

            return check_tree(self.table, self.states, self.settings)
        context = run_context(self.sm_id, "", None, self.settings.context)
        classes, problems = load_classes(self.table.plan, self.states, context)
        return problems or declared_problems(self.table, classes, self.states)

    def run(
        self,
        userdata: Any = None,
        on_event: Callable[[dict], Any] | None = None,
        success: Iterable[str] | None = None,
    ) -> Result:
        """Run once from the initial state; a fault of a state ends it with an ERROR result.

        ``userdata`` is a mapping (copied into a fresh blackboard) or a
        :class:`~smdl.runtime.Userdata` (used as is). ``success`` overrides the spec's
        success outcomes (ValueError for an undeclared one). The result's ``path_trace``
        lists the path of every state entered, at every depth.
        """
        from smdl.runtime.composed import flat_result, run_tree

        if isinstance(self.table, TreeTable):
            return run_tree(self.table, userdata, on_event, success, self.states, self.preemption, self.settings)
        return flat_result(
            run_machine(self.table, userdata, on_event, success, self.states, self.preemption, self.settings))

    def request_preempt(self) -> None:
        """Ask the running state to stop; the run then ends as PREEMPTED. Thread-safe."""
        self.preemption.request()

    def __repr__(self) -> str:
        return f"Machine({self.sm_id!r}, {len(self.table.plan)} states)"

    def runner(self):
        """``runner(table, userdata, on_event, success, settings)`` for the command-line driver."""
        from smdl.runtime.composed import run_tree

        def run(table, board, on_event, chosen, settings):
            go = run_tree if isinstance(table, TreeTable) else run_machine
            return go(table, board, on_event, chosen, self.states, self.preemption, settings)

        return run


def load(path) -> Machine:
    """Validate the spec at ``path`` and build its machine; :class:`SpecError` when it, or any
    file it references, has errors (as ``smdl validate`` and ``smdl run`` refuse it)."""
    from smdl.validate import Session, Source

    return _machine(Session().validate(Source(str(path))), str(path))


def loads(text: str, filename: str = "<string>") -> Machine:
    """Like :func:`load`, from spec text; ``filename`` names it in diagnostics."""
    from smdl.validate import Session, Source

    return _machine(Session().validate(Source(filename, text)), filename)


def _machine(checked, path: str) -> Machine:
    if not checked.usable:
        found = [(result.path, d) for result in checked.results for d in result.diagnostics]
        shown = [(where, d) for where, d in found if d.severity == "error"] or found
        raise SpecError(path, [d for _, d in shown], [path if where == checked.path else where for where, _ in shown])
    return Machine(checked.spec)
