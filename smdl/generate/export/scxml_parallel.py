"""The SCXML of a concurrence: a ``<parallel>`` with one region per branch (design, section 10).

A branch is a region ``<state id="P.BRANCH">``: a machine branch holds its machine, whose
outcomes are the region's finals; a leaf branch holds one running state ``P.BRANCH.smdl.run``
and a final per outcome the outcome map names for it, plus ``P.BRANCH.smdl.other`` for any
other outcome (the branch ends there, as in smdl's runtime); a concurrence branch holds a
nested ``<parallel id="P.BRANCH.smdl.run">`` whose own outcome map leads to the region's
finals, one per outcome of that concurrence. The outcome map becomes ``In(...)`` guarded
transitions on the parallel, in document order (eventless for ``on_decision``, so leaving
the parallel as soon as one holds cancels the other regions' invokes), and the default is
the last, unguarded ``done.state.ID`` transition.

SCXML matches an event name by token prefix, so ``done.state.P`` would also match the
``done.state.P.MOVE`` a region raises when it ends (and whatever a nested parallel raises
below it), and it would be offered to the map from every region; each region therefore
consumes every region's done event with a targetless transition, and only the parallel's
own done event reaches the map.
"""

from __future__ import annotations

from smdl.generate.export.scxml import attr, ecmascript
from smdl.generate.export.scxml_tree import invoke, invoke_id, machine_body, outcome_transition, qualify
from smdl.language.model import CONCURRENCE, MACHINE

RUN = "smdl.run"  # the running part of a leaf or concurrence branch (two segments: no path can make it)
OTHER = "smdl.other"  # where a leaf branch ends with an outcome the map does not name


def concurrence_body(lines: list, owner, concurrence, ident: str, depth: int, target) -> None:
    """The regions of a concurrence, then its outcome map as transitions in document order.

    ``owner`` is the machine the concurrence is in (its global arguments reach leaf branches);
    ``target(outcome)`` is the id a concurrence outcome leads to.
    """
    pad = "  " * depth
    regions = [qualify(ident, name) for name in concurrence.branches]
    for name, branch in concurrence.branches.items():
        region = qualify(ident, name)
        if branch.kind == MACHINE:
            inner = branch.machine
            lines.append(f"{pad}<state id={attr(region)} initial={attr(qualify(region, inner.initial_state))}>")
            machine_body(lines, inner, region, depth + 1, concurrent=True)
        elif branch.kind == CONCURRENCE:
            nested_region(lines, owner, branch.concurrence, region, depth)
        else:
            leaf_region(lines, owner, concurrence, name, branch, region, depth)
        for done in regions:
            lines.append(f"{pad}  <transition event={attr('done.state.' + done)}/>")
        lines.append(f"{pad}</state>")
    on_decision = concurrence.preempt == "on_decision"
    for outcome, entry in concurrence.outcome_map.items():
        cond = " && ".join(
            "(" + " || ".join(f"In({ecmascript(qualify(qualify(ident, b), o))})" for o in outcomes) + ")"
            for b, outcomes in entry.items()
        )
        trigger = "" if on_decision else f"event={attr('done.state.' + ident)} "
        lines.append(f"{pad}<transition {trigger}cond={attr(cond)} target={attr(target(outcome))}/>")
    lines.append(f"{pad}<transition event={attr('done.state.' + ident)} target={attr(target(concurrence.default_outcome))}/>")


def leaf_region(lines: list, owner, concurrence, name: str, branch, region: str, depth: int) -> None:
    """A leaf branch: one running state, a final per outcome the map names for it, one for any other."""
    pad, run, other = "  " * depth, f"{region}.{RUN}", f"{region}.{OTHER}"
    named = list(dict.fromkeys(o for entry in concurrence.outcome_map.values() for o in entry.get(name, ())))
    arguments = dict(owner.arguments)
    arguments.update(branch.arguments)
    lines.append(f"{pad}<state id={attr(region)} initial={attr(run)}>")
    lines.append(f"{pad}  <state id={attr(run)}>")
    invoke(lines, branch, arguments, depth + 2, invoke_id(region))
    for outcome in named:
        lines.append(f"{pad}    {outcome_transition(outcome, qualify(region, outcome), region)}")
    lines.append(f"{pad}    {outcome_transition(None, other, region)}")
    lines.append(f"{pad}  </state>")
    for outcome in named:
        lines.append(f"{pad}  <final id={attr(qualify(region, outcome))}/>")
    lines.append(f"{pad}  <final id={attr(other)}/>")


def nested_region(lines: list, owner, concurrence, region: str, depth: int) -> None:
    """A concurrence branch: its own ``<parallel>``, whose outcome map ends the region in a final per outcome."""
    pad, run = "  " * depth, f"{region}.{RUN}"
    lines.append(f"{pad}<state id={attr(region)} initial={attr(run)}>")
    lines.append(f"{pad}  <parallel id={attr(run)}>")
    concurrence_body(lines, owner, concurrence, run, depth + 2, lambda outcome: qualify(region, outcome))
    lines.append(f"{pad}  </parallel>")
    for outcome in concurrence.outcomes:
        lines.append(f"{pad}  <final id={attr(qualify(region, outcome))}/>")
