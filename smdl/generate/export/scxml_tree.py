"""The SCXML of the states of a machine tree (composition design, section 10); a flat machine is a tree of leaves.

A ``machine`` state is a compound ``<state>`` holding its machine's states, with ids
qualified by path (escaped names joined by ``.``, so ids stay unique and one-to-one: an
escaped name never holds a dot, and a name ``smdl`` is escaped too, so that the ``smdl.``
ids the export adds cannot meet a path); each sub-outcome is a ``<final>`` whose
``<donedata>`` is the outcome name, and the parent's transitions are guarded
``done.state.ID`` transitions. A ``concurrence`` is a ``<parallel>``
(see "Concurrences" below).

Inside a concurrence several leaves run at once and every region sees every event, so a
leaf there names its ``<invoke id="ID.smdl.invoke">`` and takes an ``outcome.NAME`` event
only when ``_event.invokeid`` is that id: the event an invoked service sends carries the
id of its invocation (SCXML 6.4). Outside concurrences one leaf runs at a time and its
transitions stay unguarded, as in a flat export.
"""

from __future__ import annotations

from smdl.generate.export.scxml_text import PREEMPT_EVENT, PREEMPTED, attr, ecmascript, event, xml_id
from smdl.language.model import CONCURRENCE, MACHINE

INVOKE = "smdl.invoke"  # suffix of the id of a concurrent leaf's invocation (two segments: no path can make it)


def segment(name: str) -> str:
    """One name of a path as an id segment: :func:`xml_id`, with ``smdl`` (the export's own) escaped."""
    return "_x0073_mdl" if name == "smdl" else xml_id(name)


def qualify(prefix: str, name: str) -> str:
    """The id of ``name`` inside the machine whose state id is ``prefix`` (``""``: the root)."""
    return f"{prefix}.{segment(name)}" if prefix else segment(name)


def invoke_id(ident: str) -> str:
    """The id of the invocation of the leaf whose state (or leaf branch region) is ``ident``."""
    return f"{ident}.{INVOKE}"


def machine_body(lines: list, spec, prefix: str, depth: int, concurrent: bool = False, top=segment) -> None:
    """Every state of ``spec``, then its outcomes as ``<final>`` states.

    ``top`` writes the ids of the root machine's states and outcomes (``prefix`` empty).
    """
    for name, state in spec.descriptions.items():
        write_state(lines, spec, name, state, prefix, depth, concurrent, top)
    pad = "  " * depth
    for outcome in dict.fromkeys(spec.outcomes):
        if not prefix:
            lines.append(f"{pad}<final id={attr(top(outcome))}/>")
            continue
        lines.append(f"{pad}<final id={attr(qualify(prefix, outcome))}>")
        lines.append(f"{pad}  <donedata><content expr={attr(ecmascript(outcome))}/></donedata>")
        lines.append(f"{pad}</final>")


def write_state(lines: list, spec, name: str, state, prefix: str, depth: int, concurrent: bool, top=segment) -> None:
    """One state of a machine, whatever its body, with the machine's transitions on it."""
    def here(other: str) -> str:  # the id of a state or outcome of this machine
        return qualify(prefix, other) if prefix else top(other)

    pad, ident = "  " * depth, here(name)
    if state.kind == MACHINE:
        inner = state.machine
        lines.append(f"{pad}<state id={attr(ident)} initial={attr(qualify(ident, inner.initial_state))}>")
        machine_body(lines, inner, ident, depth + 1, concurrent)
        for outcome, target in state.transitions.items():
            cond = f"_event.data === {ecmascript(outcome)}"
            lines.append(f"{pad}  <transition event={attr('done.state.' + ident)} cond={attr(cond)} "
                         f"target={attr(here(target))}/>")
    elif state.kind == CONCURRENCE:
        lines.append(f"{pad}<parallel id={attr(ident)}>")
        concurrence_body(lines, spec, state.concurrence, ident, depth + 1,
                         lambda outcome: here(state.transitions[outcome]))
    else:
        lines.append(f"{pad}<state id={attr(ident)}>")
        invoke(lines, state, spec.state_arguments(name), depth + 1, invoke_id(ident) if concurrent else None)
        for outcome, target in state.transitions.items():
            lines.append(f"{pad}  {outcome_transition(outcome, here(target), ident if concurrent else None)}")
    if not prefix:
        lines.append(f'{pad}  <transition event="{PREEMPT_EVENT}" target="{PREEMPTED}"/>')
    lines.append(f"{pad}</{'parallel' if state.kind == CONCURRENCE else 'state'}>")


def outcome_transition(outcome: str | None, target: str, leaf: str | None) -> str:
    """``<transition>`` on the event of ``outcome`` (None: any outcome), addressed to ``leaf``'s invoke if given."""
    trigger = event(outcome) if outcome is not None else "outcome"
    cond = f" cond={attr('_event.invokeid === ' + ecmascript(invoke_id(leaf)))}" if leaf is not None else ""
    return f"<transition event={attr(trigger)}{cond} target={attr(target)}/>"


def invoke(lines: list, state, arguments: dict, depth: int, ident: str | None = None) -> None:
    """The ``<invoke>`` naming a leaf's class (and its id, when given), one ``<param>`` per bound argument."""
    pad = "  " * depth
    named = f" id={attr(ident)}" if ident is not None else ""
    head = f"<invoke type=\"smdl:python\"{named} smdl:class={attr(state.module + ':' + state.class_name)}"
    lines.append(f"{pad}{head}>" if arguments else f"{pad}{head}/>")
    for key, value in arguments.items():
        lines.append(f"{pad}  <param name={attr(xml_id(key))} expr={attr(ecmascript(value))}/>")
    if arguments:
        lines.append(f"{pad}</invoke>")


# Concurrences --------------------------------------------------------------------------------
#
# The SCXML of a concurrence: a ``<parallel>`` with one region per branch (design, section 10).
#
# A branch is a region ``<state id="P.BRANCH">``: a machine branch holds its machine, whose
# outcomes are the region's finals; a leaf branch holds one running state ``P.BRANCH.smdl.run``
# and a final per outcome the outcome map names for it, plus ``P.BRANCH.smdl.other`` for any
# other outcome (the branch ends there, as in smdl's runtime); a concurrence branch holds a
# nested ``<parallel id="P.BRANCH.smdl.run">`` whose own outcome map leads to the region's
# finals, one per outcome of that concurrence. The outcome map becomes ``In(...)`` guarded
# transitions on the parallel, in document order (eventless for ``on_decision``, so leaving
# the parallel as soon as one holds cancels the other regions' invokes), and the default is
# the last, unguarded ``done.state.ID`` transition.
#
# SCXML matches an event name by token prefix, so ``done.state.P`` would also match the
# ``done.state.P.MOVE`` a region raises when it ends (and whatever a nested parallel raises
# below it), and it would be offered to the map from every region; each region therefore
# consumes every region's done event with a targetless transition, and only the parallel's
# own done event reaches the map.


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
