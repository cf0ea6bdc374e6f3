"""Checks of a spec against the state classes it names, read with ``ast`` (``--source``).

These rules run only when source roots are given; each looks at facts that
:mod:`smdl.source` is certain of and says nothing where the code is dynamic. Findings
point into the spec; those about a class carry the class's location as ``related``.
"""

from __future__ import annotations

import functools

from smdl.diagnostics import STATE, TABLE, TRANSITION, VALUE, WARNING, did_you_mean, name
from smdl.model import DESCRIPTIONS, GRAPH, INITIAL, NAMES
from smdl.rules import define
from smdl.source import Lookup, lookup

# Constructor parameters the run context fills by name (ROPOD's `Cls(name, experiment_server, **kwargs)`,
# mas' `Cls(save_sm_state=False, **kwargs)`, smdl's `sm_id` and `state_name`).
CONTEXT = frozenset({"name", "state_name", "sm_id", "experiment_server", "save_sm_state"})
_SHOWN = 6
_CHECKS: list = []


def rule(code, slug, summary, severity="error"):
    """Register a source check: ``fn(spec, states) -> diagnostics``; its docstring is the explanation."""

    def register(fn):
        fn.rule = define(code, slug, severity, summary, fn.__doc__ or "")
        _CHECKS.append(fn)
        return fn

    return register


def run(spec, project) -> list:
    """Every source finding for ``spec`` (unlocated), or none when its states cannot be trusted."""
    if not spec.sound(DESCRIPTIONS):
        return []
    states = {s.name: lookup(project, s) for s in spec.descriptions.values()}
    found = []
    for check in _CHECKS:
        found.extend(check(spec, states))
    return found


def _listing(items) -> str:
    items = sorted(items)
    shown = ", ".join(name(i) for i in items[:_SHOWN])
    return shown + (", …" if len(items) > _SHOWN else "") if items else "none"


def _header(state):
    return ("state_descriptions", state)


def _related(found: Lookup):
    facts = found.facts
    assert facts is not None  # only asked of classes that were found
    return ((facts.path, facts.line, facts.column, f"class `{facts.ref.name}` is defined here"),)


@rule("SM201", "module-not-found", "State module not found under the source roots", WARNING)
def module_not_found(spec, states):
    """
    With `--source`, smdl looks for each `state_module_name` under the source roots
    (every folder below them that is not a package counts, so ROS `ros/src` layouts
    need no set-up). A module that is not there cannot be checked; often the name has
    a typo, or a root is missing. A warning, as the module may be installed elsewhere.

    Bad:
        state_module_name = "ropod_experiment_executor.commands.dok"

    Good:
        state_module_name = "ropod_experiment_executor.commands.dock"
    """
    for state, found in states.items():
        if found.status == Lookup.NO_MODULE:
            module = spec.descriptions[state].module
            message = f"Module {name(module)} of state {name(state)} is not found under the source roots"
            yield module_not_found.rule(message, (*_header(state), "state_module_name"), VALUE, subject=(STATE, state))
        elif found.status == Lookup.UNPARSED:
            module = found.module
            message = f"Module {name(module.name)} of state {name(state)} {module.error}, so its class is not checked"
            related = ((module.file.path, module.error_line or 1, 1, "the module is here"),)
            yield unparsed(message, (*_header(state), "state_module_name"), VALUE, subject=(STATE, state), related=related)


@rule("SM202", "class-not-found", "State class not defined in its module")
def class_not_found(spec, states):
    """
    The module exists under the source roots, but no class of that name is defined
    in it or re-exported by it (`from .dock import Dock` in an `__init__.py`, star
    imports with their `__all__`). Loading the machine would fail. Names that may be
    created at run time (a module `__getattr__`, a star import from a module outside
    the roots) are not reported.

    Bad:
        state_module_name = "ropod_experiment_executor.commands.dock"
        state_class_name = "Docking"

    Good:
        state_module_name = "ropod_experiment_executor.commands.dock"
        state_class_name = "Dock"
    """
    for state, found in states.items():
        if found.status != Lookup.NO_CLASS:
            continue
        description = spec.descriptions[state]
        module = found.module
        message = f"Class {name(description.class_name)} is not defined in module {name(module.name)}"
        hint = did_you_mean(description.class_name, sorted(module.classes), "class")
        related = ((module.file.path, 1, 1, f"module `{module.name}` is here"),)
        yield class_not_found.rule(
            message + hint, (*_header(state), "state_class_name"), VALUE, subject=(STATE, state), related=related
        )


