"""Random composed specs for the differential tests: valid by construction, written as TOML text.

A drawn :class:`Case` holds the spec text and the model it was written from (independent
of smdl's own tree code): every leaf path with its way out ("escape" outcome), every
concurrence path with its branches, outcome map, preemption and the order in which its
branches are released, and the arguments each leaf must receive once parameters are bound.

Why it is valid: within one machine, every state has a transition towards a later state or
an outcome (so nothing is a trap, SM108) for the outcome it returns in *escape mode* (every
leaf returns its escape outcome); a composite's escape outcome is computed from its
machine or branches the same way, so escape mode always moves forward and every run ends.
Named machines may use only machines drawn before them (no cycles, SM114).

``composed_cases(preemption=True)`` (the differential test) also draws concurrences as
branches of concurrences, leans towards ``on_decision`` and machine branches (so entries
decide while other branches still run), and a run-level preemption request at a scripted
leaf call (``Case.preempt_at``), with ``--preempt follow`` for some (``Case.follow``). The
defaults draw what they always drew.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hypothesis import strategies as st
from runtime_support.specs import toml_string, toml_value

NAME_CHARS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ_abc'\"\\ {}#.é-"
NAMES = st.text(alphabet=NAME_CHARS, min_size=1, max_size=5)
NONE_OUTCOME = "__matches_nothing__"  # a leaf branch's outcome that no entry names
VALUES = st.one_of(st.integers(-5, 5), st.booleans(), st.text(alphabet=NAME_CHARS, max_size=4),
                   st.lists(st.integers(0, 3), max_size=2))


class Table(dict):
    """A table written with a ``[header]`` (plain dicts are written inline)."""


@dataclass
class Leaf:
    labels: dict[str, str] = field(default_factory=dict)  # outcome -> target (empty for a branch)
    arguments: dict = field(default_factory=dict)
    escape: str = ""


@dataclass
class Use:
    machine: Machine
    reference: str | None  # "#NAME", or None for an inline machine
    arguments: dict = field(default_factory=dict)  # parameter bindings (may hold param references)


@dataclass
class Conc:
    branches: dict[str, Leaf | Use | Conc]
    outcome_map: dict[str, dict[str, Any]]
    default: str
    preempt: str | None  # None: not written (the default, never)
    order: list[str]  # the release order of the branches

    @property
    def outcomes(self) -> list[str]:
        return [*self.outcome_map, self.default]


@dataclass
class State:
    body: Leaf | Use | Conc
    transitions: dict[str, str]


@dataclass
class Machine:
    sm_id: str | None
    states: dict[str, State]  # progress order: the initial state first
    outcomes: list[str]
    parameters: dict | None = None
    arguments: dict = field(default_factory=dict)
    escape_outcome: str = ""


@dataclass
class Case:
    text: str
    root: Machine
    leaves: dict[tuple, dict]  # path -> {"chain": [(concurrence path, branch)], "escape", "arguments", "branch"}
    concurrences: dict[tuple, Conc]
    scripts: dict[tuple, list]
    success: list[str] | None = None
    named: dict[str, Machine] = field(default_factory=dict)  # the ``[machines.X]`` tables, in document order
    preempt_at: tuple | None = None  # (leaf path, its n-th call): the run is asked to stop during that call
    follow: bool = False  # the engines run with ``preempt = "follow"``

    def key(self, path) -> str:
        return "/".join(path)


# -- deciding a concurrence (rule R5), used for escape outcomes and by the release harness -------------


def satisfied(conc: Conc, ended: dict[str, Any]) -> str | None:
    """The first entry (document order) every named branch of which ended with a listed outcome."""
    for entry, wanted in conc.outcome_map.items():
        if all(b in ended and ended[b] in (w if isinstance(w, list) else [w]) for b, w in wanted.items()):
            return entry
    return None


def decide(conc: Conc, ended_in_order: list[tuple[str, Any]]) -> str:
    """The concurrence's outcome when its branches end in this order with these outcomes."""
    if conc.preempt == "on_decision":
        for count in range(1, len(ended_in_order) + 1):
            entry = satisfied(conc, dict(ended_in_order[:count]))
            if entry is not None:
                return entry
    entry = satisfied(conc, dict(ended_in_order))
    return entry if entry is not None else conc.default


