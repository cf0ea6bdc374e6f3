"""Put a body's findings into the file where they belong, at the key at fault.

A finding about what the body wrote goes to the body's own key path in its file. A
finding about a part it inherited points at its `extends` value (an SM117 at the
`remove` that left the transition dangling) and names where the parent wrote the part
as a related location; a finding the parent has itself is not repeated for the child.
"""

from __future__ import annotations

from smdl.rules.diagnostics import HEADER, KEY, TABLE, VALUE


def place(body, found, run) -> None:
    resolution = body.resolution
    parent = body.extends.target if body.extends is not None else None
    out = body.file.diagnostics
    for diagnostic in found:
        if diagnostic.anchor == HEADER and body.prefix:  # a nested body's own table header, or the nearest
            diagnostic = diagnostic._replace(anchor=TABLE)
        key = tuple(diagnostic.key)
        body.own_findings.add((diagnostic.code, key))
        value = _name_at(resolution.document, key)
        own = key if parent is None else own_key(body, key, value)
        if own is not None:
            if diagnostic.code == "SM117":
                diagnostic = _with_remove(diagnostic, body)
            out.append(diagnostic._replace(key=body.prefix + own))
            continue
        if _inherited_finding(parent, diagnostic.code, key):
            continue
        origin = _origin(parent, key, value)
        origin_key = own_key(origin, key, value) or key
        line, column, _, _ = origin.file.locator.span(origin.prefix + origin_key, diagnostic.anchor)
        related = ((origin.file.path, line, column, f"inherited from `{origin.label}`"),)
        new_key, anchor = body.prefix + ("extends",), VALUE
        if diagnostic.code == "SM117":
            target = diagnostic.subject[-1] if diagnostic.subject else ""
            remove = resolution.removed.get(target)
            if remove is not None:
                new_key, anchor = body.prefix + tuple(remove), KEY
        # moved to where the body inherits it: the fix's spans are in another file
        out.append(diagnostic._replace(key=new_key, anchor=anchor, related=diagnostic.related + related, fix=()))


def _name_at(document, key):
    """The entry of a names list (`states[2]`) a key points at, or None."""
    if len(key) > 1 and key[0] in ("states", "outcomes", "success_outcomes") and isinstance(key[1], int):
        values = document.get(key[0])
        if isinstance(values, list) and key[1] < len(values):
            return values[key[1]]
    return None


def own_key(body, key, value=None):
    """``key`` as the body itself wrote it (a names entry re-indexed in its own list), or None."""
    if body.extends is None or body.resolution is None:
        return key
    if value is not None:
        own = body.raw.get(key[0])
        if isinstance(own, list) and value in own:
            return (key[0], own.index(value)) + key[2:]
        return None
    written = body.resolution.from_child
    if key in written or (len(key) > 2 and (_exists(body.raw, key) or _exists(body.raw, key[:-1]))):
        return key  # the body wrote this value itself (deep inside a state it writes or replaces)
    if len(key) > 2 and key[:-1] in written and not _exists(body.resolution.document, key):
        return key  # a key missing from a table the body wrote (SM003)
    return key if len(key) == 1 and key[0] in ("states", "outcomes") and key in body.resolution.from_child else None


def _exists(document, key) -> bool:
    value = document
    for part in key:
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and isinstance(part, int) and 0 <= part < len(value):
            value = value[part]
        else:
            return False
    return True


def _with_remove(diagnostic, body):
    target = diagnostic.subject[-1] if diagnostic.subject else ""
    remove = body.resolution.removed.get(target)
    if remove is None:
        return diagnostic
    line, column, _, _ = body.file.locator.span(body.prefix + tuple(remove), KEY)
    return diagnostic._replace(related=diagnostic.related + ((body.file.path, line, column, f"`{target}` is removed here"),))


def _inherited_finding(parent, code, key) -> bool:
    body = parent
    while body is not None:
        if (code, tuple(key)) in body.own_findings:
            return True
        body = body.extends.target if body.extends is not None else None
    return False


def _origin(parent, key, value):
    """The body in the `extends` chain that wrote ``key``."""
    body = parent
    while body.extends is not None and body.resolution is not None and own_key(body, key, value) is None:
        if body.extends.target is None:
            break
        body = body.extends.target
    return body
