"""Checks on concurrences: branches and the outcome map (SM124-SM127)."""

from __future__ import annotations

from smdl.checks.composition import composites
from smdl.language.model import CONCURRENCE, DESCRIPTIONS, MACHINE
from smdl.rules import check
from smdl.rules.diagnostics import KEY, STATE, TABLE, VALUE, WARNING, name
from smdl.rules.suggest import did_you_mean


def _concurrences(spec):
    for key, state, _ in composites(spec):
        if state.concurrence is not None and len(state.bodies) <= 1 and state.sound:
            yield key + ("concurrence",), state


@check("SM124", "no-branches", summary="A concurrence has no branches", needs=(DESCRIPTIONS,))
def no_branches(spec, facts):
    """
    A concurrence runs its branches at the same time and decides by them; with no
    branch it could never end.

    Bad:
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence]
        default_outcome = "failed"

    Good:
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence]
        default_outcome = "failed"
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence.branches.MOVE]
        state_module_name = "mdr_navigation_behaviours.move_base"
        state_class_name = "MoveBase"
    """
    if not spec.is_composite:
        return
    for key, state in _concurrences(spec):
        if not state.concurrence.branches:
            message = f"The concurrence of {name(state.name)} has no branches; add `[{_dotted(key)}.branches.NAME]` tables"
            yield no_branches.rule(message, key + ("branches",), TABLE, subject=(STATE, key[1]))


def _dotted(key) -> str:
    from smdl.rules.diagnostics import format_key

    return format_key(key)


@check("SM125", "bad-outcome-map-entry", summary="An `outcome_map` entry is empty or names a branch that does not exist", needs=(DESCRIPTIONS,))
def bad_entry(spec, facts):
    """
    Each `outcome_map` entry names the branches that must have ended, and with what,
    for the entry to be chosen. An empty entry would always be satisfied; a branch
    name that is not one of the concurrence's branches can never end.

    Bad:
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence.outcome_map]
        found = { SCANN = "OBJECT_FOUND" }

    Good:
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence.outcome_map]
        found = { SCAN = "OBJECT_FOUND" }
    """
    if not spec.is_composite:
        return
    for key, state in _concurrences(spec):
        branches = state.concurrence.branches
        for outcome, entry in state.concurrence.outcome_map.items():
            where = key + ("outcome_map", outcome)
            if not entry:
                message = f"Entry {name(outcome)} of the outcome map of {name(state.name)} names no branch, so it would always be chosen"
                yield bad_entry.rule(message, where, KEY, subject=(STATE, key[1]))
                continue
            for branch, outcomes in entry.items():
                if branch not in branches:
                    hint = did_you_mean(branch, list(branches), "branch")
                    message = f"Entry {name(outcome)} of the outcome map of {name(state.name)} names {name(branch)}, which is not a branch{hint}"
                    yield bad_entry.rule(message, where + (branch,), KEY, subject=(STATE, key[1]))
                elif not outcomes:
                    message = f"Entry {name(outcome)} of the outcome map of {name(state.name)} lists no outcome for branch {name(branch)}"
                    yield bad_entry.rule(message, where + (branch,), VALUE, subject=(STATE, key[1]))


def branch_outcomes(branch):
    """The outcomes a machine or concurrence branch declares, or None (a leaf's, or unknown)."""
    if branch is None or len(branch.bodies) > 1:
        return None
    if branch.kind == MACHINE:
        return None if branch.machine is None else branch.machine.outcomes
    if branch.kind == CONCURRENCE and branch.concurrence.default_outcome:
        return branch.concurrence.outcomes
    return None


def _undeclared(entry, branches):
    """``(branch, index, outcome, declared)`` for outcomes a machine or concurrence branch does not declare."""
    for branch, outcomes in entry.items():
        declared = branch_outcomes(branches.get(branch))
        if declared is None:
            continue
        for index, outcome in enumerate(outcomes):
            if outcome not in declared:
                yield branch, index, outcome, declared


