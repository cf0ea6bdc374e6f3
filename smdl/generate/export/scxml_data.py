"""The root machine's ``[parameters]`` as the SCXML datamodel (composition design, section 10).

Each parameter is ``<data id="NAME" expr="VALUE"/>`` with its value as an ECMAScript
literal (:func:`smdl.generate.export.scxml_text.ecmascript`). A data id is a variable of the ECMAScript
datamodel, so it is escaped like a state id with ``-`` escaped too (``_x002D_``), which
keeps it an ECMAScript name and the escaping one-to-one. XML ids are one namespace, so a
parameter whose id is also a root state's or outcome's is refused rather than renamed.
Parameters of nested machines are bound before export and appear only as ``<param>``
values of the invokes they reach.
"""

from __future__ import annotations

from smdl.generate.export.scxml_text import ExportError, attr, ecmascript, xml_id


def data_id(name: str) -> str:
    """The datamodel variable of a parameter: an XML id that is also an ECMAScript name."""
    return xml_id(name).replace("-", "_x002D_")


def datamodel(lines: list, spec, ident) -> None:
    """``<datamodel>`` with one ``<data>`` per root parameter; ``ident`` writes the root's state ids."""
    taken = {ident(name): name for name in (*spec.descriptions, *spec.outcomes)}
    lines.append("  <datamodel>")
    for name, value in spec.parameters.items():
        variable = data_id(name)
        if variable in taken:
            raise ExportError(f"parameter `{name}` and state or outcome `{taken[variable]}` would share the SCXML id "
                              f"`{variable}`; rename one of them")
        lines.append(f"    <data id={attr(variable)} expr={attr(ecmascript(value))}/>")
    lines.append("  </datamodel>")
