"""Checks on composite states: bodies, nested machines' outcomes, parameters (SM118-SM123).

They read the unbound spec of one machine whose composite states are linked to the
specs they run (:mod:`smdl.compose`); a state whose reference could not be resolved
has no linked machine and gets no finding here (SM113 is the root cause). A flat
spec has no composite state and no parameters, so these checks end at once.
"""

from __future__ import annotations

from smdl.language.model import DESCRIPTIONS, LEAF, MACHINE
from smdl.language.schema import WRONG_TYPE
from smdl.language.values import kind_of, reference
from smdl.rules import check
from smdl.rules.diagnostics import KEY, STATE, TABLE, TRANSITION, VALUE, WARNING, format_key, name
from smdl.rules.fixes import rename
from smdl.rules.suggest import closest, did_you_mean


def composites(spec):
    """``(key path, StateSpec, is_branch)`` of every composite state and of every branch, in order."""
    stack = [(("state_descriptions", n), s, False) for n, s in spec.descriptions.items() if s.kind != LEAF]
    stack.reverse()
    while stack:
        key, state, is_branch = stack.pop()
        yield key, state, is_branch
        if state.concurrence is not None and len(state.bodies) <= 1:
            inner = [(key + ("concurrence", "branches", b), s, True) for b, s in state.concurrence.branches.items()]
            stack.extend(reversed(inner))


def _composite_states(spec):
    """``(state, its outcomes)`` for each machine or concurrence state with one body whose outcomes are known."""
    if not spec.is_composite:
        return
    for state in spec.descriptions.values():
        if state.kind == LEAF or not _single(state):
            continue
        outcomes = _outcomes(state)
        if outcomes is not None:
            yield state, outcomes


def _single(state) -> bool:
    return len(state.bodies) <= 1 and state.sound


@check("SM118", "several-bodies", summary="A state or branch has more than one body", needs=(DESCRIPTIONS,))
def several_bodies(spec, facts):
    """
    A state runs exactly one thing: a class (`state_module_name` and
    `state_class_name`), a nested `machine`, or a `concurrence`. This table gives
    more than one, so what it would run is ambiguous.

    Bad:
        [state_descriptions.PICK]
        state_module_name = "mdr_manipulation_behaviours.pick"
        state_class_name = "Pick"
        machine = "pick.toml"

    Good:
        [state_descriptions.PICK]
        machine = "pick.toml"
    """
    if not spec.is_composite:
        return
    for key, state, is_branch in composites(spec):
        if len(state.bodies) > 1:
            what = "Branch" if is_branch else "State"
            given = {"leaf": "a class", "machine": "a `machine`", "concurrence": "a `concurrence`"}
            listed = " and ".join(given[k] for k in state.bodies)
            message = f"{what} {name(state.name)} has {listed}; a state runs exactly one of them"
            yield several_bodies.rule(message, key, TABLE, subject=(STATE, key[1]))


def _outcomes(state):
    if state.kind == MACHINE:
        return None if state.machine is None else state.machine.outcomes
    if state.concurrence.default_outcome and state.concurrence.branches:
        return state.concurrence.outcomes
    return None


def _what(state) -> str:
    if state.kind == MACHINE:
        return f"its machine {name(state.machine.sm_id)}"
    return "its concurrence"


@check("SM119", "unmapped-outcome", summary="An outcome of a nested machine or concurrence has no transition", needs=(DESCRIPTIONS,))
def unmapped_outcome(spec, facts):
    """
    A state that runs a nested machine or a concurrence ends with one of that
    machine's `outcomes` (or one of the concurrence's outcomes: its `outcome_map`
    keys and `default_outcome`). Every one of them needs a transition, or the parent
    machine cannot go on when it happens.

    Bad:
        [state_descriptions.PICK]
        machine = "pick.toml"     # outcomes: PICKED, NOTHING_TO_PICK, FAILED
        transitions = { PICKED = "PLACE", FAILED = "FAILED" }

    Good:
        [state_descriptions.PICK]
        machine = "pick.toml"
        transitions = { PICKED = "PLACE", NOTHING_TO_PICK = "DONE", FAILED = "FAILED" }
    """
    for state, outcomes in _composite_states(spec):
        missing = [o for o in dict.fromkeys(outcomes) if o not in state.transitions]
        if missing:
            shown = ", ".join(name(o) for o in missing)
            plural = "outcomes" if len(missing) > 1 else "outcome"
            message = f"State {name(state.name)} has no transition for {plural} {shown} of {_what(state)}"
            yield unmapped_outcome.rule(message, ("state_descriptions", state.name), TABLE, subject=(STATE, state.name))