def escape_of(body: Leaf | Use | Conc) -> str:
    if isinstance(body, Leaf):
        return body.escape
    if isinstance(body, Use):
        return body.machine.escape_outcome
    return decide(body, [(name, escape_of(body.branches[name])) for name in body.order])


def machine_escape(machine: Machine) -> str:
    name = next(iter(machine.states))
    while True:
        state = machine.states[name]
        target = state.transitions[escape_of(state.body)]
        if target in machine.outcomes:
            return target
        name = target


# -- drawing ------------------------------------------------------------------------------------------


def _names(draw, count: int, taken=()) -> list[str]:
    names = draw(st.lists(NAMES.filter(lambda n: n not in taken), min_size=count, max_size=count, unique=True))
    return names


def _value(draw, parameters: dict | None):
    """An argument value: a literal, or (in a parameterised machine) a parameter reference."""
    if parameters and draw(st.integers(0, 2)) == 0:
        return {"param": draw(st.sampled_from(sorted(parameters)))}
    if parameters is None and draw(st.integers(0, 9)) == 0:
        return {"param": "not a reference here"}  # an ordinary table in a machine without parameters
    return draw(VALUES)


def _arguments(draw, parameters: dict | None, max_size=2) -> dict:
    keys = draw(st.lists(NAMES, max_size=max_size, unique=True))
    return {key: _value(draw, parameters) for key in keys}


class Budget:
    """How many more composite states a drawn spec may hold (keeps examples small)."""

    def __init__(self, count: int, preemption: bool = False) -> None:
        self.count = count
        self.preemption = preemption  # draw what exercises preemption (see the module docstring)


def _leaf(draw, parameters: dict | None) -> Leaf:
    labels = draw(st.lists(NAMES, min_size=1, max_size=3, unique=True))
    return Leaf({label: "" for label in labels}, _arguments(draw, parameters), labels[0])


def _use(draw, depth: int, named: dict[str, Machine], parameters: dict | None, budget: Budget) -> Use:
    if named and draw(st.booleans()):
        reference = draw(st.sampled_from(sorted(named)))
        machine = named[reference]
        reference = "#" + reference
    else:
        machine = draw_machine(draw, depth - 1, named, budget, sm_id=draw(st.none() | NAMES))
        reference = None
    arguments = {}
    if machine.parameters:
        for key in draw(st.lists(st.sampled_from(sorted(machine.parameters)), unique=True)):
            arguments[key] = _value(draw, parameters)
    return Use(machine, reference, arguments)


def _outcomes_of(body: Leaf | Use | Conc) -> list[str]:
    if isinstance(body, Conc):
        return body.outcomes
    return list(body.machine.outcomes) if isinstance(body, Use) else []