@check("SM126", "unknown-branch-outcome", summary="An `outcome_map` entry asks a machine or concurrence branch for an outcome it does not declare", needs=(DESCRIPTIONS,))
def unknown_branch_outcome(spec, facts):
    """
    A branch that runs a machine can only end with one of that machine's `outcomes`,
    and a branch that is itself a concurrence only with one of its outcomes (its
    `outcome_map` keys and `default_outcome`), so an entry asking it for another name
    can never be satisfied.

    Bad:
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence.outcome_map]
        found = { SCAN = "FOUND" }        # scan.toml: OBJECT_FOUND, FAILED

    Good:
        [state_descriptions.MOVE_WHILE_SCANNING.concurrence.outcome_map]
        found = { SCAN = "OBJECT_FOUND" }
    """
    if not spec.is_composite:
        return
    for key, state in _concurrences(spec):
        map_ = state.concurrence.outcome_map
        for outcome, entry in map_.items():
            for branch, index, wanted, declared in _undeclared(entry, state.concurrence.branches):
                where = key + ("outcome_map", outcome, branch)
                if (outcome, branch) not in state.concurrence.singles:
                    where += (index,)
                body = state.concurrence.branches[branch]
                what = f"its machine {name(body.machine.sm_id)}" if body.kind == MACHINE else "its concurrence"
                message = (
                    f"Entry {name(outcome)} asks branch {name(branch)} for {name(wanted)}, which is not an outcome of "
                    f"{what}{did_you_mean(wanted, list(declared), 'outcome')}"
                )
                yield unknown_branch_outcome.rule(message, where, VALUE, subject=(STATE, key[1]))


@check("SM127", "unchoosable-entry", WARNING, "An `outcome_map` entry can never be chosen", needs=(DESCRIPTIONS,))
def unchoosable_entry(spec, facts):
    """
    Entries of an outcome map are tried in document order and the first satisfied
    one decides. This entry can never decide: an earlier entry is satisfied whenever
    it is (it asks the same branches for no more than this one does), or it needs a
    branch outcome that branch's machine can never reach.

    Bad:
        [state_descriptions.DOCK_AND_LIGHTS.concurrence.outcome_map]
        docked = { DOCK = "done" }
        all_done = { DOCK = "done", LIGHTS = "done" }    # `docked` always wins

    Good:
        [state_descriptions.DOCK_AND_LIGHTS.concurrence.outcome_map]
        all_done = { DOCK = "done", LIGHTS = "done" }
        docked = { DOCK = "done" }
    """
    if not spec.is_composite:
        return
    for key, state in _concurrences(spec):
        branches = state.concurrence.branches
        earlier = []
        for outcome, entry in state.concurrence.outcome_map.items():
            if not _well_formed(entry, branches):
                continue
            where = key + ("outcome_map", outcome)
            shadow = next((o for o, e in earlier if _implies(entry, e)), None)
            if shadow is not None:
                message = f"Entry {name(outcome)} of {name(state.name)} can never be chosen: the earlier entry {name(shadow)} is satisfied whenever it is"
                yield unchoosable_entry.rule(message, where, KEY, subject=(STATE, key[1]))
            else:
                dead = _dead_branch(entry, branches)
                if dead is not None:
                    message = (
                        f"Entry {name(outcome)} of {name(state.name)} can never be chosen: branch {name(dead)} "
                        "can never end with the outcomes it lists"
                    )
                    yield unchoosable_entry.rule(message, where, KEY, subject=(STATE, key[1]))
            earlier.append((outcome, entry))


def _well_formed(entry, branches) -> bool:
    if not entry or any(b not in branches or not o for b, o in entry.items()):
        return False
    return next(_undeclared(entry, branches), None) is None


def _implies(entry, earlier) -> bool:
    """Whether ``earlier`` is satisfied whenever ``entry`` is."""
    return all(b in entry and set(entry[b]) <= set(o) for b, o in earlier.items())


def _dead_branch(entry, branches):
    for branch, outcomes in entry.items():
        possible = branches[branch].possible
        if possible is not None and not set(outcomes) & possible:
            return branch
    return None
