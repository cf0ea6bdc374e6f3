"""Code actions of ``smdl lsp``: the fixes findings carry, as quick fixes, and two skeletons.

The quick fixes are the :class:`smdl.rules.fixes.Fix` records ``smdl validate --fix`` applies
(one implementation): each is offered on the diagnostic it ends, preferred when it is safe.
Two more actions write what a person would type next: "add a skeleton description" for a
state listed without a table (SM104) and "add a transition" for an outcome the state's class
declares and no transition handles (SM204); both for TOML specs, whose tables they extend.
:func:`of` works on smdl's records and text only; :func:`answer` speaks the protocol.
"""

from __future__ import annotations

import re

from lsprotocol import types

from smdl.language.fixes import Lines, insert_after_header
from smdl.rules.diagnostics import STATE, format_key, quote
from smdl.rules.fixes import Edit, Insert

OPTIONS = types.CodeActionOptions(code_action_kinds=[types.CodeActionKind.QuickFix])
_BARE = re.compile(r"[A-Za-z0-9_-]+")
_UNHANDLED = re.compile(r"^Outcome `([^`\\]+)` of class ")


class Action:
    """One code action: a title, whether it is the preferred fix, and its edits (smdl's spans)."""

    __slots__ = ("title", "preferred", "edits")

    def __init__(self, title: str, preferred: bool, edits):
        self.title = title
        self.preferred = preferred
        self.edits = tuple(edits)


def of(diagnostic, text: str, locator=None, dialect: str = "toml") -> list:
    """The actions that act on ``diagnostic`` (a located finding of ``text``)."""
    found = []
    fix = diagnostic.fix
    if fix and fix.edits:
        title = f"Fix {diagnostic.code}: {fix.message}" + ("" if fix.safe else " (unsafe)")
        found.append(Action(title, fix.safe, fix.edits))
    if dialect != "toml":
        return found
    if diagnostic.code == "SM104" and diagnostic.subject[:1] == (STATE,):
        state = diagnostic.subject[1]
        found.append(Action(f"Add a skeleton description for `{state}`", False, [_skeleton(text, diagnostic.key, state)]))
    elif diagnostic.code == "SM204" and locator is not None:
        match = _UNHANDLED.match(diagnostic.message)
        outcome = match.group(1) if match else None
        edit = _transition(text, locator, diagnostic.key, outcome) if outcome is not None else None
        if edit is not None:
            found.append(Action(f"Add a transition for outcome `{outcome}`", False, [edit]))
    return found


def _skeleton(text: str, key, state: str) -> Edit:
    """A table for ``state`` at the end of the file, with the keys a leaf state needs."""
    table = format_key((*key[:-2], "state_descriptions", state))
    body = (
        f"\n[{table}]\n"
        'state_module_name = "package.module"\n'
        'state_class_name = "ClassName"\n'
        "transitions = {}\n"
    )
    lead = "" if text.endswith("\n") or not text else "\n"
    line, column = Lines(text).position(len(text))
    return Edit(len(text), len(text), lead + body, line, column, line, column)


def _transition(text: str, locator, key, outcome: str):
    """``outcome = "TARGET"`` in the state's transitions: in its inline table, under its
    ``[... .transitions]`` header, or as a new ``transitions`` line after the state's header."""
    target = quote(_target(text, key))
    entry = f"{outcome if _BARE.fullmatch(outcome) else quote(outcome)} = {target}"
    lines = Lines(text)
    where = (*key, "transitions")
    span = locator.span(where, "value")
    start, end = lines.offset(span[0], span[1]), lines.offset(span[2], span[3])
    token = text[start:end] if 0 <= start <= end else ""
    if token.startswith("{") and token.endswith("}") and "\n" not in token:
        inner = token[1:-1]
        if not inner.strip():
            line, column, end_line, end_column = span
            return Edit(start, end, f"{{ {entry} }}", line, column, end_line, end_column)
        at = start + 1 + len(inner.rstrip())
        line, column = lines.position(at)
        return Edit(at, at, f", {entry}", line, column, line, column)
    under = insert_after_header(where, Insert(entry), locator, text, lines)
    if under is not None:
        return under
    return insert_after_header(tuple(key), Insert(f"transitions = {{ {entry} }}"), locator, text, lines)


def _target(text: str, key) -> str:
    """Where the new transition leads until the user says otherwise: the machine's failure
    outcome when it has one (`FAILED`), else its first outcome, else the state itself."""
    found = re.search(r"^outcomes\s*=\s*\[([^\]]*)\]", text, re.M)
    names = re.findall(r'"([^"\\]*)"', found.group(1)) if found else []
    failing = [n for n in names if "fail" in n.lower()]
    if failing:
        return failing[0]
    if names:
        return names[0]
    return str(key[-1])


# --- the protocol ----------------------------------------------------------------------


def answer(ls, params: types.CodeActionParams) -> list:
    """The code actions for the findings of the document that touch ``params.range``."""
    from pygls.uris import to_fs_path

    from smdl.language.dialects import choose
    from smdl.lsp import features

    uri = params.text_document.uri
    text = ls.workspace.get_text_document(uri).source
    path = to_fs_path(uri) or uri
    found = features.findings(path, text)  # the text as it is now: edits must fit it
    if not found.is_spec:
        return []
    only = params.context.only if params.context is not None else None
    if only and not any(str(getattr(kind, "value", kind)).startswith("quickfix") for kind in only):
        return []
    mine = found.files.get(path, (text, []))[1]
    lines = text.split("\n")
    first = ls.cursor(text, params.range.start)
    last = ls.cursor(text, params.range.end)
    low, high = (first[0] + 1, first[1] + 1), (last[0] + 1, last[1] + 1)
    dialect = choose(path, found.dialect)
    locator = dialect.locator(text, found.document) if found.document is not None else None
    out = []
    for diagnostic in mine:
        if (diagnostic.line, diagnostic.column) > high or (diagnostic.end_line, diagnostic.end_column) < low:
            continue
        shown = ls.diagnostic(lines, diagnostic)
        for action in of(diagnostic, text, locator, dialect.name):
            edits = [types.TextEdit(range=ls.span_range(lines, (e.line, e.column, e.end_line, e.end_column)), new_text=e.new)
                     for e in action.edits]
            out.append(types.CodeAction(
                title=action.title,
                kind=types.CodeActionKind.QuickFix,
                diagnostics=[shown],
                is_preferred=True if action.preferred else None,
                edit=types.WorkspaceEdit(changes={uri: edits}),
            ))
    return out
