"""What the language server answers, as plain data: no pygls here, so it is tested in-process.

Every position in and out of this module is in smdl's own units: lines 1-based and columns
counted in code points (0-based here, as LSP counts); :mod:`smdl.lsp.server` converts them to
and from the client's units (:mod:`smdl.lsp.positions`).

- :func:`findings` validates a buffer through :class:`smdl.validate.Session` (the one pipeline
  ``smdl validate`` runs) and groups the findings by the file they land in.
- :func:`symbols` lists the states (leaf, machine, concurrence), named machines and parameters.
- completion is :mod:`smdl.lsp.complete`, on the helpers of this module (where the cursor is).
- :func:`definition` goes from a transition target or a ``states`` entry to the state's table.
- :func:`rule_text` is what ``smdl rules CODE`` prints, for a hover on a finding.
"""

from __future__ import annotations

import re

from smdl.rules.diagnostics import KEY, TABLE, VALUE

LEAF = "leaf"
MACHINE = "machine"
CONCURRENCE = "concurrence"


class Published:
    """The findings of one validated buffer: ``files`` maps a path to ``(text, diagnostics)``;
    ``document`` is the parsed document (None: the text did not parse, or is not a spec)."""

    __slots__ = ("files", "document", "is_spec", "dialect", "inputs")

    def __init__(self, files, document=None, is_spec=True, dialect=None, inputs=()):
        self.files = files
        self.document = document
        self.is_spec = is_spec
        self.dialect = dialect
        self.inputs = list(inputs)  # every file the machine was read from, the buffer's own first


def findings(path: str, text: str, buffers=None) -> Published:
    """Validate the buffer ``text`` of the file ``path`` as ``smdl validate --specs-only`` would.

    A file that is not a spec gives no findings (``is_spec`` False). The source roots are
    those of ``[tool.smdl] source`` above ``path``; a bad root leaves the source checks out.
    ``buffers`` maps other files to the text an editor holds of them: a reference to one of
    them reads that text instead of the file on disk.
    """
    from smdl.validate import Session, Source
    from smdl.validate.config import ConfigError, source_roots

    try:
        roots = source_roots((), [path])
    except ConfigError:
        roots = []
    session = Session(roots)
    for other, other_text in (buffers or {}).items():
        if other != path:
            session.compose.run.files.remember(other, other_text)
    checked = session.validate(Source(path, text=text), only_specs=True)
    if checked is None:
        return Published({}, is_spec=False)
    files: dict = {}
    for result in checked.results:
        where = path if result is checked.result else result.path
        known = files.setdefault(where, (result.text, []))
        known[1].extend(result.diagnostics)
    return Published(files, checked.result.document, True, checked.result.dialect, checked.inputs)


def rule_text(code: str) -> str | None:
    """The explanation of ``code`` as Markdown (what ``smdl rules CODE`` prints), or None."""
    from smdl.rules import RULES, explanation_sections, load_catalogue

    load_catalogue()
    rule = RULES.get(code)
    if rule is None:
        return None
    parts = explanation_sections(rule)
    out = [f"**{rule.code}** `{rule.name}` ({rule.severity}): {rule.summary}"]
    if parts["text"]:
        out.append(parts["text"])
    for title in ("bad", "good"):
        if parts[title]:
            out.append(f"{title.capitalize()}:\n\n```toml\n{parts[title]}\n```")
    return "\n\n".join(out)


# --- the machines of a document ---------------------------------------------------------


def kind_of(state) -> str:
    """A state's body: ``machine``, ``concurrence``, else ``leaf`` (a class)."""
    if isinstance(state, dict):
        if "machine" in state:
            return MACHINE
        if "concurrence" in state:
            return CONCURRENCE
    return LEAF


def machine_at(document, prefix):
    """The machine table at the key path ``prefix`` of ``document`` (``()`` is the root), or None."""
    node = document
    for part in prefix:
        if not isinstance(node, dict):
            return None
        node = node.get(part)
    return node if isinstance(node, dict) else None


class Symbol:
    """One entry of the outline: ``key`` is its key path, ``kind`` one of leaf, machine,
    concurrence, ``named-machine``, ``parameter``; ``span`` its (line, column, end_line,
    end_column), 1-based as smdl counts."""

    __slots__ = ("name", "kind", "detail", "key", "span", "children")

    def __init__(self, name, kind, detail, key, span, children=()):
        self.name = name
        self.kind = kind
        self.detail = detail
        self.key = key
        self.span = span
        self.children = list(children)

    def __repr__(self) -> str:
        return f"Symbol({self.name!r}, {self.kind!r}, {self.children!r})"


def symbols(path: str, text: str, document, dialect=None) -> list:
    """The outline of a spec: its parameters and states, then each named machine with its own."""
    if not isinstance(document, dict):
        return []
    from smdl.language.dialects import choose

    locator = choose(path, dialect).locator(text, document)
    out = _machine_symbols(document, (), locator)
    machines = document.get("machines")
    if isinstance(machines, dict):
        for name, machine in machines.items():
            if isinstance(machine, dict):
                key = ("machines", name)
                children = _machine_symbols(machine, key, locator)
                out.append(Symbol(name, "named-machine", "machine", key, locator.span(key, TABLE), children))
    return out


