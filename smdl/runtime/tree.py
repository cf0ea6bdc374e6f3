"""The engine's view of a composed machine: one :class:`Table` per machine, keyed by path.

A composed spec becomes a tree of :class:`Node` objects (one per machine use, since each
use has its own parameter binding); a :class:`TreeTable` holds the root node and a flat
``plan`` of every leaf at every depth keyed by its path shown as ``"PICK/GRASP"``, so the
command-line driver's ``--set PICK/GRASP.arg=value`` and class loading work on it
unchanged. Not embedded in generated executors (see ``smdl/generate/codegen/embed.py``).
"""

from collections.abc import Mapping
from typing import Any

from smdl.runtime.progress import ActiveStates
from smdl.runtime.table import Table

LEAF, MACHINE, CONCURRENCE = "leaf", "machine", "concurrence"

Path = tuple[str, ...]


def path_key(path: Any) -> str:
    """A state address as text: ``("PICK", "GRASP")`` and ``"PICK/GRASP"`` give ``"PICK/GRASP"``."""
    if isinstance(path, str):
        return path
    return "/".join(path)


def path_keys(mapping: Mapping[Any, Any] | None) -> dict[str, Any]:
    """``mapping`` with its keys (names, paths as tuples or ``"A/B"`` text) as ``"A/B"`` text."""
    return {path_key(key): value for key, value in (mapping or {}).items()}


class Branch:
    """One branch of a concurrence: a leaf (its plan entry is in the tree's plan), a machine
    (``node``) or a concurrence (``concurrence``)."""

    __slots__ = ("concurrence", "kind", "name", "node", "path")

    def __init__(self, name: str, path: Path, kind: str, node: "Node | None",
                 concurrence: "Concurrence | None" = None) -> None:
        self.name = name
        self.path = path
        self.kind = kind
        self.node = node
        self.concurrence = concurrence


class Concurrence:
    """A concurrence state: its branches in document order, the outcome map, default and preemption."""

    __slots__ = ("branches", "default", "outcome_map", "path", "preempt")

    def __init__(self, path: Path, branches: dict[str, Branch], outcome_map: Mapping[str, Mapping[str, Any]],
                 default: str, preempt: str) -> None:
        self.path = path
        self.branches = branches
        self.outcome_map = outcome_map
        self.default = default
        self.preempt = preempt

    @property
    def outcomes(self) -> tuple[str, ...]:
        return (*self.outcome_map, self.default)

    def walk(self) -> "list[Concurrence]":
        """This concurrence and every concurrence that is a branch of it, at any depth (document order)."""
        found = [self]
        for branch in self.branches.values():
            if branch.concurrence is not None:
                found += branch.concurrence.walk()
        return found


class Node:
    """One machine of the tree: its table (leaves in ``table.plan``), the kind of each state and
    the nested machines and concurrences of its composite states."""

    __slots__ = ("concurrences", "kinds", "machines", "path", "table")

    def __init__(self, path: Path, table: Table, kinds: dict[str, str], machines: "dict[str, Node]",
                 concurrences: dict[str, Concurrence]) -> None:
        self.path = path
        self.table = table
        self.kinds = kinds
        self.machines = machines
        self.concurrences = concurrences

    @property
    def sm_id(self) -> str:
        return self.table.sm_id

    def walk(self) -> "list[Node]":
        """This node and every node below it, branches included."""
        found, stack = [], [self]
        while stack:
            node = stack.pop()
            found.append(node)
            stack.extend(node.machines.values())
            for outer in node.concurrences.values():
                for concurrence in outer.walk():
                    stack.extend(b.node for b in concurrence.branches.values() if b.node is not None)
        return found


