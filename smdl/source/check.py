"""Checks of a spec against the state classes it names, read with ``ast`` (``--source``).

These rules run only when source roots are given; each looks at facts that
:mod:`smdl.source` is certain of and says nothing where the code is dynamic. They run
on every leaf of the tree (:mod:`smdl.source.check_tree`): each machine's states and
each concurrence's leaf branches, in every use of every machine, with the arguments
bound for that use. Findings point into the file that declares the leaf
(:mod:`smdl.source.check_place`); those about a class carry its location as ``related``.
The rules about arguments and userdata are in :mod:`smdl.source.check_args`.
"""

from __future__ import annotations

from smdl.language.model import DESCRIPTIONS, GRAPH
from smdl.rules import define
from smdl.rules.diagnostics import STATE, TABLE, TRANSITION, VALUE, WARNING, name
from smdl.rules.fixes import rename
from smdl.rules.suggest import closest, did_you_mean
from smdl.source import Lookup

# Constructor parameters the run context fills by name (ROPOD's `Cls(name, experiment_server, **kwargs)`,
# mas' `Cls(save_sm_state=False, **kwargs)`, smdl's `sm_id` and `state_name`).
CONTEXT = frozenset({"name", "state_name", "sm_id", "experiment_server", "save_sm_state"})
_SHOWN = 6
_CHECKS: list = []


def rule(code, slug, summary, severity="error"):
    """Register a source check: ``fn(scope) -> diagnostics`` (keys relative to the scope's body); its docstring is the explanation."""

    def register(fn):
        fn.rule = define(code, slug, severity, summary, fn.__doc__ or "")
        _CHECKS.append(fn)
        return fn

    return register


def run(scopes) -> list:
    """``[(scope, unlocated findings)]`` for every scope; none for a machine whose states cannot be trusted."""
    out = []
    for scope in scopes:
        found: list = []
        if scope.machine.sound(DESCRIPTIONS):
            for check in _CHECKS:
                found.extend(check(scope))
        out.append((scope, found))
    return out


def listing(items) -> str:
    items = sorted(items)
    shown = ", ".join(name(i) for i in items[:_SHOWN])
    return shown + (", …" if len(items) > _SHOWN else "") if items else "none"


def what(leaf) -> str:
    """``state `A``` or ``branch `SCAN` of concurrence `C```, as messages name a leaf."""
    if leaf.is_branch:
        return f"branch {name(leaf.name)} of concurrence {name(leaf.key[1])}"
    return f"state {name(leaf.name)}"


def subject(leaf) -> tuple:
    return () if leaf.is_branch else (STATE, leaf.name)


def related(found: Lookup):
    facts = found.facts
    assert facts is not None  # only asked of classes that were found
    return ((facts.path, facts.line, facts.column, f"class `{facts.ref.name}` is defined here"),)


@rule("SM201", "module-not-found", "State module not found under the source roots", WARNING)
def module_not_found(scope):
    """
    With `--source`, smdl looks for each `state_module_name` under the source roots
    (every folder below them that is not a package counts, so ROS `ros/src` layouts
    need no set-up). A module that is not there cannot be checked; often the name has
    a typo, or a root is missing (the message then names the module under the roots
    that was probably meant: the same dotted path misspelt, which defines the class).
    A warning, as the module may be installed elsewhere.
    Leaves of nested machines (in this file or another) and concurrence branches are
    looked up under the same roots, as `smdl run` imports every leaf of a tree from one
    Python path.

    Bad:
        state_module_name = "ropod_experiment_executor.commands.dok"

    Good:
        state_module_name = "ropod_experiment_executor.commands.dock"
    """
    for leaf in scope.leaves:
        found = leaf.found
        if found.status == Lookup.NO_MODULE:
            message = f"Module {name(leaf.state.module)} of {what(leaf)} is not found under the source roots"
            if found.meant is not None:
                message += f"; did you mean {name(found.meant)}?"
            yield module_not_found.rule(message, (*leaf.key, "state_module_name"), VALUE, subject=subject(leaf))
        elif found.status == Lookup.UNPARSED:
            module = found.module
            message = f"Module {name(module.name)} of {what(leaf)} {module.error}, so its class is not checked"
            where = ((module.file.path, module.error_line or 1, 1, "the module is here"),)
            yield unparsed(message, (*leaf.key, "state_module_name"), VALUE, subject=subject(leaf), related=where)


@rule("SM202", "class-not-found", "State class not defined in its module")
def class_not_found(scope):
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
    for leaf in scope.leaves:
        if leaf.found.status != Lookup.NO_CLASS:
            continue
        module = leaf.found.module
        message = f"Class {name(leaf.state.class_name)} is not defined in module {name(module.name)}"
        hint = did_you_mean(leaf.state.class_name, sorted(module.classes), "class")
        where = ((module.file.path, 1, 1, f"module `{module.name}` is here"),)
        yield class_not_found.rule(message + hint, (*leaf.key, "state_class_name"), VALUE, subject=subject(leaf), related=where)


