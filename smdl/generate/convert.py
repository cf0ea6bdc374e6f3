"""``smdl convert``: a legacy YAML spec written out as the seed TOML dialect.

The converted file says exactly what the YAML file said, in TOML: the first
description gets ``initial_state = true``, wrapper lists become tables, values are
written exactly (a null, which TOML cannot hold, and an integer beyond 64 bits, which
TOML 1.0 readers must reject, stop the conversion and name the argument), the header comments are carried over, and the output is deterministic.
Findings about the machine (an undefined target, an unreachable outcome) are carried
over too: the TOML file validates with the same codes. What TOML cannot say (a state
described twice, a `remove` without its parent) stops the conversion instead.
"""

from __future__ import annotations

import datetime
import math
import re

from smdl.rules.diagnostics import format_key, name, quote

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_STATE_ORDER = ("state_module_name", "state_class_name", "initial_state")
_TOP_ORDER = ("sm_id", "states", "outcomes", "success_outcomes")


class ConversionError(Exception):
    """The spec cannot be written as TOML; the message says why and where."""


def key_text(key: str) -> str:
    return key if _BARE.fullmatch(key) else quote(key)


def toml_value(value, where: str) -> str:
    """TOML text of ``value``; ``where`` names it when it cannot be written (null)."""
    if value is None:
        raise ConversionError(f"{where} is null, which TOML cannot hold; give it a value (or remove it) before converting")
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        if not -(2**63) <= value < 2**63:
            digits = str(value) if abs(value) < 10**40 else f"an integer of {len(str(abs(value)))} digits"
            raise ConversionError(
                f"{where} is {digits}, beyond the 64-bit integers of TOML 1.0 (a TOML reader must reject it); "
                "write it as a string (or a float) before converting"
            )
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return quote(value)
    if isinstance(value, datetime.datetime):
        return value.isoformat()
    if isinstance(value, datetime.date):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(item, f"{where}[{i}]") for i, item in enumerate(value)) + "]"
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = (f"{key_text(k)} = {toml_value(v, f'{where}.{key_text(k)}')}" for k, v in value.items())
        return "{ " + ", ".join(items) + " }"
    raise ConversionError(f"{where} has a value of type {type(value).__name__}, which TOML cannot hold")


def header_comments(text: str) -> list:
    """The comment lines at the top of a YAML file (before its first key)."""
    lines = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("#"):
            lines.append(stripped)
        elif stripped in ("", "---"):
            if lines:
                lines.append("")
        else:
            break
    while lines and not lines[-1]:
        lines.pop()
    return lines


def to_toml(document: dict, comments=()) -> str:
    """The seed TOML text of a neutral document (as the YAML dialect or a resolution gives it)."""
    out = [*comments]
    if out:
        out.append("")
    for key in _TOP_ORDER:
        if key in document:
            out.append(f"{key} = {toml_value(document[key], f'`{key}`')}")
    for key, value in document.items():
        if key not in _TOP_ORDER and key not in ("arguments", "state_descriptions"):
            out.append(f"{key_text(key)} = {toml_value(value, f'`{key}`')}")
    arguments = document.get("arguments")
    if isinstance(arguments, dict):
        out += ["", "[arguments]"]
        out += [f"{key_text(k)} = {toml_value(v, f'global argument {name(k)}')}" for k, v in arguments.items()]
    descriptions = document.get("state_descriptions")
    if isinstance(descriptions, dict):
        if not descriptions:
            out += ["", "[state_descriptions]"]
        for state, body in descriptions.items():
            out += _state(state, body)
    return "\n".join(out) + "\n"


def _state(state: str, body: dict) -> list:
    path = ("state_descriptions", state)
    out = ["", f"[{format_key(path)}]"]
    keys = [k for k in _STATE_ORDER if k in body] + [k for k in body if k not in _STATE_ORDER and k not in ("transitions", "arguments")]
    for key in keys:
        out.append(f"{key_text(key)} = {toml_value(body[key], f'`{key}` of state {name(state)}')}")
    for table in ("transitions", "arguments"):
        if table not in body:
            continue
        value = body[table]
        if not isinstance(value, dict):
            out.append(f"{table} = {toml_value(value, f'`{table}` of state {name(state)}')}")
            continue
        out += ["", f"[{format_key(path + (table,))}]"]
        what = "transition" if table == "transitions" else "argument"
        for key, item in value.items():
            out.append(f"{key_text(key)} = {toml_value(item, f'{what} {name(key)} of state {name(state)}')}")
    return out


