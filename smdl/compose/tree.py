"""The bound tree of a root machine (rules R3 and R4), built without recursion.

Each use of a machine becomes its own :class:`smdl.language.model.MachineSpec` with its
``path`` (state names from the root), its parameter binding applied: the machine's
defaults overlaid by the using state's arguments (themselves bound in the user's
machine), and every ``{ param = "N" }`` of its arguments replaced, recursively into
arrays and tables. A ``machine`` state's ``arguments`` are that binding.
"""

from __future__ import annotations

from smdl.language.model import CONCURRENCE, LEAF, MACHINE, ConcurrenceSpec, MachineSpec, StateSpec
from smdl.language.values import kind_of, reference

LIMIT = 100_000  # machines in one tree: reuse can grow a tree exponentially


_new = object.__new__


class TooLarge(Exception):
    """The tree would hold more than :data:`LIMIT` machines."""


class NotATable(ValueError):
    """A whole arguments table written ``{ param = "N" }`` is bound to a value that is not a table
    (a ``--param`` value, or a generator's placeholder): nothing can be merged from it."""

    def __init__(self, parameter: str, where: str, value) -> None:
        super().__init__(f"parameter `{parameter}` is the whole arguments table of {where}, so its value must be "
                         f"a table of arguments, not {kind_of(value)}")
        self.parameter = parameter
        self.value = value


def instantiate(spec: MachineSpec, binding: dict | None = None) -> MachineSpec:
    """The bound tree of the unbound ``spec`` (a resolved body's), with ``binding`` for its parameters."""
    made = 0
    root_binding = dict(spec.parameters or {})
    root_binding.update(binding or {})
    root = _copy(spec, (), root_binding)
    root.unbound = spec
    work = [(root, spec, root_binding)]
    while work:
        bound, source, values = work.pop()
        for state_name, state in source.descriptions.items():
            if state.kind == LEAF:
                continue  # nothing nested in it: the commonest state, passed over without a generator
            copy = bound.descriptions[state_name]
            for nested_copy, nested, path in _nested(copy, state, bound.path + (state_name,)):
                made += 1
                if made > LIMIT:
                    raise TooLarge(path)
                child_values = dict(nested.machine.parameters or {})
                child_values.update(nested_copy.arguments)
                nested_copy.arguments = child_values
                nested_copy.machine = _copy(nested.machine, path, child_values)
                work.append((nested_copy.machine, nested.machine, child_values))
    return root


def _nested(copy, state, path):
    """``(bound StateSpec, unbound StateSpec, path)`` of the machine states within ``state``."""
    pairs = [(copy, state, path)]
    while pairs:
        bound, source, where = pairs.pop()
        if source.kind == MACHINE and source.machine is not None:
            yield bound, source, where
        elif source.kind == CONCURRENCE:
            for branch_name, branch in source.concurrence.branches.items():
                pairs.append((bound.concurrence.branches[branch_name], branch, where + (branch_name,)))


def _copy(spec: MachineSpec, path, values) -> MachineSpec:
    bind = spec.parameters is not None
    descriptions = {n: _state(s, values, bind) for n, s in spec.descriptions.items()}
    arguments = _table(spec.arguments, values, "machine", spec.sm_id) if bind else spec.arguments
    copy = MachineSpec(spec.sm_id, spec.states, spec.outcomes, descriptions, arguments, spec.success_outcomes, spec.unsound, values if bind else spec.parameters)
    copy.path = path
    copy.source_path = spec.source_path
    return copy


def _state(state: StateSpec, values, bind) -> StateSpec:
    arguments = state.arguments
    if not bind:
        arguments = dict(arguments)
    elif arguments and not (len(arguments) == 1 and "param" in arguments):  # `_table`, inline: it is a table
        arguments = _bind(arguments, values)
    else:
        arguments = _table(arguments, values, "state", state.name)
    # every slot copied directly (StateSpec.__init__ would set most of them twice): one per state of the tree
    copy = _new(StateSpec)
    copy.name, copy.module, copy.class_name, copy.initial = state.name, state.module, state.class_name, state.initial
    copy.transitions, copy.arguments, copy.sound, copy.named = state.transitions, arguments, state.sound, state.named
    copy.kind, copy.reference, copy.bodies, copy.possible = state.kind, state.reference, state.bodies, state.possible
    copy.machine = state.machine  # replaced by the bound copy for machine states
    copy.concurrence = None
    if state.concurrence is not None:
        source = state.concurrence
        branches = {n: _state(b, values, bind) for n, b in source.branches.items()}
        copy.concurrence = ConcurrenceSpec(branches, source.outcome_map, source.default_outcome, source.preempt)
        copy.concurrence.singles = source.singles
    return copy


def _bind(arguments: dict, values) -> dict:
    """``substitute(arguments, values)`` of a table that is no reference itself, with the commonest
    value, ``{ param = "N" }`` with N bound, replaced in place of a call (once per argument of the tree)."""
    bound = {}
    for key, value in arguments.items():
        if type(value) is dict and len(value) == 1:
            parameter = value.get("param")
            if type(parameter) is str and parameter in values:
                bound[key] = values[parameter]
                continue
        bound[key] = substitute(value, values) if isinstance(value, (dict, list)) else value
    return bound


def _table(arguments, values, what: str, name: str) -> dict:
    """``arguments`` (of the state or machine ``name``) with its references replaced; it must stay a table."""
    bound = substitute(arguments, values)
    if not isinstance(bound, dict):
        raise NotATable(reference(arguments) or "?", f"{what} `{name}`", bound)
    return bound


def substitute(value, values):
    """``value`` with every ``{ param = "N" }`` (N bound) replaced by ``values[N]``.

    Tables and arrays are copied; other values are shared (they are immutable).
    """
    if isinstance(value, dict):
        if len(value) == 1:  # `reference(value) in values`, inline: this runs for every table of the tree
            parameter = value.get("param")
            if isinstance(parameter, str) and parameter in values:
                return values[parameter]
        return {k: substitute(v, values) if isinstance(v, (dict, list)) else v for k, v in value.items()}
    if isinstance(value, list):
        return [substitute(v, values) if isinstance(v, (dict, list)) else v for v in value]
    return value
