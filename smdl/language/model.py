"""The model of a machine, built from a parsed document after the schema check.

The model is what every later stage reads (graph checks, runtime, code and diagram
generators). It is built even from a document with schema problems, keeping what can
be trusted: parts that failed the schema are marked unsound, and checks that depend
on them are skipped, so a problem is reported once, by the stage that found it.

The model is a tree (composition design, :mod:`smdl.compose` builds it):

- :class:`MachineSpec` is a machine: ``path`` (tuple of state names from the root,
  ``()`` for the root), ``source_path`` (the file it was written in, None for text),
  ``parameters`` (declared defaults) and ``descriptions`` (name -> StateSpec).
- :class:`StateSpec` has ``kind`` in :data:`KINDS`: ``"leaf"`` (``module`` and
  ``class_name``), ``"machine"`` (``machine`` is the nested MachineSpec, ``reference``
  the string written, None when inline) or ``"concurrence"`` (``concurrence`` is a
  :class:`ConcurrenceSpec`). Every kind maps its outcomes with ``transitions``.
- :class:`ConcurrenceSpec` holds ``branches`` (name -> StateSpec without transitions),
  ``outcome_map`` (outcome -> {branch: tuple of outcomes}, document order),
  ``default_outcome`` and ``preempt`` (``"never"`` or ``"on_decision"``); ``outcomes``
  is the map's keys then the default.

A flat spec is a tree of one machine whose states are all leaves, exactly as before.
In a tree built by :mod:`smdl.compose`, arguments are bound: ``{ param = "N" }`` values
are replaced, and a ``machine`` state's ``arguments`` are its machine's parameter values.
(A test records the keys :func:`build` reads and compares them with the schema's.)
"""

from __future__ import annotations

from smdl.rules.diagnostics import ERROR, WARNING

# Parts of a machine that checks may depend on (see MachineSpec.sound).
NAMES = "names"  # the `states` and `outcomes` arrays
DESCRIPTIONS = "descriptions"  # the `state_descriptions` table
INITIAL = "initial"  # every state's `initial_state`
GRAPH = "graph"  # every state's transitions
SUCCESS = "success"  # the `success_outcomes` array


LEAF = "leaf"
MACHINE = "machine"
CONCURRENCE = "concurrence"
KINDS = (LEAF, MACHINE, CONCURRENCE)


class StateSpec:
    """One ``[state_descriptions.NAME]`` table (or a concurrence branch: no transitions)."""

    __slots__ = (
        "name", "module", "class_name", "initial", "transitions", "arguments", "sound", "named",
        "kind", "reference", "machine", "concurrence", "bodies", "possible",
    )

    def __init__(self, name, module, class_name, initial=False, transitions=None, arguments=None, sound=True, kind=LEAF):
        self.name = name
        self.module = module
        self.class_name = class_name
        self.initial = initial
        self.transitions = transitions if transitions is not None else {}
        self.arguments = arguments if arguments is not None else {}
        self.sound = sound
        self.named = sound  # `state_module_name` and `state_class_name` passed the schema (True in a sound state)
        self.kind = kind
        self.reference = None  # the `machine` string as written (None: a leaf, a concurrence or an inline machine)
        self.machine = None  # the nested MachineSpec of a "machine" state, once resolved
        self.concurrence = None  # the ConcurrenceSpec of a "concurrence" state
        self.bodies = ()  # the body kinds the table gives (more than one is SM118)
        self.possible = None  # outcomes it can return, when known statically (None: any)

    def __repr__(self) -> str:
        if self.kind != LEAF:
            return f"StateSpec({self.name!r}, {self.kind})"
        return f"StateSpec({self.name!r}, {self.module}.{self.class_name})"


class ConcurrenceSpec:
    """The ``concurrence`` of a state: branches run at once, the outcome map decides."""

    __slots__ = ("branches", "outcome_map", "default_outcome", "preempt", "singles")

    def __init__(self, branches, outcome_map, default_outcome, preempt="never"):
        self.singles: set = set()  # (outcome, branch) entries written as one string, not an array
        self.branches = branches  # branch name -> StateSpec (no transitions, not initial)
        self.outcome_map = outcome_map  # outcome -> {branch: (outcome, ...)}, in document order
        self.default_outcome = default_outcome
        self.preempt = preempt

    @property
    def outcomes(self) -> tuple:
        """The concurrence's outcomes: the map's keys in order, then the default (R5)."""
        return tuple(dict.fromkeys([*self.outcome_map, self.default_outcome]))

    def __repr__(self) -> str:
        return f"ConcurrenceSpec({list(self.branches)}, default={self.default_outcome!r})"


