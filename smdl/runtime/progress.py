"""What the progress line says: the states running now, at every depth, for a composed run.

A composed run's events say when a composite is entered and left (``state_entered`` /
``state_exited``) and when a state returns (``transition``), each with its ``path``; a
leaf emits nothing when it starts. :class:`ActiveStates` keeps the set of active paths
from those events, and takes from the run's table only what no event says: each
machine's initial state and states, and each concurrence's branches. So ``smdl run`` and
a composed executor, which emit the same events over the same table, show the same line:
``MOVE_WHILE_SCANNING{MOVE, SCAN/DETECT}`` for two branches running (the machine branch
SCAN in its state DETECT), ``PICK/GRASP`` inside a nested machine.

Standard library only: composed executors embed this module (flat ones do not need it;
the terminal asks the table for it, see :meth:`smdl.runtime.tree.TreeTable.active_states`).
"""

from typing import Any

Steps = tuple[str, ...]  # a state path (named so as not to clash with `Path` of smdl.runtime.tree when embedded)


class ActiveStates:
    """The active states of a composed run, fed its events in the order they were written."""

    def __init__(self, table: Any) -> None:
        self.initials: dict[Steps, str] = {}
        self.states: dict[Steps, dict[str, int]] = {}
        self.branches: dict[Steps, tuple[str, ...]] = {}
        for node in table.root.walk():
            path = tuple(node.path)
            self.initials[path] = node.table.initial
            self.states[path] = {name: index for index, name in enumerate(node.table.transitions)}
            for concurrence in node.concurrences.values():
                self.branches[tuple(concurrence.path)] = tuple(concurrence.branches)
        self.active: set[Steps] = set()
        self.reached: str | None = None  # the root's outcome, once the root machine has ended

    def update(self, event: dict) -> None:
        """Take one event into account; events without a path (``feedback`` of the root) change nothing."""
        kind = event.get("event")
        if kind == "started":
            self.active = {(event["initial"],)}
            return
        path = event.get("path")
        if not path:
            return
        where = tuple(path)
        if kind == "state_entered":
            self.active.add(where)
            if event.get("kind") == "concurrence":
                self.active.update((*where, branch) for branch in self.branches.get(where, ()))
            elif where in self.initials:
                self.active.add((*where, self.initials[where]))
        elif kind == "state_exited":
            self._leave(where)
        elif kind == "transition":
            self._leave(where)
            target = event.get("target")
            machine = where[:-1]
            if target is not None and target in self.states.get(machine, ()):
                self.active.add((*machine, target))
            elif target is not None and not machine:
                self.reached = target

    def _leave(self, where: Steps) -> None:
        size = len(where)
        self.active = {path for path in self.active if path[:size] != where}

    def text(self) -> str:
        """The active states as one line: ``A/B`` inside a machine, ``C{X, Y/Z}`` for a concurrence's branches."""
        shown = ", ".join(self._show(path) for path in self._children(()))
        return shown or (self.reached or "")

    def _children(self, parent: Steps) -> list[Steps]:
        size = len(parent) + 1
        found = [path for path in self.active if len(path) == size and path[:-1] == parent]
        order = self.branches.get(parent)
        if order is not None:
            return sorted(found, key=lambda path: order.index(path[-1]) if path[-1] in order else len(order))
        rank = self.states.get(parent, {})
        return sorted(found, key=lambda path: (rank.get(path[-1], len(rank)), path[-1]))

    def _show(self, path: Steps) -> str:
        inner = self._children(path)
        if not inner:
            return path[-1]
        if path in self.branches:
            return f"{path[-1]}{{{', '.join(self._show(child) for child in inner)}}}"
        return f"{path[-1]}/{'/'.join(self._show(child) for child in inner)}"
