"""Rename a state, an outcome or a parameter across the files of a composed spec (no pygls).

The names come from :mod:`smdl.lsp.navigate`: every occurrence of the symbol under the
cursor is one edit, in whichever file it is written:

- a state: its table headers (``[state_descriptions.NAME]`` and every table below it), its
  ``states`` entry, every transition that targets it (in bodies that extend its machine too);
- an outcome: its ``outcomes`` entry, every target and ``success_outcomes`` entry naming it,
  and the transition keys of the states that use its machine, in their own files;
- a parameter: its ``[parameters]`` key, every ``{ param = "NAME" }``, and the argument
  keys of the states that use its machine.

A rename is refused (:class:`Refused`, with a message) when the new name is not a legal
name (the schema's: a non-empty string; no line break or control character, and no ``/``
in a composed spec, SM128) or is taken: another state or outcome of the same machine (its
extends chain and the bodies that extend it), another parameter, or a key of a table the
rename writes into. A key is written bare when the new name may be bare, else as a basic
string; a string value keeps its quotes (the new name escaped for them).
"""

from __future__ import annotations

import re

from smdl.lsp import navigate
from smdl.lsp.navigate import DECLARATION, KEY, OUTCOME, PARAMETER, STATE

_BARE = re.compile(r"[A-Za-z0-9_-]+\Z")
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_WHAT = {STATE: "state", OUTCOME: "outcome", PARAMETER: "parameter"}


class Refused(Exception):
    """A rename that cannot be done; ``str()`` says why."""


def prepare(workspace, path: str, line: int, column: int):
    """``(span, name)`` of the renameable name under the cursor (the span inside its quotes), or None."""
    here = workspace.at(path, line, column)
    if here is None or here.symbol[0] not in _WHAT:
        return None
    start, end = _inner(here.file.text, here.start, here.end)
    return here.file.span(start, end), here.name


def rename(workspace, path: str, line: int, column: int, new_name: str) -> dict:
    """``{path: [(span, new_text)]}``: the edits that rename the name under the cursor to ``new_name``."""
    here = workspace.at(path, line, column)
    if here is None or here.symbol[0] not in _WHAT:
        raise Refused("Nothing to rename here: put the cursor on a state, an outcome or a parameter")
    kind, owner, old = here.symbol
    if new_name == old:
        return {}
    uses = workspace.uses(here.symbol)
    _check_legal(workspace, kind, new_name, uses)
    _check_free(workspace, here.symbol, new_name, uses)
    edits: dict = {}
    seen: set = set()
    for occurrence in uses:
        place = (occurrence.file.real, occurrence.start)
        if place in seen:
            continue
        seen.add(place)
        start, end, text = replacement(occurrence.file.text, occurrence.start, occurrence.end, new_name, occurrence.is_key)
        edits.setdefault(occurrence.file.path, []).append((occurrence.file.span(start, end), text))
    return edits


def _check_legal(workspace, kind, new_name: str, uses) -> None:
    what = _WHAT[kind]
    if not new_name:
        raise Refused(f"`` is not a legal {what} name: a name is a non-empty string")
    if _CONTROL.search(new_name):
        raise Refused(f"{new_name!r} is not a legal {what} name: a name has no line break or control character")
    if "/" in new_name and kind != PARAMETER:
        from smdl.compose import uses_composition

        if any(uses_composition(o.file.document) or o.role == KEY for o in uses):
            raise Refused(f"`{new_name}` is not a legal {what} name in a composed spec: "
                          "`/` separates the names of nested states (SM128)")


def _check_free(workspace, symbol, new_name: str, uses) -> None:
    kind, owner, _old = symbol
    what = _WHAT[kind]
    body = workspace.body(owner)
    if body is not None:
        kinds = (PARAMETER,) if kind == PARAMETER else (STATE, OUTCOME)
        for member in workspace.family(body):
            for other in kinds:
                if new_name in navigate.declared(member.raw, other):
                    where = "" if member is body else f" (in `{member.label}`)"
                    raise Refused(f"`{new_name}` is already {_article(other)} {_WHAT[other]} of this machine{where}: "
                                  f"choose another {what} name")
    for occurrence in uses:
        if occurrence.is_key and occurrence.role != DECLARATION and new_name in occurrence.siblings:
            table = "transitions" if kind == OUTCOME else "arguments"
            raise Refused(f"State `{occurrence.state}` in `{occurrence.file.path}` already has `{new_name}` in its "
                          f"{table}: choose another {what} name")


def _article(what: str) -> str:
    return "an" if what[0] in "aeiou" else "a"


def _inner(text: str, start: int, end: int):
    """The offsets of a token's name: inside the quotes of a one-line string."""
    token = text[start:end]
    if len(token) >= 2 and token[0] in "\"'" and token[-1] == token[0] and not token.startswith(token[0] * 3):
        return start + 1, end - 1
    return start, end


def _escape(name: str) -> str:
    return name.replace("\\", "\\\\").replace('"', '\\"')


def replacement(text: str, start: int, end: int, new_name: str, is_key: bool):
    """``(start, end, new_text)`` writing ``new_name`` over the token at ``start:end``."""
    token = text[start:end]
    if is_key and _BARE.match(new_name):
        return start, end, new_name
    if token.startswith('"') and not token.startswith('"""'):
        return start + 1, end - 1, _escape(new_name)
    if token.startswith("'") and not token.startswith("'''") and "'" not in new_name:
        return start + 1, end - 1, new_name
    return start, end, f'"{_escape(new_name)}"'