def convert_file(path: str, parent: str | None = None):
    """``(toml text, notes)`` for the YAML spec at ``path``; :class:`ConversionError` when it cannot be written.

    ``notes`` are things the user should know (global arguments the old loader ignored).
    """
    from smdl.language import inherit
    from smdl.validate.parent import load_source

    source, ended = load_source(path)
    if ended is not None:
        raise ConversionError(_first_problem(path, ended.diagnostics, "cannot be read"))
    if source.dialect.name != "yaml":
        raise ConversionError(f"{path} is not a YAML spec (`smdl convert` reads `*.yaml` / `*.yml` files)")
    if not source.dialect.is_spec(source.document):
        keys = "`sm_id`, `states`, `outcomes` or `state_descriptions`"
        raise ConversionError(f"{path} is not a spec: it has none of the top-level keys {keys}; nothing to convert")
    blocking = [d for d in source.diagnostics if d.severity == "error"]
    if blocking:
        located = _locate(blocking, source)
        raise ConversionError(_first_problem(path, located, "has a problem TOML cannot express; fix it first"))
    notes = []
    if parent is None:
        resolution = inherit.standalone(source.document)
        if resolution.diagnostics:
            raise ConversionError(
                f"{path} removes states (`remove: true`) but has no parent; give it with `--parent FILE` to write the resolved machine"
            )
        document = resolution.document
        if source.document.get("arguments"):
            notes.append(
                "top-level `arguments` become `[arguments]`: smdl applies them to every state (a state's own value wins); "
                "the old loader never applied them in a file without a parent"
            )
    else:
        document = _resolved(source, parent)
    comments = header_comments(source.text)
    if parent is not None:
        import os

        comments = [*comments, f"# The machine resolved over the parent spec {os.path.basename(parent)} (`smdl convert --parent`)"]
    return to_toml(document, comments), notes


def _resolved(source, parent: str) -> dict:
    from smdl.language import inherit
    from smdl.validate.parent import load_source

    base, ended = load_source(parent)
    if ended is not None and ended.io_error:
        raise ConversionError(f"parent {parent} cannot be read; run `smdl validate {parent}`")
    if ended is not None or base is None:
        first = ended.diagnostics[0] if ended is not None and ended.diagnostics else None
        where = f" ({first.code} at line {first.line}: {first.message})" if first is not None else ""
        raise ConversionError(f"parent {parent} is not a readable spec{where}; run `smdl validate {parent}`")
    if any(d.severity == "error" for d in base.diagnostics):
        raise ConversionError(f"parent {parent} has errors; run `smdl validate {parent}`")
    base_resolution = inherit.standalone(base.document)
    resolution = inherit.merge(base_resolution.document, source.document, inherit.FIRST)
    if resolution.diagnostics or base_resolution.diagnostics:
        located = _locate(resolution.diagnostics + base_resolution.diagnostics, source)
        raise ConversionError(_first_problem(source.path, located, "does not resolve over its parent"))
    return resolution.document


def _locate(diagnostics, source):
    from smdl.validate.parent import locate

    return locate(diagnostics, source.locator)


def _first_problem(path, diagnostics, what):
    if not diagnostics:
        return f"{path} {what}"
    first = diagnostics[0]
    more = f" (and {len(diagnostics) - 1} more; see `smdl validate {path}`)" if len(diagnostics) > 1 else ""
    return f"{path}:{first.line}:{first.column}: {first.code} {first.message}{more}"


def findings_note(text: str, written: str):
    """What ``smdl validate`` would say about the converted spec, in one line; None when it is clean.

    ``written`` names the file in the advice (``-`` for standard output).
    """
    from smdl.validate import Session, Source

    diagnostics = Session().validate(Source("converted.toml", text=text)).result.diagnostics
    if not diagnostics:
        return None
    errors = sum(1 for d in diagnostics if d.severity == "error")
    warnings = len(diagnostics) - errors
    counts = [f"{n} {word}{'' if n == 1 else 's'}" for n, word in ((errors, "error"), (warnings, "warning")) if n]
    codes = ", ".join(dict.fromkeys(d.code for d in diagnostics))
    what = "the converted spec" if written == "-" else written
    advice = "validate it" if written == "-" else f"see `smdl validate {written}`"
    return f"{what} has {' and '.join(counts)} ({codes}), carried over from the YAML file; {advice}"