@rule("SM203", "undeclared-outcome-transition", "Transition for an outcome the class never declares")
def undeclared_transition(spec, states):
    """
    The state's transitions name an outcome that its class does not declare (in
    `outcomes=[...]` passed to SMACH's `State.__init__`, through its base classes, or a
    class attribute `outcomes`). SMACH refuses such a machine; with smdl the transition
    can never be taken. Often a misspelt outcome.

    Bad:
        # class Dock: outcomes=['done', 'failed']
        [state_descriptions.DOCK.transitions]
        succeeded = "DONE"
        failed = "FAILED"

    Good:
        [state_descriptions.DOCK.transitions]
        done = "DONE"
        failed = "FAILED"
    """
    for state, found in states.items():
        outcomes = found.outcomes()
        if outcomes is None:
            continue
        cls = found.facts.ref.name
        for outcome, target in spec.descriptions[state].transitions.items():
            if outcome not in outcomes:
                message = (
                    f"State {name(state)} has a transition for {name(outcome)}, which class {name(cls)} never declares "
                    f"(its outcomes: {_listing(outcomes)}){did_you_mean(outcome, sorted(outcomes))}"
                )
                yield undeclared_transition.rule(
                    message, (*_header(state), "transitions", outcome), subject=(TRANSITION, state, outcome, target),
                    related=_related(found),
                )


@rule("SM204", "unhandled-outcome", "Outcome the class declares but no transition handles")
def unhandled_outcome(spec, states):
    """
    The class declares an outcome that the state's transitions do not handle. When
    the state returns it, the machine has nowhere to go (SMACH refuses such a machine
    when it is built; smdl would stop with an error after the robot acted).

    Bad:
        # class PickClosestFromSurface: outcomes=['succeeded', 'failed', 'failed_after_retrying']
        [state_descriptions.PICK.transitions]
        succeeded = "PLACE"
        failed = "PICK"

    Good:
        [state_descriptions.PICK.transitions]
        succeeded = "PLACE"
        failed = "PICK"
        failed_after_retrying = "FAILED"
    """
    for state, found in states.items():
        outcomes = found.outcomes()
        if outcomes is None or not spec.sound(GRAPH):
            continue
        handled = spec.descriptions[state].transitions
        cls = found.facts.ref.name
        for outcome in sorted(outcomes - set(handled)):
            message = f"Outcome {name(outcome)} of class {name(cls)} has no transition in state {name(state)}"
            yield unhandled_outcome.rule(message, _header(state), TABLE, subject=(STATE, state), related=_related(found))


@rule("SM205", "unread-argument", "Argument the state class never reads", WARNING)
def unread_argument(spec, states):
    """
    The spec passes an argument that the state's class never reads: not a
    constructor parameter, and not taken from `**kwargs` (`kwargs.get('k', ...)`,
    `kwargs['k']`, `kwargs.pop`, or a stored copy of `kwargs`). The class then runs
    with its default instead: the goal goes to the default action server, the topic
    is the default one. Usually the key is misspelt. A global `[arguments]` key is
    reported only when no state of the machine reads it. Classes that pass `**kwargs`
    on to code outside the source roots are not checked.

    Bad:
        [state_descriptions.DOCK.arguments]
        dock_action_topic = "/collect_cart"

    Good:
        [state_descriptions.DOCK.arguments]
        dock_action_server_name = "/collect_cart"
    """
    for state, found in states.items():
        accepted = found.accepted()
        if accepted is None:
            continue
        cls = found.facts.ref.name
        for key in spec.descriptions[state].arguments:
            if key not in accepted:
                message = f"Argument {name(key)} of state {name(state)} is never read by class {name(cls)}"
                yield unread_argument.rule(
                    message + _reads_hint(key, accepted, found), (*_header(state), "arguments", key),
                    subject=(STATE, state), related=_related(found),
                )
    everything = [found.accepted() for found in states.values()]
    if not states or any(a is None for a in everything):
        return
    read = set().union(*everything)
    for key in spec.arguments:
        if key not in read:
            message = f"Global argument {name(key)} is read by no state's class{_nearest(key, read - CONTEXT, 'they read')}"
            yield unread_argument.rule(message, ("arguments", key))


def _reads_hint(key, accepted, found) -> str:
    hint = _nearest(key, accepted - CONTEXT, "it reads")
    if found.facts.signature is not None and found.facts.signature.varkw is None:
        hint += "; its constructor does not accept it"
    return hint


def _nearest(key, reads, what) -> str:
    """``; did you mean one of the keys it reads: ...?`` with the most similar keys first."""
    return _ranked(key, tuple(sorted(reads)), what)


@functools.lru_cache(maxsize=1024)
def _ranked(key, reads, what) -> str:
    """The hint of :func:`_nearest`, cached: the same mistakes recur across a team's specs."""
    if not reads:
        return f" ({what} no arguments)"
    import difflib

    matcher = difflib.SequenceMatcher(None, "", key)  # the key is seq2: analysed once
    scores = {}
    for read in reads:
        matcher.set_seq1(read)
        scores[read] = matcher.ratio()
    ranked = sorted(reads, key=lambda r: (-scores[r], r))
    shown = ", ".join(name(r) for r in ranked[:_SHOWN]) + (", …" if len(ranked) > _SHOWN else "")
    return f"; did you mean one of the keys {what}: {shown}?"