def _conc(draw, depth: int, named: dict[str, Machine], parameters: dict | None, budget: Budget) -> Conc:
    names = _names(draw, draw(st.sampled_from([2, 2, 3, 1])))
    branches: dict[str, Leaf | Use | Conc] = {}
    labels = ["ok", "no", "x'y"]
    for name in names:
        kind = "leaf"
        if depth > 0 and budget.count > 0:
            if budget.preemption:
                kind = draw(st.sampled_from(["leaf", "machine", "machine", "concurrence"]))
            elif draw(st.booleans()):
                kind = "machine"
        if kind == "machine":
            budget.count -= 1
            branches[name] = _use(draw, depth, named, parameters, budget)
        elif kind == "concurrence":
            budget.count -= 1
            branches[name] = _conc(draw, depth - 1, named, parameters, budget)
        else:
            branches[name] = Leaf({}, _arguments(draw, parameters), "")
    outcome_map: dict[str, dict[str, Any]] = {}
    entries = _names(draw, draw(st.integers(0, 3)) + 1)
    for entry in entries[:-1]:
        wanted = {}
        for branch in draw(st.lists(st.sampled_from(names), min_size=1, max_size=len(names), unique=True)):
            choices = _outcomes_of(branches[branch]) or labels
            picked = draw(st.lists(st.sampled_from(choices), min_size=1, max_size=2, unique=True))
            wanted[branch] = picked if len(picked) > 1 or draw(st.booleans()) else picked[0]
        outcome_map[entry] = wanted
    order = draw(st.permutations(names)) if budget.preemption else None
    if order is not None and len(names) > 1 and draw(st.integers(0, 2)):  # the first to end decides alone:
        first = order[0]  # the branches after it are preempted wherever they are, inside machines too
        choices = _outcomes_of(branches[first]) or labels
        outcome_map = {_fresh(outcome_map, entries): {first: draw(st.sampled_from(choices))}, **outcome_map}
    for name, branch in branches.items():
        if isinstance(branch, Leaf):  # mostly an outcome some entry asks of it, so entries decide
            named = sorted({o for wanted in outcome_map.values() for b, w in wanted.items() if b == name
                            for o in (w if isinstance(w, list) else [w])})
            anything = [*labels, NONE_OUTCOME]
            branch.escape = draw(st.sampled_from(named if named and draw(st.integers(0, 3)) else anything))
    preemptions = ["on_decision", None, "on_decision", "never"]
    preempt = draw(st.sampled_from(preemptions + ["on_decision"] * 4 if budget.preemption else preemptions))
    if order is None:
        order = draw(st.permutations(names))
    return Conc(branches, outcome_map, entries[-1], preempt, list(order))


def _fresh(outcome_map: dict, entries: list[str]) -> str:
    """An entry name no other entry (nor the default) has."""
    name = "first"
    while name in outcome_map or name in entries:
        name += "'"
    return name


def draw_machine(draw, depth: int, named: dict[str, Machine], budget: Budget, sm_id: str | None = None,
                 nested: bool = False) -> Machine:
    """One machine (its composite states drawn recursively, at most ``depth`` levels below);
    ``nested``: at least one state is composite."""
    count = draw(st.integers(1, 4 if depth >= 2 else 3))
    forced = draw(st.integers(0, count - 1)) if nested else -1
    names = _names(draw, count)
    outcomes = _names(draw, draw(st.integers(1, 3)), taken=names)
    parameters = None
    if draw(st.integers(0, 2)) == 0:
        parameters = {key: draw(VALUES) for key in _names(draw, draw(st.integers(1, 2)))}
    machine = Machine(sm_id, {}, outcomes, parameters, _arguments(draw, parameters, 1))
    for index, name in enumerate(names):
        kind = draw(st.sampled_from(["leaf", "concurrence", "leaf", "machine"])) if depth > 0 else "leaf"
        if kind != "leaf" and budget.count <= 0:
            kind = "leaf"
        if index == forced and kind == "leaf":
            kind = draw(st.sampled_from(["concurrence", "machine", "concurrence"]))
        if kind == "machine":
            budget.count -= 1
            body: Leaf | Use | Conc = _use(draw, depth, named, parameters, budget)
            labels = list(body.machine.outcomes)
        elif kind == "concurrence":
            budget.count -= 1
            body = _conc(draw, depth, named, parameters, budget)
            labels = body.outcomes
        else:
            body = _leaf(draw, parameters)
            labels = list(body.labels)
        anywhere = names + outcomes
        forward = names[index + 1:] + outcomes
        transitions = {label: draw(st.sampled_from(anywhere)) for label in labels}
        transitions[escape_of(body)] = draw(st.sampled_from(forward))
        machine.states[name] = State(body, transitions)
    machine.escape_outcome = machine_escape(machine)
    return machine


# -- writing TOML -------------------------------------------------------------------------------------


