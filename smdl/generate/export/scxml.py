"""``smdl export scxml``: a W3C SCXML document of a machine (composition design, section 10).

Each described state is a ``<state>`` whose ``<invoke type="smdl:python">`` names the
class to run and carries one ``<param>`` per bound constructor argument (global
arguments overlaid by the state's, as the runtime builds them); the outcome a state
returns is the event ``outcome.<name>``, and each transition is a ``<transition>`` on
that event. Machine outcomes are top-level ``<final>`` states, and the run-level
preemption of smdl is the external event ``smdl.preempt`` leading to
``<final id="smdl.PREEMPTED">``. The root machine's ``[parameters]`` are the
``<datamodel>`` (:mod:`smdl.generate.export.scxml_data`); the states of every machine, flat or
composed, are written by :mod:`smdl.generate.export.scxml_tree`.

Names and values are written by :mod:`smdl.generate.export.scxml_text`.
"""

from __future__ import annotations

from smdl.generate.export.scxml_text import PREEMPTED, SCXML_NS, SMDL_NS, attr, comment, xml_id
from smdl.generate.export.scxml_tree import machine_body, segment


def to_scxml(spec, source_name: str = "") -> str:
    """The SCXML text of a valid :class:`smdl.language.model.MachineSpec` (deterministic)."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    if source_name:
        lines.append(f"<!-- {comment(source_name)}: exported by `smdl export scxml`; outcomes are events `outcome.NAME` -->")
    # A tree's ids join escaped names with `.`, so a name `smdl` is escaped lest a path meet
    # the export's own `smdl.` ids; in one machine of leaves no id is joined, and `smdl` stays.
    ident = segment if spec.is_composite else xml_id
    success = " ".join(ident(o) for o in spec.default_success_outcomes())
    lines.append(
        f'<scxml xmlns="{SCXML_NS}" xmlns:smdl="{SMDL_NS}" version="1.0" name={attr(xml_id(spec.sm_id))} '
        f'initial={attr(ident(spec.initial_state))} datamodel="ecmascript" smdl:success_outcomes={attr(success)}>'
    )
    if spec.parameters:
        from smdl.generate.export.scxml_data import datamodel

        datamodel(lines, spec, ident)
    machine_body(lines, spec, "", 1, top=ident)
    lines.append(f'  <final id="{PREEMPTED}"/>')
    lines.append("</scxml>")
    return "\n".join(lines) + "\n"