class MachineSpec:
    """A whole machine: names, state descriptions and global arguments."""

    __slots__ = (
        "sm_id", "states", "listed", "outcomes", "success_outcomes", "descriptions", "arguments", "unsound",
        "path", "source_path", "parameters", "unbound", "_composite",
    )

    def __init__(self, sm_id, states, outcomes, descriptions, arguments=None, success_outcomes=None, unsound=(), parameters=None):
        self.sm_id = sm_id
        self.states = tuple(states)
        self.listed = frozenset(self.states)  # for membership tests: `states` may be long
        self.outcomes = tuple(outcomes)
        self.descriptions = descriptions
        self.arguments = arguments if arguments is not None else {}
        self.success_outcomes = tuple(success_outcomes) if success_outcomes is not None else None
        self.unsound = frozenset(unsound)
        self.parameters = parameters  # name -> default (bound in a tree); None: the machine declares none
        self.path = ()  # names of the states from the root to this machine
        self.source_path = None  # the file the machine was written in
        self.unbound = None  # on a bound root: the unbound machine it was bound from (to bind it again)
        self._composite = None

    @property
    def is_composite(self) -> bool:
        """Whether any state runs a nested machine or a concurrence (computed once)."""
        if self._composite is None:
            self._composite = any(state.kind != LEAF for state in self.descriptions.values())
        return self._composite

    def walk(self):
        """This machine and every machine nested in it (in branches too), depth first."""
        stack = [self]
        while stack:
            machine = stack.pop()
            yield machine
            nested = []
            for state in machine.descriptions.values():
                nested.extend(_nested(state))
            stack.extend(reversed(nested))

    def sound(self, *parts) -> bool:
        """Whether every named part was read without a problem."""
        return not self.unsound.intersection(parts)

    @property
    def initial_states(self) -> list:
        return [state.name for state in self.descriptions.values() if state.initial]

    @property
    def initial_state(self):
        """The state the machine starts in (the first marked one), or None."""
        initial = self.initial_states
        return initial[0] if initial else None

    def state_arguments(self, state_name: str) -> dict:
        """Constructor arguments of a state: global ``[arguments]`` overlaid by the state's own."""
        merged = dict(self.arguments)
        merged.update(self.descriptions[state_name].arguments)
        return merged

    def transitions(self):
        """Every transition as ``(source, outcome name, target)``, in document order."""
        for state in self.descriptions.values():
            for outcome, target in state.transitions.items():
                yield state.name, outcome, target

    def default_success_outcomes(self) -> tuple:
        """``success_outcomes`` when given, else ``DONE`` when declared, else every outcome."""
        if self.success_outcomes:
            return self.success_outcomes
        if "DONE" in self.outcomes:
            return ("DONE",)
        return self.outcomes

    def __repr__(self) -> str:
        return f"MachineSpec({self.sm_id!r}, {len(self.descriptions)} states)"


def _nested(state) -> list:
    if state.machine is not None:
        return [state.machine]
    if state.concurrence is not None:
        return [m for branch in state.concurrence.branches.values() for m in _nested(branch)]
    return []


def build(document, diagnostics=(), inherited=None) -> MachineSpec:
    """Build the model of ``document``; ``diagnostics`` are the schema's findings for it.

    ``inherited``: state name -> the parent's leaf :class:`StateSpec` of a state whose table
    here is the parent's but for ``arguments`` (:mod:`smdl.compose.build`); it is copied with
    this document's arguments instead of being read again (its soundness is judged here).
    """
    problems = [d.key for d in diagnostics if d.severity in (ERROR, WARNING)]
    broken = _Broken(problems)
    unsound = set()

    sm_id = document.get("sm_id")
    if not isinstance(sm_id, str):
        sm_id = ""
    states = _names(document.get("states"))
    outcomes = _names(document.get("outcomes"))
    success = document.get("success_outcomes")
    success = _names(success) if success is not None else None
    if broken.under(("states",)) or broken.under(("outcomes",)) or "states" not in document or "outcomes" not in document:
        unsound.add(NAMES)
    if broken.under(("success_outcomes",)):
        unsound.add(SUCCESS)

    table = document.get("state_descriptions")
    descriptions = {}
    if not isinstance(table, dict) or broken.at(("state_descriptions",)):
        unsound.update((DESCRIPTIONS, INITIAL, GRAPH))
        table = table if isinstance(table, dict) else {}
    inherited = inherited or {}
    clean = not problems  # no finding anywhere: every state is sound and named (no key paths to build)
    for state_name, raw in table.items():
        where: tuple = () if clean else ("state_descriptions", state_name)
        known = inherited.get(state_name)
        if known is not None and (raw.get("initial_state") is True) == known.initial:
            arguments = raw.get("arguments")
            state = StateSpec(state_name, known.module, known.class_name, known.initial, known.transitions,
                              arguments if isinstance(arguments, dict) else {}, sound=clean or not broken.under(where))
        else:
            state = _state(state_name, raw, not clean and broken.under(where))
        # a schema error elsewhere in the table (an argument, a transition) leaves the class it names
        # known: the --source checks can still say the module or class is missing (SM201, SM202)
        if not clean:
            state.named = state.sound or not (
                broken.at(where) or broken.under((*where, "state_module_name")) or broken.under((*where, "state_class_name"))
            )
        elif not state.sound:  # not a table: nothing below it can be broken
            state.named = True
        if not state.sound:
            unsound.update((INITIAL, GRAPH))
        if state_name:  # an empty name is no state (SM004); names checks must not see it
            descriptions[state_name] = state

    arguments = document.get("arguments")
    if not isinstance(arguments, dict):
        arguments = {}
    parameters = document.get("parameters")
    parameters = parameters if isinstance(parameters, dict) else ({} if "parameters" in document else None)
    return MachineSpec(sm_id, states, outcomes, descriptions, arguments, success, unsound, parameters)


