"""A composed machine rebuilt from plain data, for generated executors that carry no spec.

The generator resolves the tree (inheritance, references, parameters) and writes it as
three literals: ``MACHINES`` (per machine path, its id, initial state, outcomes, success
outcomes and each state's kind and transitions), ``CONCURRENCES`` (per concurrence path,
its branch kinds, outcome map, default and preemption) and ``PLAN`` (per leaf path, its
module, class and bound arguments). :class:`FrozenSpec` reads them back with the few
attributes :class:`~smdl.runtime.tree.TreeTable` reads of a bound spec, so the executor
builds its tree with the runtime's own code. Embedded only in composite executors.
"""

from collections.abc import Mapping
from typing import Any

from smdl.runtime.tree import CONCURRENCE, MACHINE, path_key


class FrozenState:
    """One state or branch: its kind, transitions, and its leaf entry or nested machine."""

    __slots__ = ("arguments", "class_name", "concurrence", "kind", "machine", "module", "transitions")

    def __init__(self, kind: str, transitions: Mapping[str, str]) -> None:
        self.kind = kind
        self.transitions = dict(transitions)
        self.module = ""
        self.class_name = ""
        self.arguments: dict[str, Any] = {}
        self.machine: FrozenSpec | None = None
        self.concurrence: FrozenConcurrence | None = None


class FrozenConcurrence:
    """A concurrence's branches (as :class:`FrozenState`), outcome map, default and preemption."""

    __slots__ = ("branches", "default_outcome", "outcome_map", "preempt")

    def __init__(self, branches: dict[str, FrozenState], outcome_map: Mapping[str, Mapping[str, Any]],
                 default_outcome: str, preempt: str) -> None:
        self.branches = branches
        self.outcome_map = outcome_map
        self.default_outcome = default_outcome
        self.preempt = preempt


class FrozenTree:
    """The three literals of a composite executor, read together."""

    def __init__(self, machines: Mapping[str, Mapping[str, Any]], concurrences: Mapping[str, Mapping[str, Any]],
                 plan: Mapping[str, tuple[str, str, Mapping[str, Any]]]) -> None:
        self.machines = machines
        self.concurrences = concurrences
        self.plan = plan

    def state(self, where: tuple[str, ...], kind: str, transitions: Mapping[str, str]) -> FrozenState:
        state = FrozenState(kind, transitions)
        key = path_key(where)
        if kind == MACHINE:
            state.machine = FrozenSpec(self, where)
        elif kind == CONCURRENCE:
            entry = self.concurrences[key]
            branches = {name: self.state((*where, name), branch_kind, {})
                        for name, branch_kind in entry["branches"].items()}
            state.concurrence = FrozenConcurrence(branches, entry["outcome_map"], entry["default"], entry["preempt"])
        else:
            module, class_name, arguments = self.plan[key]
            state.module, state.class_name, state.arguments = module, class_name, dict(arguments)
        return state


class FrozenSpec:
    """One machine of the tree with the attributes of a bound ``MachineSpec`` that the engine reads."""

    def __init__(self, tree: FrozenTree, path: tuple[str, ...] = ()) -> None:
        entry = tree.machines[path_key(path)]
        self.path = path
        self.sm_id: str = entry["sm_id"]
        self.initial_state: str = entry["initial"]
        self.outcomes: list[str] = list(entry["outcomes"])
        self.success: list[str] = list(entry["success"])
        self.arguments: dict[str, Any] = {}  # already merged into every leaf's plan entry
        self.descriptions = {
            name: tree.state((*path, name), kind, transitions)
            for name, (kind, transitions) in entry["states"].items()
        }

    def default_success_outcomes(self) -> list[str]:
        return list(self.success)

    def state_arguments(self, state_name: str) -> dict[str, Any]:
        return dict(self.descriptions[state_name].arguments)