def _machine_symbols(machine: dict, prefix: tuple, locator) -> list:
    out = []
    parameters = machine.get("parameters")
    if isinstance(parameters, dict):
        for name, value in parameters.items():
            key = (*prefix, "parameters", name)
            out.append(Symbol(name, "parameter", f"parameter = {value!r}", key, locator.span(key, KEY)))
    states = machine.get("state_descriptions")
    if isinstance(states, dict):
        for name, state in states.items():
            key = (*prefix, "state_descriptions", name)
            kind = kind_of(state)
            children = []
            detail = f"{kind} state"
            if kind == LEAF and isinstance(state, dict):
                module, cls = state.get("state_module_name"), state.get("state_class_name")
                if isinstance(module, str) and isinstance(cls, str):
                    detail = f"{module}.{cls}"
            elif kind == MACHINE and isinstance(state.get("machine"), dict):
                children = _machine_symbols(state["machine"], (*key, "machine"), locator)
            elif kind == MACHINE and isinstance(state.get("machine"), str):
                detail = f"machine {state['machine']}"
            out.append(Symbol(name, kind, detail, key, locator.span(key, TABLE), children))
    return out


# --- where the cursor is ----------------------------------------------------------------

_HEADER = re.compile(r"^[ \t]*\[(?!\[)([^\[\]#]*)\][ \t]*(?:#.*)?$")
_KEY_PART = re.compile(r'"((?:[^"\\]|\\.)*)"|\'([^\']*)\'|([A-Za-z0-9_-]+)')
# `transitions = { done = "PI` (an inline table, possibly half typed), at any depth in the line.
_INLINE_VALUE = re.compile(r'transitions[ \t]*=[ \t]*\{[^{}]*=[ \t]*("?)([^"=,{}\s]*)\Z')
# `done = "PI` in a `[... .transitions]` table.
_TABLE_VALUE = re.compile(r'^[ \t]*(?:"[^"]*"|\'[^\']*\'|[A-Za-z0-9_-]+)[ \t]*=[ \t]*("?)([^"=,{}\s]*)\Z')
_STATES_ENTRY = re.compile(r'(?:^|[{,\s])states[ \t]*=[ \t]*\[[^\]]*"([^"]*)\Z')


def header_path(lines, line_index: int):
    """The key path of the table that line ``line_index`` (0-based) is in; ``()`` at the top."""
    for index in range(line_index, -1, -1):
        match = _HEADER.match(lines[index])
        if match:
            return key_parts(match.group(1))
    return ()


def key_parts(dotted: str) -> tuple:
    """``state_descriptions."A B".transitions`` as a tuple of keys."""
    return tuple(m.group(1) if m.group(1) is not None else m.group(2) if m.group(2) is not None else m.group(3)
                 for m in _KEY_PART.finditer(dotted))


def machine_prefix(path: tuple) -> tuple:
    """The key path of the machine that a table at ``path`` belongs to."""
    for index in range(len(path) - 1, -1, -1):
        if path[index] == "state_descriptions":
            return path[:index]
    return ()


# --- definition -------------------------------------------------------------------------


def word_at(line_text: str, column: int):
    """The quoted string around ``column``: ``(text, start, end)`` (the quotes left out), or None."""
    for match in re.finditer(r'"((?:[^"\\\n]|\\.)*)"', line_text):
        if match.start() <= column <= match.end():
            return match.group(1), match.start(1), match.end(1)
    return None


def definition(path: str, text: str, document, line: int, column: int, dialect=None):
    """The span of the state table (or ``outcomes`` entry) that the transition target or
    ``states`` entry at ``line`` / ``column`` (0-based) names, or None."""
    if not isinstance(document, dict):
        return None
    lines = text.split("\n")
    if line >= len(lines):
        return None
    found = word_at(lines[line], column)
    if found is None:
        return None
    name, start, _end = found
    before = lines[line][: start]
    path_here = header_path(lines, line)
    prefix = None
    if _STATES_ENTRY.search(before + name):
        prefix = path_here  # `states = [...]` is written in its machine's own table
    elif _INLINE_VALUE.search(before + name):
        prefix = machine_prefix(path_here)
    elif path_here and path_here[-1] == "transitions" and _TABLE_VALUE.match(before + name):
        prefix = machine_prefix(path_here[:-1])
    if prefix is None:
        return None
    machine = machine_at(document, prefix)
    if machine is None:
        return None
    from smdl.language.dialects import choose

    locator = choose(path, dialect).locator(text, document)
    described = machine.get("state_descriptions")
    if isinstance(described, dict) and name in described:
        return locator.span((*prefix, "state_descriptions", name), TABLE)
    outcomes = machine.get("outcomes")
    if isinstance(outcomes, list) and name in outcomes:
        return locator.span((*prefix, "outcomes", outcomes.index(name)), VALUE)
    return None
