"""The leaves of a bound tree as the ``--source`` checks see them, at every depth.

Each bound machine of the tree (the root, every use of a machine as a state or a
concurrence branch) is a :class:`Scope`: the body whose text it is (so findings go
into the file that declares them), the site that uses it, and its leaves. A
:class:`Leaf` is a state or a leaf branch of a concurrence with its class lookup, its
constructor arguments as bound for this use (the machine's global ``[arguments]``
overlaid by its own) and its key path in the body. The userdata certainly written
when a leaf starts flows down the tree: one blackboard serves the whole run.
"""

from __future__ import annotations

from smdl.language.model import CONCURRENCE, GRAPH, INITIAL, LEAF, MACHINE, NAMES
from smdl.source import Lookup, lookup
from smdl.source.flow import ALL, entries


class Leaf:
    """A state or concurrence branch run by a class, in one use of its machine."""

    __slots__ = ("name", "state", "key", "arguments", "found", "concurrence", "known")

    def __init__(self, name, state, key, arguments, found, concurrence=None):
        self.name = name  # the state's or branch's name
        self.state = state  # its bound StateSpec
        self.key = key  # key path of its table, relative to the body
        self.arguments = arguments  # constructor arguments as bound for this use
        self.found: Lookup = found
        self.concurrence = concurrence  # a branch: (ConcurrenceSpec, key of the `concurrence` table); None for a state
        self.known = ALL  # userdata keys certainly written when it starts (ALL: unknown)

    @property
    def is_branch(self) -> bool:
        return self.concurrence is not None


class Scope:
    """One bound machine of the tree: its body, the site using it, its leaves."""

    __slots__ = ("machine", "body", "site", "leaves", "start")

    def __init__(self, machine, body, site, start):
        self.machine = machine  # the bound MachineSpec
        self.body = body  # smdl.compose.bodies.Body holding its text; None: the file result's own root
        self.site = site  # (Body, key) of the `machine` reference that brings it in; None at the top of the file's tree
        self.leaves: list[Leaf] = []
        self.start = start  # userdata certainly written when it starts

    @property
    def states(self) -> dict:
        """Its states that are leaves, by name (branches not included)."""
        return {leaf.name: leaf for leaf in self.leaves if not leaf.is_branch}


def scopes(root, project, bodies=None, root_body=None) -> list:
    """Every scope of the bound tree ``root``, parents before children.

    ``bodies`` maps ``id`` of an unbound spec to its body (see :func:`body_index`);
    without it only the root machine is seen (a flat spec).
    """
    lookups = _Lookups(project)
    writes = _Writes(lookups)
    found = []
    unbound = root_body.spec if root_body is not None else None
    work: list = [(root, unbound, root_body, None, frozenset())]
    while work:
        bound, source, body, site, start = work.pop()
        scope = Scope(bound, body, site, start)
        found.append(scope)
        children: list = []
        for state_name, state in bound.descriptions.items():
            original = source.descriptions.get(state_name) if source is not None else None
            _visit(scope, state, original, ("state_descriptions", state_name), None, lookups, children)
        known = _entries(scope, writes)
        for leaf in scope.leaves:
            leaf.known = known.get(leaf.key[1], ALL)
        for top, nested, original, key in reversed(children):
            child_body = bodies.get(id(original)) if bodies is not None and original is not None else None
            if bodies is not None and child_body is None:
                continue  # not resolved (SM113 at the reference): nothing to check in it
            child_site = (body, key) if body is not None else None
            if child_body is not None and child_body.kind == "inline":
                child_site = site  # written where it is used: the use that matters is its parent's
            work.append((nested, original, child_body, child_site, known.get(top, ALL)))
    return found


def _visit(scope, state, original, key, concurrence, lookups, children):
    """Add the leaves of ``state`` (a state or a branch) to ``scope``; queue its machines."""
    machine = scope.machine
    if state.kind == LEAF:
        arguments = dict(machine.arguments)
        arguments.update(state.arguments)
        scope.leaves.append(Leaf(state.name, state, key, arguments, lookups.get(state), concurrence))
    elif state.kind == MACHINE and state.machine is not None:
        children.append((key[1], state.machine, original.machine if original is not None else None, key + ("machine",)))
    elif state.kind == CONCURRENCE and state.concurrence is not None:
        table = key + ("concurrence",)
        for branch_name, branch in state.concurrence.branches.items():
            source = original.concurrence.branches.get(branch_name) if original is not None and original.concurrence else None
            _visit(scope, branch, source, table + ("branches", branch_name), (state.concurrence, table), lookups, children)


def _entries(scope, writes) -> dict:
    """``{state: userdata certainly written on entry}`` of the scope's machine (ALL where unknown)."""
    machine = scope.machine
    if not machine.sound(NAMES, GRAPH, INITIAL) or machine.initial_state is None:
        return {}
    return entries(machine, {name: writes.of_state(state) for name, state in machine.descriptions.items()}, scope.start)


def body_index(session) -> dict:
    """``id`` of each resolved body's unbound spec -> the body, over every file of the session."""
    index = {}
    for loaded in session.run.files.by_real.values():
        for body in loaded.bodies.values():
            if body.spec is not None:
                index[id(body.spec)] = body
    return index


class _Lookups:
    """Class lookups of one run, by (module, class): every spec and machine use of a run that names
    a class looks it up once (kept by the project, as its class facts are)."""

    def __init__(self, project):
        self.project = project
        self.cache: dict = project._lookups

    def get(self, state) -> Lookup:
        key = (state.sound, state.named, state.module, state.class_name)
        if key not in self.cache:
            self.cache[key] = lookup(self.project, state)
        return self.cache[key]


class _Writes:
    """The userdata keys a state may write: its class's, or every leaf's below a composite (ALL: unknown)."""

    def __init__(self, lookups):
        self.lookups = lookups
        self.machines: dict = {}  # id of a bound machine -> what its leaves may write

    def of_state(self, state):
        if state.kind == MACHINE:
            return self.of_machine(state.machine) if state.machine is not None else ALL
        return self._shallow(state)

    def of_machine(self, machine):
        """Without recursion: a chain of machines may be hundreds deep."""
        stack = [(machine, False)]
        while stack:
            current, ready = stack.pop()
            if id(current) in self.machines:
                continue
            if ready:
                self.machines[id(current)] = _union(self._shallow(s) for s in current.descriptions.values())
                continue
            stack.append((current, True))
            stack.extend((nested, False) for nested in _nested(current.descriptions.values()))
        return self.machines[id(machine)]

    def _shallow(self, state):
        """What ``state`` may write, its nested machines already known."""
        if state.kind == LEAF:
            facts = self.lookups.get(state).facts
            userdata = facts.userdata if facts is not None else None
            return userdata.writes if userdata is not None else ALL
        if state.kind == MACHINE:
            return self.machines.get(id(state.machine), ALL) if state.machine is not None else ALL
        if state.concurrence is None:
            return ALL
        return _union(self._shallow(branch) for branch in state.concurrence.branches.values())


def _nested(states):
    """The machines the states (and their branches, at any depth) run."""
    pending = list(states)
    while pending:
        state = pending.pop()
        if state.kind == MACHINE and state.machine is not None:
            yield state.machine
        elif state.kind == CONCURRENCE and state.concurrence is not None:
            pending.extend(state.concurrence.branches.values())


def _union(parts):
    out: set = set()
    for part in parts:
        if part is ALL:
            return ALL
        out |= part
    return frozenset(out)