class TreeTable:
    """A composed machine as the engine sees it; duck-types :class:`Table` for the driver.

    ``start`` is empty for a run from the initial state; a resumed run (:meth:`resumed`) enters
    the machines on that path down to its last state, each at the state the path names.
    """

    def __init__(self, spec: Any, overrides: Mapping[str, Mapping[str, Any]] | None = None) -> None:
        self.spec = spec
        self.start: Path = ()
        self.overrides = {key: dict(value) for key, value in path_keys(overrides).items()}
        self.plan: dict[str, tuple[str, str, Mapping[str, Any]]] = {}
        self.root = self._node(spec, ())
        table = self.root.table
        self.sm_id, self.initial, self.outcomes, self.success = table.sm_id, table.initial, table.outcomes, table.success
        self.transitions = table.transitions

    def with_arguments(self, overrides: Mapping[str, Mapping[str, Any]]) -> "TreeTable":
        """A copy whose leaves get ``overrides[path]`` on top of their arguments."""
        merged = {key: dict(value) for key, value in self.overrides.items()}
        for key, value in path_keys(overrides).items():
            merged.setdefault(key, {}).update(value)
        copy = TreeTable(self.spec, merged)
        copy.start = self.start
        return copy

    def resumed(self, path: Path) -> "TreeTable":
        """A copy whose run starts at ``path`` (checked by :meth:`resume_problem`)."""
        copy = TreeTable(self.spec, self.overrides)
        copy.start = tuple(path)
        return copy

    def resume_problem(self, path: Path) -> str | None:
        """Why a run cannot start at ``path`` (None when it can): each name a state of the machine
        before it, only the last a leaf or a concurrence (a concurrence is entered whole)."""
        node: Node | None = self.root
        for depth, name in enumerate(path):
            if node is None or name not in node.kinds:
                return f"the spec no longer has state `{path_key(path[:depth + 1])}`"
            kind = node.kinds[name]
            last = depth == len(path) - 1
            if kind == MACHINE:
                node = node.machines[name]
                if last:
                    return None
            elif not last:
                what = "a concurrence" if kind == CONCURRENCE else "not a nested machine"
                return f"state `{path_key(path[:depth + 1])}` is {what} now, so `{path_key(path)}` is not in it"
        return None if path else "the checkpoint names no state"

    def start_points(self) -> dict[Path, str]:
        """For a resumed run: the state each machine on the start path is entered at, by the machine's path."""
        return {self.start[:depth]: name for depth, name in enumerate(self.start)}

    def active_states(self) -> ActiveStates:
        """What the progress line of a composed run follows (flat runs need none of it)."""
        return ActiveStates(self)

    def structure(self) -> list[dict[str, str]]:
        return self.root.table.structure()

    def machines(self) -> dict[str, list[dict[str, str]]]:
        """Each machine's transitions keyed by its path (``""`` for the root), for ``started``."""
        return {path_key(node.path): node.table.structure() for node in self.root.walk()}

    def leaf(self, path: Path, spec_state: Any, arguments: Mapping[str, Any]) -> None:
        merged = dict(arguments)
        merged.update(self.overrides.get(path_key(path), {}))
        self.plan[path_key(path)] = (spec_state.module, spec_state.class_name, merged)

    def _node(self, spec: Any, path: Path) -> Node:
        kinds: dict[str, str] = {}
        machines: dict[str, Node] = {}
        concurrences: dict[str, Concurrence] = {}
        local: dict[str, tuple[str, str, Mapping[str, Any]]] = {}
        for name, state in spec.descriptions.items():
            where = (*path, name)
            kinds[name] = state.kind
            if state.kind == MACHINE:
                machines[name] = self._node(state.machine, where)
            elif state.kind == CONCURRENCE:
                concurrences[name] = self._concurrence(state.concurrence, where, spec)
            else:
                self.leaf(where, state, spec.state_arguments(name))
                local[name] = self.plan[path_key(where)]
        transitions = {name: dict(state.transitions) for name, state in spec.descriptions.items()}
        table = Table(spec.sm_id, spec.initial_state, spec.outcomes, transitions, local,
                      spec.default_success_outcomes())
        return Node(path, table, kinds, machines, concurrences)

    def _concurrence(self, concurrence: Any, path: Path, owner: Any) -> Concurrence:
        branches: dict[str, Branch] = {}
        for name, branch in concurrence.branches.items():
            where = (*path, name)
            if branch.kind == MACHINE:
                branches[name] = Branch(name, where, MACHINE, self._node(branch.machine, where))
            elif branch.kind == CONCURRENCE:  # its leaves take the arguments of the machine it is in
                branches[name] = Branch(name, where, CONCURRENCE, None, self._concurrence(branch.concurrence, where, owner))
            else:
                arguments = dict(owner.arguments)
                arguments.update(branch.arguments)
                self.leaf(where, branch, arguments)
                branches[name] = Branch(name, where, LEAF, None)
        return Concurrence(path, branches, concurrence.outcome_map, concurrence.default_outcome, concurrence.preempt)