@check("SM120", "not-an-outcome", summary="A transition of a machine or concurrence state is not one of its outcomes", needs=(DESCRIPTIONS,))
def not_an_outcome(spec, facts):
    """
    The transitions of a state that runs a nested machine or a concurrence are keyed
    by that machine's outcomes (or the concurrence's). A key that is none of them can
    never be taken: usually a typo, or the outcome of a class the state used to run.

    Bad:
        [state_descriptions.PICK]
        machine = "pick.toml"
        transitions = { succeeded = "PLACE", PICKED = "PLACE", NOTHING_TO_PICK = "DONE", FAILED = "FAILED" }

    Good:
        [state_descriptions.PICK]
        machine = "pick.toml"
        transitions = { PICKED = "PLACE", NOTHING_TO_PICK = "DONE", FAILED = "FAILED" }
    """
    for state, outcomes in _composite_states(spec):
        for outcome, target in state.transitions.items():
            if outcome not in outcomes:
                message = (
                    f"Transition {name(outcome)} of state {name(state.name)} is not an outcome of {_what(state)}"
                    f"{did_you_mean(outcome, list(outcomes), 'outcome')}"
                )
                key = ("state_descriptions", state.name, "transitions", outcome)
                yield not_an_outcome.rule(message, key, KEY, subject=(TRANSITION, state.name, outcome, target))


@check("SM121", "not-a-parameter", summary="An argument of a machine state is not a parameter of its machine", needs=(DESCRIPTIONS,))
def not_a_parameter(spec, facts):
    """
    On a state (or branch) that runs a nested machine, `arguments` are that machine's
    `[parameters]` values, not constructor arguments; each key must be a parameter
    the machine declares. A `--param NAME=VALUE` of `smdl run` must name a parameter
    of the root machine.

    Bad:
        [state_descriptions.PICK]
        machine = "pick.toml"                  # [parameters] surface, number_of_retries
        arguments = { surfce = "shelf" }

    Good:
        [state_descriptions.PICK]
        machine = "pick.toml"
        arguments = { surface = "shelf" }
    """
    if not spec.is_composite:
        return
    for key, state, is_branch in composites(spec):
        if state.kind != MACHINE or state.machine is None or not _single(state):
            continue
        declared = state.machine.parameters or {}
        arguments, key_of = state.arguments, key + ("arguments",)
        if spec.parameters is not None and reference(arguments) is not None:
            # a whole-table reference: its keys are those of the parameter's default
            arguments, key_of = spec.parameters.get(reference(arguments)), ("parameters", reference(arguments))
            if not isinstance(arguments, dict):
                continue  # SM122 or SM004
        for argument in arguments:
            if argument not in declared:
                what = "Branch" if is_branch else "State"
                has = f"its parameters are {', '.join(name(p) for p in declared)}" if declared else "it declares no `[parameters]`"
                meant = closest(argument, list(declared))
                hint = f"; did you mean the parameter {name(meant)}?" if meant is not None else ""
                message = f"Argument {name(argument)} of {what.lower()} {name(state.name)} is not a parameter of machine {name(state.machine.sm_id)}{hint or '; ' + has}"
                fix = rename(argument, meant) if meant is not None and meant not in arguments else ()
                yield not_a_parameter.rule(message, key_of + (argument,), KEY, subject=(STATE, key[1]), fix=fix)


def parameter_references(spec):
    """``(key path of the `param` value, name)`` of every ``{ param = "N" }`` in the machine's arguments."""
    return _references(spec)[1]



def argument_tables(spec):
    """``(key path, table)`` of every arguments table of the machine: global, states', branches'."""
    tables = [(("arguments",), spec.arguments)]
    tables.extend([(("state_descriptions", n, "arguments"), s.arguments) for n, s in spec.descriptions.items() if s.arguments])
    if spec.is_composite:
        tables.extend((key + ("arguments",), s.arguments) for key, s, is_branch in composites(spec) if is_branch and s.arguments)
    return tables


def whole_table_references(spec):
    """``(key path of the `param` value, name)`` of each arguments table written whole as ``{ param = "N" }``."""
    if spec.parameters is None:
        return []
    return _references(spec)[0]


def _references(spec) -> tuple:
    """``(whole-table references, every reference)`` of the machine, in document order."""
    whole: list = []
    found: list = []
    for key, table in argument_tables(spec):
        parameter = reference(table)
        if parameter is not None:  # the whole table is replaced (its value must be a table)
            whole.append((key + ("param",), parameter))
            found.append((key + ("param",), parameter))
            continue
        for name_, value in table.items():
            if isinstance(value, dict):
                parameter = value.get("param") if len(value) == 1 else None  # `reference(value)`, inline: once per argument
                if isinstance(parameter, str):
                    found.append((key + (name_, "param"), parameter))
                else:
                    found.extend(_in_value(key + (name_,), value))
            elif isinstance(value, list):
                found.extend(_in_value(key + (name_,), value))
    return whole, found


_USES: dict = {}