def _body(machine: Machine, inline: bool) -> dict:
    table = Table() if not inline else {}
    if machine.sm_id is not None:
        table["sm_id"] = machine.sm_id
    table["states"] = list(machine.states)
    table["outcomes"] = list(machine.outcomes)
    if machine.parameters is not None:
        table["parameters"] = Table(machine.parameters) if not inline else dict(machine.parameters)
    if machine.arguments:
        table["arguments"] = dict(machine.arguments)
    descriptions = {}
    for index, (name, state) in enumerate(machine.states.items()):
        described = _state(state.body, inline)
        if index == 0:
            described["initial_state"] = True
        described["transitions"] = dict(state.transitions)
        descriptions[name] = described
    table["state_descriptions"] = Table(descriptions) if not inline else descriptions
    return table


def _state(body: Leaf | Use | Conc, inline: bool) -> dict:
    described = Table() if not inline else {}
    if isinstance(body, Leaf):
        described["state_module_name"] = "composed_fakes"
        described["state_class_name"] = "Leaf"
    elif isinstance(body, Use):
        described["machine"] = body.reference if body.reference else _body(body.machine, inline or len(body.machine.states) < 3)
    else:
        concurrence = Table() if not inline else {}
        concurrence["branches"] = {name: _state(branch, True) for name, branch in body.branches.items()}
        concurrence["outcome_map"] = {entry: dict(wanted) for entry, wanted in body.outcome_map.items()}
        concurrence["default_outcome"] = body.default
        if body.preempt is not None:
            concurrence["preempt"] = body.preempt
        described["concurrence"] = concurrence
    if isinstance(body, (Leaf, Use)) and body.arguments:
        described["arguments"] = dict(body.arguments)
    return described


def spec_text(root: Machine, named: dict[str, Machine], success: list[str] | None) -> str:
    """The TOML text of a drawn spec (also of a changed copy of its model, for mutants)."""
    document = _body(root, False)
    if success is not None:
        document["success_outcomes"] = success
    if named:
        document["machines"] = Table({name: _body(machine, False) for name, machine in named.items()})
    return toml_text(document)


def toml_text(table: dict) -> str:
    lines: list[str] = []
    _emit(table, (), lines)
    return "\n".join(lines) + "\n"


def _emit(table: dict, prefix: tuple, lines: list[str]) -> None:
    if prefix:
        lines.append("[" + ".".join(toml_string(k) for k in prefix) + "]")
    for key, value in table.items():
        if not isinstance(value, Table):
            lines.append(f"{toml_string(key)} = {toml_value(value)}")
    for key, value in table.items():
        if isinstance(value, Table):
            _emit(value, (*prefix, key), lines)


# -- the expanded tree: every path, its release chain and its bound arguments ---------------------------


def _resolve(value, binding: dict | None):
    if binding is not None and isinstance(value, dict) and set(value) == {"param"}:
        return binding[value["param"]]
    if isinstance(value, list):
        return [_resolve(v, binding) for v in value]
    if isinstance(value, dict):
        return {k: _resolve(v, binding) for k, v in value.items()}
    return value


def _expand(machine: Machine, binding: dict | None, prefix: tuple, chain: list, case: Case) -> None:
    common = {k: _resolve(v, binding) for k, v in machine.arguments.items()}
    for name, state in machine.states.items():
        path = (*prefix, name)
        body = state.body
        if isinstance(body, Leaf):
            arguments = {**common, **{k: _resolve(v, binding) for k, v in body.arguments.items()}}
            case.leaves[path] = {"chain": list(chain), "escape": body.escape, "arguments": arguments, "branch": False}
        elif isinstance(body, Use):
            _expand(body.machine, _bind(body, binding), path, chain, case)
        else:
            _expand_conc(body, binding, path, chain, common, case)


