"""The SCXML of the states of a machine tree (composition design, section 10); a flat machine is a tree of leaves.

A ``machine`` state is a compound ``<state>`` holding its machine's states, with ids
qualified by path (escaped names joined by ``.``, so ids stay unique and one-to-one: an
escaped name never holds a dot, and a name ``smdl`` is escaped too, so that the ``smdl.``
ids the export adds cannot meet a path); each sub-outcome is a ``<final>`` whose
``<donedata>`` is the outcome name, and the parent's transitions are guarded
``done.state.ID`` transitions. A ``concurrence`` is a ``<parallel>``
(:mod:`smdl.generate.export.scxml_parallel`).

Inside a concurrence several leaves run at once and every region sees every event, so a
leaf there names its ``<invoke id="ID.smdl.invoke">`` and takes an ``outcome.NAME`` event
only when ``_event.invokeid`` is that id: the event an invoked service sends carries the
id of its invocation (SCXML 6.4). Outside concurrences one leaf runs at a time and its
transitions stay unguarded, as in a flat export.
"""

from __future__ import annotations

from smdl.generate.export.scxml import PREEMPT_EVENT, PREEMPTED, attr, ecmascript, event, xml_id
from smdl.language.model import CONCURRENCE, MACHINE

INVOKE = "smdl.invoke"  # suffix of the id of a concurrent leaf's invocation (two segments: no path can make it)


class ExportError(ValueError):
    """A machine this exporter cannot write (said to the user in one line)."""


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
    from smdl.generate.export.scxml_parallel import concurrence_body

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