def _state(state_name, raw, has_problems) -> StateSpec:
    if not isinstance(raw, dict):
        return StateSpec(state_name, "", "", sound=False)
    module = raw.get("state_module_name")
    class_name = raw.get("state_class_name")
    transitions = raw.get("transitions")
    # An empty outcome name or target is SM004, not also a transition (SM101)
    transitions = {k: v for k, v in transitions.items() if k and v and isinstance(v, str)} if isinstance(transitions, dict) else {}
    arguments = raw.get("arguments")
    state = StateSpec(
        state_name,
        module if isinstance(module, str) else "",
        class_name if isinstance(class_name, str) else "",
        raw.get("initial_state") is True,
        transitions,
        arguments if isinstance(arguments, dict) else {},
        sound=not has_problems,
    )
    if "machine" in raw or "concurrence" in raw:
        _composite(state, raw)
    return state


def body_kinds(raw) -> tuple:
    """The body kinds a state table gives, in the order leaf, machine, concurrence."""
    kinds = []
    if "state_module_name" in raw or "state_class_name" in raw:
        kinds.append(LEAF)
    if "machine" in raw:
        kinds.append(MACHINE)
    if "concurrence" in raw:
        kinds.append(CONCURRENCE)
    return tuple(kinds)


def _composite(state, raw) -> None:
    """Fill in the composite body of ``state`` (the nested machine itself is linked later)."""
    state.bodies = body_kinds(raw)
    if "machine" in raw:
        state.kind = MACHINE
        reference = raw["machine"]
        state.reference = reference if isinstance(reference, str) else None
    else:
        state.kind = CONCURRENCE
        state.concurrence = concurrence(raw["concurrence"])


def concurrence(raw) -> ConcurrenceSpec:
    """The :class:`ConcurrenceSpec` of a ``concurrence`` table (wrong parts are left out)."""
    raw = raw if isinstance(raw, dict) else {}
    branches = {}
    table = raw.get("branches")
    for branch_name, body in (table.items() if isinstance(table, dict) else ()):
        branches[branch_name] = _state(branch_name, body, False)
        branches[branch_name].transitions = {}
        branches[branch_name].initial = False
    outcome_map = {}
    singles: set = set()
    entries = raw.get("outcome_map")
    for outcome, entry in (entries.items() if isinstance(entries, dict) else ()):
        if isinstance(entry, dict):
            outcome_map[outcome] = {b: _outcome_list(v) for b, v in entry.items()}
            singles.update((outcome, b) for b, v in entry.items() if isinstance(v, str))
    default = raw.get("default_outcome")
    preempt = raw.get("preempt", "never")
    spec = ConcurrenceSpec(branches, outcome_map, default if isinstance(default, str) else "", preempt if preempt in ("never", "on_decision") else "never")
    spec.singles = singles
    return spec


def _outcome_list(value) -> tuple:
    if isinstance(value, str):
        return (value,)
    if isinstance(value, list):
        return tuple(v for v in value if isinstance(v, str))
    return ()


def _names(value) -> list:
    if not isinstance(value, list):
        return []
    return [item for item in value if isinstance(item, str)]


class _Broken:
    """The key paths of earlier findings, asked "is anything wrong at or below this path?"."""

    def __init__(self, paths):
        self.exact = set()
        self.prefixes = set()
        for path in paths:
            path = tuple(path)
            self.exact.add(path)
            self.prefixes.update(path[:n] for n in range(len(path) + 1))

    def under(self, prefix) -> bool:
        return tuple(prefix) in self.prefixes

    def at(self, path) -> bool:
        return tuple(path) in self.exact