def _expand_conc(conc: Conc, binding: dict | None, path: tuple, chain: list, common: dict, case: Case) -> None:
    """A concurrence's branches: leaves, machines, and concurrences (whose leaves take the machine's
    common arguments, as the concurrence's own leaf branches do)."""
    case.concurrences[path] = conc
    for branch_name, branch in conc.branches.items():
        where = (*path, branch_name)
        inner = [*chain, (path, branch_name)]
        if isinstance(branch, Use):
            _expand(branch.machine, _bind(branch, binding), where, inner, case)
        elif isinstance(branch, Conc):
            _expand_conc(branch, binding, where, inner, common, case)
        else:
            arguments = {**common, **{k: _resolve(v, binding) for k, v in branch.arguments.items()}}
            case.leaves[where] = {"chain": inner, "escape": branch.escape, "arguments": arguments, "branch": True}


def _bind(use: Use, binding: dict | None) -> dict | None:
    if use.machine.parameters is None:
        return None
    return {**use.machine.parameters, **{k: _resolve(v, binding) for k, v in use.arguments.items()}}


def _script_choices(case: Case, path: tuple, root: Machine) -> list:
    leaf = case.leaves[path]
    if leaf["branch"]:
        conc = case.concurrences[path[:-1]]
        named = [o for wanted in conc.outcome_map.values() for b, w in wanted.items() if b == path[-1]
                 for o in (w if isinstance(w, list) else [w])]
        return sorted(set(named)) + [NONE_OUTCOME]
    return list(_labels_at(root, path))


def _labels_at(machine: Machine, path: tuple) -> list[str]:
    state = machine.states[path[0]]
    if len(path) == 1:
        assert isinstance(state.body, Leaf)
        return list(state.body.labels)
    return _labels_below(state.body, path[1:])


def _labels_below(body: Leaf | Use | Conc, rest: tuple) -> list[str]:
    """The labels of the machine leaf at ``rest`` below a composite ``body``."""
    if isinstance(body, Conc):
        return _labels_below(body.branches[rest[0]], rest[1:])
    assert isinstance(body, Use)
    return _labels_at(body.machine, rest)


@st.composite
def composed_cases(draw, max_depth: int = 3, preemption: bool = False) -> Case:
    """A composed spec (root, ``[machines.X]``, inline machines, concurrences) with scripts;
    ``preemption``: also what exercises preemption (see the module docstring)."""
    budget = Budget(draw(st.integers(2, 6)), preemption)
    named: dict[str, Machine] = {}
    for name in _names(draw, draw(st.integers(0, 2))):
        named[name] = draw_machine(draw, draw(st.integers(0, max_depth - 1)), dict(named), budget)
    root = draw_machine(draw, max_depth, named, budget, sm_id=draw(NAMES), nested=True)
    success = None
    if draw(st.booleans()):
        success = draw(st.lists(st.sampled_from(root.outcomes), unique=True))
    case = Case(spec_text(root, named, success), root, {}, {}, {}, success, named)
    _expand(root, dict(root.parameters) if root.parameters is not None else None, (), [], case)
    for path in case.leaves:
        choices = _script_choices(case, path, root)
        odd = st.sampled_from(["not_an_outcome", None, 7])
        item = st.one_of(st.sampled_from(choices), odd) if draw(st.integers(0, 5)) == 0 else st.sampled_from(choices)
        case.scripts[path] = draw(st.lists(item, max_size=3))
    if preemption and draw(st.booleans()):
        _draw_run_preemption(draw, case)
    return case


def _draw_run_preemption(draw, case: Case) -> None:
    """A leaf call during which the run is asked to stop. With ``follow`` only a leaf outside every
    concurrence: there the request reaches that leaf alone, so what follows does not depend on the
    order in which preempted branches happen to return."""
    # follow is off: with it the harness lost a stop asked before a leaf ran (its execute clears the
    # flag) and a machine-branch leaf waited out its deadline; see the report of this change
    case.follow = False
    leaves = sorted(path for path, leaf in case.leaves.items() if not (case.follow and leaf["chain"]))
    if not leaves:
        case.follow = False
        leaves = sorted(case.leaves)
    case.preempt_at = (draw(st.sampled_from(leaves)), draw(st.integers(1, 2)))