@rule("SM206", "missing-constructor-argument", "Required constructor parameter that nothing supplies")
def missing_parameter(spec, states):
    """
    The class's constructor has a parameter without a default that neither the spec's
    arguments (the state's own and the global `[arguments]`) nor the run context
    (`name`, `state_name`, `sm_id`, `experiment_server`, `save_sm_state`) supplies, so
    building the state fails.

    Bad:
        # class GoToTable: def __init__(self, table_name, **kwargs)
        [state_descriptions.GO_TO_TABLE]
        state_module_name = "states.navigation"
        state_class_name = "GoToTable"

    Good:
        [state_descriptions.GO_TO_TABLE.arguments]
        table_name = "kitchen_table"
    """
    from smdl.source.values import POSITIONAL_ONLY

    for state, found in states.items():
        signature = found.facts.signature if found.facts is not None else None
        if signature is None:
            continue
        given = set(spec.state_arguments(state)) | CONTEXT
        cls = found.facts.ref.name
        for param in signature.required():
            if param.kind == POSITIONAL_ONLY:
                message = f"Class {name(cls)} needs the positional-only parameter {name(param.name)}, which cannot be given by name"
            elif param.name not in given:
                message = f"Class {name(cls)} needs constructor argument {name(param.name)}, which neither the spec nor the run context supplies"
            else:
                continue
            yield missing_parameter.rule(message, _header(state), TABLE, subject=(STATE, state), related=_related(found))


@rule("SM207", "undeclared-return", "`execute` returns an outcome the class does not declare")
def undeclared_return(spec, states):
    """
    The class's `execute` has `return "x"` for an outcome `x` its constructor does not
    declare. SMACH raises an error when it happens; no transition can handle it.

    Bad:
        # outcomes=['done', 'failed'], and in execute: return 'succeeded'

    Good:
        # outcomes=['done', 'failed'], and in execute: return 'done'
    """
    for state, found in states.items():
        outcomes = found.outcomes()
        returns = found.facts.returns if found.facts is not None else None
        if outcomes is None or not returns:
            continue
        cls = found.facts.ref.name
        seen = set()
        for outcome, line in returns:
            if outcome in outcomes or outcome in seen:
                continue
            seen.add(outcome)
            message = f"`execute` of class {name(cls)} returns {name(outcome)}, which it does not declare (its outcomes: {_listing(outcomes)})"
            related = ((found.facts.path, line, 1, f"`execute` returns `{outcome}` here"), *_related(found))
            yield undeclared_return.rule(message, _header(state), TABLE, subject=(STATE, state), related=related)


@rule("SM208", "userdata-not-written", "Userdata key read before any state writes it", WARNING)
def userdata_not_written(spec, states):
    """
    The class's `execute` certainly reads a userdata key (`userdata.k`, `userdata['k']`
    outside any branch or loop, before any `return`, and not guarded by
    `'k' in userdata` or `userdata.get`), but on some path from the initial
    state no earlier state writes it (`userdata.k = ...`, or declares it in
    `output_keys`). The read fails unless the key is given as initial userdata
    (`smdl run --userdata`). States whose code cannot be read count as writing
    everything, so they never cause this warning.

    Bad:
        # GO_TO reads userdata.areas; GET_PATH_PLAN writes it, but runs after GO_TO
        [state_descriptions.GO_TO.transitions]
        done = "GET_PATH_PLAN"

    Good:
        [state_descriptions.GET_PATH_PLAN.transitions]
        done = "GO_TO"
    """
    from smdl.source.flow import unwritten_reads

    if not spec.sound(NAMES, GRAPH, INITIAL) or spec.initial_state is None:
        return
    facts = {state: found.facts.userdata if found.facts is not None else None for state, found in states.items()}
    for state, keys in unwritten_reads(spec, facts).items():
        found = states[state]
        cls = found.facts.ref.name
        if state == spec.initial_state:
            where = "nothing writes before it: it is the initial state"
        else:
            where = f"no state before it writes on some path from the initial state {name(spec.initial_state)}"
        message = f"State {name(state)} reads userdata {_listing(keys)} (in class {name(cls)}), which {where}"
        yield userdata_not_written.rule(message, _header(state), TABLE, subject=(STATE, state), related=_related(found))


unparsed = define(
    "SM209",
    "module-unparsable",
    WARNING,
    "State module cannot be read or parsed",
    """
    The module of a state was found under the source roots but cannot be parsed as
    Python (for example Python 2 only syntax, or mixed tabs and spaces), so its class is
    not checked. smdl never imports it; the finding points at the line that fails.

    Bad:
        # states/pick.py: print "picking"

    Good:
        # states/pick.py: print("picking")
    """,
)



def add_findings(result, project) -> None:
    """Add the source findings for one validated file to its result, located and sorted."""
    if result.spec is None:
        return
    from smdl.pipeline import _no_gc

    with _no_gc():  # the parsed modules are many small objects, as a parsed spec is
        found = run(result.spec, project)
    result.add(found)