def _uses(spec) -> tuple:
    """``(whole-table references, references to an undeclared parameter, names referenced)``, from
    one walk of the machine's arguments (SM122 and SM123 both read them).

    A reference to a declared parameter (nearly all of them) is only counted: its key path is built
    only for a finding. The machine being checked is kept, so its argument values are walked once.
    """
    cached = _USES.get(id(spec))
    if cached is not None and cached[0] is spec:
        return cached[1]
    declared = spec.parameters or {}
    whole: list = []
    undeclared: list = []
    used: set = set()
    for key, table in argument_tables(spec):
        parameter = table.get("param") if len(table) == 1 else None  # `reference(table)`: every table is a dict
        if isinstance(parameter, str):  # the whole table is replaced (its value must be a table)
            whole.append((key + ("param",), parameter))
            used.add(parameter)
            if parameter not in declared:
                undeclared.append((key + ("param",), parameter))
            continue
        for name_, value in table.items():
            if type(value) is dict and len(value) == 1:  # `reference(value)`, inline: once per argument
                parameter = value.get("param")
                if type(parameter) is str:
                    used.add(parameter)
                    if parameter not in declared:
                        undeclared.append((key + (name_, "param"), parameter))
                    continue
            if not isinstance(value, (dict, list)):
                continue
            for found in _in_value(key + (name_,), value):
                used.add(found[1])
                if found[1] not in declared:
                    undeclared.append(found)
    _USES.clear()  # only the machine being checked is kept
    _USES[id(spec)] = (spec, (whole, undeclared, used))
    return whole, undeclared, used


def _in_value(key, value):
    stack = [(key, value)]
    while stack:
        key, value = stack.pop()
        if isinstance(value, dict):
            if reference(value) is not None:
                yield key + ("param",), value["param"]
                continue
            stack.extend(reversed([(key + (k,), v) for k, v in value.items() if isinstance(v, (dict, list))]))
        elif isinstance(value, list):
            stack.extend(reversed([(key + (i,), v) for i, v in enumerate(value) if isinstance(v, (dict, list))]))


@check("SM122", "undeclared-parameter", summary="`{ param = \"N\" }` names a parameter its machine does not declare", needs=(DESCRIPTIONS,))
def undeclared_parameter(spec, facts):
    """
    In a machine with `[parameters]`, an argument value `{ param = "NAME" }` is
    replaced by that parameter's value, so NAME must be one of the machine's own
    parameters (references are lexical: a nested machine does not see its user's
    parameters; pass them on with `arguments`).

    Bad:
        [parameters]
        surface = "table"
        [state_descriptions.LOOK.arguments]
        target = { param = "surfce" }

    Good:
        [parameters]
        surface = "table"
        [state_descriptions.LOOK.arguments]
        target = { param = "surface" }
    """
    if spec.parameters is None:
        return
    for parameter in spec.parameters:
        if "=" in parameter:  # `--param NAME=VALUE` names everything else a spec may declare
            message = f"Parameter name {name(parameter)} holds `=`, so `--param NAME=VALUE` cannot set it: rename it"
            yield WRONG_TYPE(message, ("parameters", parameter), KEY)
    whole, undeclared, _ = _uses(spec)
    for key, parameter in whole:
        default = spec.parameters.get(parameter)
        if parameter in spec.parameters and not isinstance(default, dict):
            message = (
                f"Parameter {name(parameter)} is the whole `{format_key(key[:-1])}` table, so its value must be a table "
                f"of arguments, not {kind_of(default)}"
            )
            yield WRONG_TYPE(message, ("parameters", parameter), VALUE)
    for key, parameter in undeclared:  # in document order, as every reference is
        if parameter not in spec.parameters:
            meant = closest(parameter, list(spec.parameters)) if isinstance(parameter, str) else None
            hint = f"; did you mean the parameter {name(meant)}?" if meant is not None else ""
            message = f"Parameter {name(parameter)} is not declared in this machine's `[parameters]`{hint}"
            yield undeclared_parameter.rule(message, key, VALUE, fix=rename(parameter, meant) if meant is not None else ())


@check("SM123", "unused-parameter", WARNING, "A declared parameter is never referenced in its machine", needs=(DESCRIPTIONS,))
def unused_parameter(spec, facts):
    """
    A parameter in `[parameters]` is not used by any `{ param = "NAME" }` of the
    machine, so setting it from a using state has no effect. A parameter that an
    SM122 names as the one probably meant is that typo's finding, not this one.

    Bad:
        [parameters]
        surface = "table"
        speed = 0.5            # never referenced

    Good:
        [parameters]
        surface = "table"
    """
    if not spec.parameters:
        return
    used = set(_uses(spec)[2])
    misspelt = [parameter for parameter in used if parameter not in spec.parameters]
    if misspelt:  # the parameter an SM122 suggests is that finding's, not unused: one typo, one finding
        from smdl.rules.suggest import Suggester

        suggester = Suggester(list(spec.parameters))
        used.update(suggester.best(parameter) for parameter in misspelt)
    for parameter in spec.parameters:
        if parameter not in used:
            message = f"Parameter {name(parameter)} is never referenced by a `{{ param = \"{parameter}\" }}` in this machine"
            yield unused_parameter.rule(message, ("parameters", parameter), KEY)
