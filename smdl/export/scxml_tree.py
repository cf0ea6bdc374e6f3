"""The SCXML of a composed machine (composition design, section 10).

A ``machine`` state is a compound ``<state>`` holding its machine's states, with ids
qualified by path (escaped names joined by ``.``, so ids stay unique and one-to-one: an
escaped name never holds a dot); each sub-outcome is a ``<final>`` whose ``<donedata>``
is the outcome name, and the parent's transitions are guarded ``done.state.ID``
transitions. A ``concurrence`` is a ``<parallel>`` with one region per branch and one
``<final>`` per branch outcome; its outcome-map entries are ``In(...)`` guarded
transitions on the parallel, in document order (eventless for ``on_decision``), and the
default is the last, unguarded ``done.state.ID`` transition.

Two limits of the ``outcome.NAME`` event mapping inside a concurrence: an event is seen by
every region, so two branches whose running states share an outcome name both take it
(``_event.invokeid`` would tell them apart; not written yet), and a leaf branch outcome the
map does not name has no ``<final>``, so the region keeps running where smdl's runtime
ends the branch.

SCXML matches an event name by token prefix, so ``done.state.P`` would also match the
``done.state.P.MOVE`` a region raises when it ends, and it would be offered to the map
from every region; each region therefore consumes every region's done event with a
targetless transition, and only the parallel's own done event reaches the map.
"""

from __future__ import annotations

from smdl.export.scxml import PREEMPT_EVENT, PREEMPTED, attr, ecmascript, event, xml_id
from smdl.model import CONCURRENCE, MACHINE

RUN = "smdl.run"  # the running state of a leaf branch (two segments: no path can make it)


class ExportError(ValueError):
    """A machine shape this exporter cannot write (said to the user in one line)."""


def qualify(prefix: str, name: str) -> str:
    """The id of ``name`` inside the machine whose state id is ``prefix`` (``""``: the root)."""
    return f"{prefix}.{xml_id(name)}" if prefix else xml_id(name)


def machine_body(lines: list, spec, prefix: str, depth: int) -> None:
    """Every state of ``spec``, then its outcomes as ``<final>`` states."""
    for name, state in spec.descriptions.items():
        write_state(lines, spec, name, state, prefix, depth)
    pad = "  " * depth
    for outcome in dict.fromkeys(spec.outcomes):
        if not prefix:
            lines.append(f"{pad}<final id={attr(xml_id(outcome))}/>")
            continue
        lines.append(f"{pad}<final id={attr(qualify(prefix, outcome))}>")
        lines.append(f"{pad}  <donedata><content expr={attr(ecmascript(outcome))}/></donedata>")
        lines.append(f"{pad}</final>")


def write_state(lines: list, spec, name: str, state, prefix: str, depth: int) -> None:
    """One state of a machine, whatever its body, with the machine's transitions on it."""
    pad, ident = "  " * depth, qualify(prefix, name)
    if state.kind == MACHINE:
        inner = state.machine
        lines.append(f"{pad}<state id={attr(ident)} initial={attr(qualify(ident, inner.initial_state))}>")
        machine_body(lines, inner, ident, depth + 1)
        for outcome, target in state.transitions.items():
            cond = f"_event.data === {ecmascript(outcome)}"
            lines.append(f"{pad}  <transition event={attr('done.state.' + ident)} cond={attr(cond)} "
                         f"target={attr(qualify(prefix, target))}/>")
    elif state.kind == CONCURRENCE:
        lines.append(f"{pad}<parallel id={attr(ident)}>")
        concurrence_body(lines, spec, state, prefix, ident, depth + 1)
    else:
        lines.append(f"{pad}<state id={attr(ident)}>")
        invoke(lines, state, spec.state_arguments(name), depth + 1)
        for outcome, target in state.transitions.items():
            lines.append(f"{pad}  <transition event={attr(event(outcome))} target={attr(qualify(prefix, target))}/>")
    if not prefix:
        lines.append(f'{pad}  <transition event="{PREEMPT_EVENT}" target="{PREEMPTED}"/>')
    lines.append(f"{pad}</{'parallel' if state.kind == CONCURRENCE else 'state'}>")


def invoke(lines: list, state, arguments: dict, depth: int) -> None:
    """The ``<invoke>`` naming a leaf's class, with one ``<param>`` per bound argument."""
    pad = "  " * depth
    head = f"<invoke type=\"smdl:python\" smdl:class={attr(state.module + ':' + state.class_name)}"
    lines.append(f"{pad}{head}>" if arguments else f"{pad}{head}/>")
    for key, value in arguments.items():
        lines.append(f"{pad}  <param name={attr(xml_id(key))} expr={attr(ecmascript(value))}/>")
    if arguments:
        lines.append(f"{pad}</invoke>")


def concurrence_body(lines: list, owner, state, prefix: str, ident: str, depth: int) -> None:
    """The regions of a concurrence, then its outcome map as transitions in document order."""
    pad, concurrence = "  " * depth, state.concurrence
    regions = [qualify(ident, name) for name in concurrence.branches]
    for name, branch in concurrence.branches.items():
        region = qualify(ident, name)
        if branch.kind == MACHINE:
            inner = branch.machine
            lines.append(f"{pad}<state id={attr(region)} initial={attr(qualify(region, inner.initial_state))}>")
            machine_body(lines, inner, region, depth + 1)
        elif branch.kind == CONCURRENCE:
            raise ExportError(f"a concurrence as a branch (`{name}` of `{state.name}`) cannot be exported to SCXML yet")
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
        lines.append(f"{pad}<transition {trigger}cond={attr(cond)} target={attr(qualify(prefix, state.transitions[outcome]))}/>")
    default = state.transitions[concurrence.default_outcome]
    lines.append(f"{pad}<transition event={attr('done.state.' + ident)} target={attr(qualify(prefix, default))}/>")


def leaf_region(lines: list, owner, concurrence, name: str, branch, region: str, depth: int) -> None:
    """A leaf branch: one running state and a final per outcome the map names for it.

    Outcomes are events seen by every region, so a catch-all for the outcomes the map does
    not name would take other branches' events; such an outcome has no final here.
    """
    pad, run = "  " * depth, f"{region}.{RUN}"
    named = list(dict.fromkeys(o for entry in concurrence.outcome_map.values() for o in entry.get(name, ())))
    arguments = dict(owner.arguments)
    arguments.update(branch.arguments)
    lines.append(f"{pad}<state id={attr(region)} initial={attr(run)}>")
    lines.append(f"{pad}  <state id={attr(run)}>")
    invoke(lines, branch, arguments, depth + 2)
    for outcome in named:
        lines.append(f"{pad}    <transition event={attr(event(outcome))} target={attr(qualify(region, outcome))}/>")
    lines.append(f"{pad}  </state>")
    for outcome in named:
        lines.append(f"{pad}  <final id={attr(qualify(region, outcome))}/>")