@rule("SM203", "undeclared-outcome-transition", "Transition for an outcome the class never declares")
def undeclared_transition(scope):
    """
    The state's transitions name an outcome that its class does not declare (in
    `outcomes=[...]` passed to SMACH's `State.__init__`, through its base classes, or a
    class attribute `outcomes`). SMACH refuses such a machine; with smdl the transition
    can never be taken. Often a misspelt outcome. A concurrence branch has no
    transitions: for a branch run by a class, an `outcome_map` entry that asks it for
    an outcome its class never declares is reported (it can never be satisfied, as
    SM126 says for a machine branch).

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
    for leaf in scope.leaves:
        outcomes = leaf.found.outcomes()
        if outcomes is None:
            continue
        if leaf.is_branch:
            yield from _undeclared_asked(leaf, outcomes)
            continue
        cls = leaf.found.facts.ref.name
        for outcome, target in leaf.state.transitions.items():
            if outcome not in outcomes:
                meant = closest(outcome, sorted(outcomes))
                message = (
                    f"State {name(leaf.name)} has a transition for {name(outcome)}, which class {name(cls)} never declares "
                    f"(its outcomes: {listing(outcomes)}){f'; did you mean {name(meant)}?' if meant is not None else ''}"
                )
                taken = meant is None or meant in leaf.state.transitions
                yield undeclared_transition.rule(
                    message, (*leaf.key, "transitions", outcome), subject=(TRANSITION, leaf.name, outcome, target),
                    related=related(leaf.found), fix=() if taken else rename(outcome, meant, safe=False),
                )


def _undeclared_asked(leaf, outcomes):
    """SM203 for a leaf branch: each `outcome_map` entry naming an outcome its class never declares."""
    concurrence, table = leaf.concurrence
    cls = leaf.found.facts.ref.name
    for entry_name, entry in concurrence.outcome_map.items():
        asked = entry.get(leaf.name, ())
        single = (entry_name, leaf.name) in concurrence.singles
        for index, outcome in enumerate(asked):
            if outcome in outcomes:
                continue
            message = (
                f"Entry {name(entry_name)} of the outcome map asks branch {name(leaf.name)} for {name(outcome)}, which "
                f"class {name(cls)} never declares (its outcomes: {listing(outcomes)}){did_you_mean(outcome, sorted(outcomes))}"
            )
            key = (*table, "outcome_map", entry_name, leaf.name, *(() if single else (index,)))
            yield undeclared_transition.rule(message, key, VALUE, related=related(leaf.found))


@rule("SM204", "unhandled-outcome", "Outcome the class declares but no transition handles")
def unhandled_outcome(scope):
    """
    The class declares an outcome that the state's transitions do not handle. When
    the state returns it, the machine has nowhere to go (SMACH refuses such a machine
    when it is built; smdl would stop with an error after the robot acted). Not
    reported for a concurrence branch: an outcome no `outcome_map` entry names is
    fine there, the concurrence then ends with its `default_outcome`.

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
    if not scope.machine.sound(GRAPH):
        return
    for leaf in scope.leaves:
        outcomes = leaf.found.outcomes()
        if outcomes is None or leaf.is_branch:
            continue
        handled = leaf.state.transitions
        cls = leaf.found.facts.ref.name
        for outcome in sorted(outcomes - set(handled)):
            message = f"Outcome {name(outcome)} of class {name(cls)} has no transition in state {name(leaf.name)}"
            yield unhandled_outcome.rule(message, leaf.key, TABLE, subject=subject(leaf), related=related(leaf.found))


@rule("SM207", "undeclared-return", "`execute` returns an outcome the class does not declare")
def undeclared_return(scope):
    """
    The class's `execute` has `return "x"` for an outcome `x` its constructor does not
    declare. SMACH raises an error when it happens; no transition (or `outcome_map`
    entry, for a concurrence branch) can handle it.

    Bad:
        # outcomes=['done', 'failed'], and in execute: return 'succeeded'

    Good:
        # outcomes=['done', 'failed'], and in execute: return 'done'
    """
    for leaf in scope.leaves:
        found = leaf.found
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
            message = f"`execute` of class {name(cls)} returns {name(outcome)}, which it does not declare (its outcomes: {listing(outcomes)})"
            where = ((found.facts.path, line, 1, f"`execute` returns `{outcome}` here"), *related(found))
            yield undeclared_return.rule(message, leaf.key, TABLE, subject=subject(leaf), related=where)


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



def add_findings(result, project, session=None) -> None:
    """Add the source findings of one validated spec (and of the files its tree uses) to their results.

    ``session`` is the :class:`smdl.compose.Session` that validated it (the bodies of
    a composed spec); without it a composed spec is loaded again to find them.
    """
    if result.spec is None:
        return
    from smdl import rules
    from smdl.language.result import no_gc
    from smdl.source.check_place import Reports, merge
    from smdl.source.check_tree import scopes

    reports = project.reports
    if reports is None:  # the first spec of a run
        rules.load_catalogue()  # every source check registers itself (those of smdl.source.check_args too)
        reports = project.reports = Reports()
    reports.register(result)
    with no_gc():  # the parsed modules are many small objects, as a parsed spec is
        tree, bodies, root_body = result.spec, None, None
        if tree.is_composite:
            tree, bodies, root_body = _composed(result, session)
        if tree is None:
            return
        found = run(scopes(tree, project, bodies, root_body))
        by_file = merge(reports, result, found)
    for target, diagnostics in by_file:
        target.add(diagnostics)


def _composed(result, session):
    """``(bound tree, body index, root body)`` of a composed spec's result."""
    from smdl.compose import Session
    from smdl.compose.bodies import ROOT_BODY
    from smdl.source.check_tree import body_index

    tree = result.spec
    if session is None:
        session = Session()
        again, _ = session.validate(result.path, result.text)
        tree = again.spec if again is not None else None
    loaded = session.run.files.known(result.path)
    root_body = loaded.bodies.get(ROOT_BODY) if loaded is not None else None
    if tree is None or root_body is None or root_body.spec is None:
        return result.spec, None, None  # cannot be placed: the root machine's own leaves only
    return tree, body_index(session), root_body
