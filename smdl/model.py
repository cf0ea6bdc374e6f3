"""The model of a machine, built from a parsed document after the schema check.

The model is what every later stage reads (graph checks, runtime, code and diagram
generators). It is built even from a document with schema problems, keeping what can
be trusted: parts that failed the schema are marked unsound, and checks that depend
on them are skipped, so a problem is reported once, by the stage that found it.
(A test records the keys :func:`build` reads and compares them with the schema's.)
"""

from __future__ import annotations

from smdl.diagnostics import ERROR, WARNING

# Parts of a machine that checks may depend on (see MachineSpec.sound).
NAMES = "names"  # the `states` and `outcomes` arrays
DESCRIPTIONS = "descriptions"  # the `state_descriptions` table
INITIAL = "initial"  # every state's `initial_state`
GRAPH = "graph"  # every state's transitions
SUCCESS = "success"  # the `success_outcomes` array


class StateSpec:
    """One ``[state_descriptions.NAME]`` table."""

    __slots__ = ("name", "module", "class_name", "initial", "transitions", "arguments", "sound")

    def __init__(self, name, module, class_name, initial=False, transitions=None, arguments=None, sound=True):
        self.name = name
        self.module = module
        self.class_name = class_name
        self.initial = initial
        self.transitions = transitions if transitions is not None else {}
        self.arguments = arguments if arguments is not None else {}
        self.sound = sound

    def __repr__(self) -> str:
        return f"StateSpec({self.name!r}, {self.module}.{self.class_name})"


class MachineSpec:
    """A whole machine: names, state descriptions and global arguments."""

    __slots__ = ("sm_id", "states", "listed", "outcomes", "success_outcomes", "descriptions", "arguments", "unsound")

    def __init__(self, sm_id, states, outcomes, descriptions, arguments=None, success_outcomes=None, unsound=()):
        self.sm_id = sm_id
        self.states = tuple(states)
        self.listed = frozenset(self.states)  # for membership tests: `states` may be long
        self.outcomes = tuple(outcomes)
        self.descriptions = descriptions
        self.arguments = arguments if arguments is not None else {}
        self.success_outcomes = tuple(success_outcomes) if success_outcomes is not None else None
        self.unsound = frozenset(unsound)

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


def build(document, diagnostics=()) -> MachineSpec:
    """Build the model of ``document``; ``diagnostics`` are the schema's findings for it."""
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
    for state_name, raw in table.items():
        state = _state(state_name, raw, broken.under(("state_descriptions", state_name)))
        if not state.sound:
            unsound.update((INITIAL, GRAPH))
        if state_name:  # an empty name is no state (SM004); names checks must not see it
            descriptions[state_name] = state

    arguments = document.get("arguments")
    if not isinstance(arguments, dict):
        arguments = {}
    return MachineSpec(sm_id, states, outcomes, descriptions, arguments, success, unsound)


def _state(state_name, raw, has_problems) -> StateSpec:
    if not isinstance(raw, dict):
        return StateSpec(state_name, "", "", sound=False)
    module = raw.get("state_module_name")
    class_name = raw.get("state_class_name")
    transitions = raw.get("transitions")
    # An empty outcome name or target is SM004, not also a transition (SM101)
    transitions = {k: v for k, v in transitions.items() if k and v and isinstance(v, str)} if isinstance(transitions, dict) else {}
    arguments = raw.get("arguments")
    return StateSpec(
        state_name,
        module if isinstance(module, str) else "",
        class_name if isinstance(class_name, str) else "",
        raw.get("initial_state") is True,
        transitions,
        arguments if isinstance(arguments, dict) else {},
        sound=not has_problems,
    )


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
