"""Tests of a concurrence state: one per ``outcome_map`` entry, one for ``default_outcome``.

The branch fakes are scripted so that the wanted entry decides whatever the order in which
the branches end (threads make that order a matter of scheduling):

- ``preempt = "never"``: every branch ends; the outcomes are chosen so that the entry is the
  first one satisfied (document order) by all of them together.
- ``preempt = "on_decision"``: the branches the entry names end with outcomes chosen so that
  no entry is satisfied by any part of them, and the entry is the first satisfied by all;
  every other branch is *held*: its fake blocks until it is asked to preempt (with a
  deadline, so a bug fails instead of hanging), and the named branches wait until every held
  fake has started, so the test can assert that each held branch received
  ``request_preempt`` and that ``concurrence_decided`` lists it in ``preempted``.
- the default: every branch ends with outcomes that satisfy no entry.

An entry no choice of outcomes lets decide (SM127, or outcomes its machine cannot reach) is
listed in the header as not coverable.
"""

from __future__ import annotations

from itertools import combinations, islice, product

from smdl.generate.testgen.composite import Plan
from smdl.generate.testgen.files import shown
from smdl.generate.testgen.paths import outcome_runs
from smdl.generate.testgen.script import Script, key

UNMAPPED = "smdl_unmapped_outcome"  # what a leaf branch returns to satisfy no entry
HELD = "smdl_preempted"  # what a held leaf branch returns once asked to preempt
_LIMIT = 20000  # assignments tried per test (the maps of real specs are small)


def _first(outcome_map, ended) -> str | None:
    for entry, wanted in outcome_map.items():
        if all(b in ended and ended[b] in allowed for b, allowed in wanted.items()):
            return entry
    return None


def _choices(concurrence, branch_name, runs) -> list:
    """The outcomes a branch can be scripted to end with."""
    branch = concurrence.branches[branch_name]
    if branch.kind == "leaf":
        named = [o for wanted in concurrence.outcome_map.values() for o in wanted.get(branch_name, ())]
        return [*dict.fromkeys(named), UNMAPPED]
    if branch.kind == "machine":
        return list(runs[branch_name])
    return list(branch.concurrence.outcomes)


def _assign(concurrence, entry, runs):
    """``(ended, held)`` that make ``entry`` (None: the default) decide, or None."""
    names = list(concurrence.branches)
    omap = concurrence.outcome_map
    on_decision = concurrence.preempt == "on_decision"
    if entry is not None and on_decision:
        named = [b for b in names if b in omap[entry]]
        options = [[o for o in omap[entry][b] if o in _choices(concurrence, b, runs)] for b in named]
        for chosen in islice(product(*options), _LIMIT):
            ended = dict(zip(named, chosen, strict=True))
            parts = (dict(c) for n in range(1, len(named)) for c in combinations(ended.items(), n))
            if _first(omap, ended) == entry and all(_first(omap, part) is None for part in parts):
                return ended, [b for b in names if b not in ended]
        return None
    options = [_choices(concurrence, b, runs) for b in names]
    for chosen in islice(product(*options), _LIMIT):
        ended = dict(zip(names, chosen, strict=True))
        if _first(omap, ended) == entry:
            return ended, []
    return None


def concurrence_plans(definition, state_name: str, name_of) -> Plan:
    """The tests of concurrence ``state_name``: ``name_of(entry or None)`` names each."""
    plan = Plan()
    state = definition.descriptions[state_name]
    concurrence = state.concurrence
    runs = {b: outcome_runs(branch.machine) for b, branch in concurrence.branches.items() if branch.kind == "machine"}
    for entry in [*concurrence.outcome_map, None]:
        told = f"entry {shown(entry)}" if entry is not None else f"the default ({shown(concurrence.default_outcome)})"
        script = Script(definition)
        prefix = script.to(state_name)
        if prefix is None:
            plan.uncoverable.append(f"{state_name} (the initial state cannot reach it): {told}")
            continue
        found = _assign(concurrence, entry, runs)
        if found is None:
            plan.uncoverable.append(f"{state_name} {told}: no outcomes of its branches let it decide (SM127)")
            continue
        ended, held = found
        script.scripted({state_name})
        script.walk(prefix)
        script.paths.append(state_name)
        for branch_name, branch in concurrence.branches.items():
            _branch(script, state_name, branch_name, branch, ended.get(branch_name), branch_name in held, runs)
        outcome = entry if entry is not None else concurrence.default_outcome
        target = state.transitions[outcome]
        if target == state_name:
            plan.uncoverable.append(f"{state_name} {told}: its transition leads back into it (not scripted)")
            continue
        script.steps.append((state_name, outcome, target))
        script.decided = {
            "outcome": outcome,
            "entry": entry,
            "preempted": held,
            "branch_outcomes": {b: ended.get(b, HELD if concurrence.branches[b].kind != "machine" else None)
                                for b in concurrence.branches},
        }
        script.covers = [f"{shown(state_name)} --{shown(outcome)}--> {shown(target)} ({told}"
                         + (f"; preempts {', '.join(map(shown, held))})" if held else ")")]
        script.finish(target, state_name, None)
        plan.tests.append((name_of(entry), script))
    return plan


def _branch(script, state_name, branch_name, branch, outcome, held, runs) -> None:
    """Fakes of one branch: it ends with ``outcome`` (its inner shortest path), or it is held."""
    where = key(state_name, branch_name)
    if branch.kind != "machine":
        script.fake(where)
        script.paths.append(where)
        if held:
            script.held[where] = HELD
        else:
            script.visit(where, outcome, None, enter=False)
            script.gated.append(where)
        return
    inner = branch.machine
    for name in inner.descriptions:
        script.fake(key(where, name))
    script.paths.append(where)
    if held:
        first = key(where, inner.initial_state)
        script.held[first] = HELD
        script.paths.append(first)
        return
    steps = runs[branch_name][outcome].steps
    script.walk(steps, (state_name, branch_name))
    first = key(where, steps[0].state)
    script.gated.append(first)
