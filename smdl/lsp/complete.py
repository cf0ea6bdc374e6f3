"""Completion: what may be written at the cursor, as plain data (no pygls here).

Where the cursor is, is read from the text alone (:func:`context`), so completion works while
the buffer does not parse; what may go there comes from the last document of the file that
parsed, from the files it references and, for classes, from the ``[tool.smdl] source`` roots
(:mod:`smdl.source`, read with ``ast``). Columns are 0-based code points, as in
:mod:`smdl.lsp.features`.

The kinds of place (``Context.kind``):

- ``target``: a transition value (``done = "PI``): the machine's states, then its outcomes;
- ``outcome``: a transition key: the outcomes the state's class declares (its machine's, for a
  machine state) not yet mapped, else the keys the other states map;
- ``state``: an entry of ``states = [...]``: the described states not listed;
- ``machine``: ``machine = "...``: the spec files next to it by relative path, the ``#NAME``s of
  this file and, after ``file.toml#``, those of that file;
- ``param``: ``{ param = "...``: the parameters of the machine it is written in;
- ``argument``: an argument key: the constructor parameters of the state's class (a machine
  state's: its machine's parameters) not yet given;
- ``class``: ``state_class_name = "...``: the classes of the module the table names.

Every list is ranked for what is typed (:func:`ranked`, did-you-mean order).
"""

from __future__ import annotations

import os
import re

from smdl.lsp.features import _HEADER, _INLINE_VALUE, _TABLE_VALUE, header_path, key_parts, machine_at, machine_prefix

TARGET = "target"
OUTCOME = "outcome"
STATE = "state"
MACHINE = "machine"
PARAM = "param"
ARGUMENT = "argument"
CLASS = "class"

_BARE = re.compile(r"[A-Za-z0-9_-]+\Z")
_WORD = r'("?)([^"=,{}\[\]\s#]*)'
# a key being typed: at the start of a line of a table, or after `{` / `,` of an inline one
_TABLE_KEY = re.compile(r'^[ \t]*("?)([^"=,{}\[\]\s#]*)\Z')
_INLINE_KEY = re.compile(r'(transitions|arguments)[ \t]*=[ \t]*\{((?:[^{}]*,)?)[ \t]*' + _WORD + r'\Z')
_STATES = re.compile(r'(?:^|[{,\s])states[ \t]*=[ \t]*\[((?:[^\]]*,)?)\s*' + _WORD + r'\Z')
_MACHINE = re.compile(r'(?:^|[{,\s])machine[ \t]*=[ \t]*("?)([^"=,{}\s]*)\Z')
_PARAM = re.compile(r'\{[ \t]*param[ \t]*=[ \t]*' + _WORD + r'\Z')
_CLASS = re.compile(r'(?:^|[{,\s])state_class_name[ \t]*=[ \t]*' + _WORD + r'\Z')
_MODULE_KEY = re.compile(r'(?:^|[{,\s])state_module_name[ \t]*=[ \t]*"([^"]*)"')
_KEY_AT = re.compile(r'^[ \t]*("(?:[^"\\]|\\.)*"|\'[^\']*\'|[A-Za-z0-9_-]+)[ \t]*=')
_INLINE_KEYS = re.compile(r'(?:^|[{,])[ \t]*("(?:[^"\\]|\\.)*"|[A-Za-z0-9_-]+)[ \t]*=')
_STRING = re.compile(r'"((?:[^"\\\n]|\\.)*)"')
# YAML: `state: FI` in a transition of a legacy spec
_YAML_TARGET = re.compile(r'^[ \t]*(?:-[ \t]+)?state:[ \t]*(["\']?)([^"\'\s,\[\]{}#]*)\Z')

_LOOKBACK = 200  # lines read back for a list or an inline table begun on an earlier line
_FILES = 500  # spec files offered at most for a `machine` reference
_DEPTH = 3  # folders below the spec's own searched for them


class Context:
    """A place to complete: its ``kind``, the key path of its ``machine``, the ``state`` key
    path it is in (or None), the part of the name ``typed`` before the cursor, the column it
    ``start``s at, whether its opening quote is there (``quoted``) and, for a key, whether it
    is a key (``key``); ``given`` are names already written there in the text."""

    __slots__ = ("kind", "machine", "state", "typed", "start", "quoted", "key", "given", "module", "yaml")

    def __init__(self, kind, machine, typed, start, quoted, state=None, key=False, given=(), module=None, yaml=False):
        self.kind = kind
        self.machine = machine
        self.state = state
        self.typed = typed
        self.start = start
        self.quoted = quoted
        self.key = key
        self.given = frozenset(given)
        self.module = module
        self.yaml = yaml  # a legacy YAML spec: a name is written as a plain scalar

    def __repr__(self) -> str:
        return f"Context({self.kind!r}, {self.machine!r}, {self.typed!r}, state={self.state!r})"


class Item:
    """One candidate: ``label`` (the name), its ``kind`` (a Context kind, or ``state`` /
    ``outcome`` / ``file`` / ``machine`` for a target or a reference), a ``detail`` line and
    the ``text`` that replaces what is typed."""

    __slots__ = ("label", "kind", "detail", "text")

    def __init__(self, label, kind, detail, text):
        self.label = label
        self.kind = kind
        self.detail = detail
        self.text = text

    def __repr__(self) -> str:
        return f"Item({self.label!r}, {self.kind!r})"


def _table_start(lines, line: int) -> int:
    """The index of the line after the header of the table ``line`` is in (0 at the top)."""
    for index in range(line, -1, -1):
        if _HEADER.match(lines[index]):
            return index + 1
    return 0


def _before(lines, line: int, column: int, start: int) -> str:
    """The text of the table from its first line (at most :data:`_LOOKBACK` back) to the cursor."""
    first = max(start, line - _LOOKBACK)
    return "\n".join([*lines[first:line], lines[line][:column]])


def _state_of(path: tuple):
    """The key path of the state that a table at ``path`` belongs to (``...state_descriptions.X``), or None."""
    for index in range(len(path) - 2, -1, -1):
        if path[index] == "state_descriptions":
            return path[: index + 2]
    return None


def machine_of(path: tuple) -> tuple:
    """The key path of the machine a table at ``path`` is written in (a state's table: its
    machine; ``[machines.NAME...]``: that machine; else the root)."""
    if "state_descriptions" in path:
        return machine_prefix(path)
    if len(path) >= 2 and path[0] == "machines":
        return path[:2]
    return ()


def _keys(text: str, inline: bool) -> set:
    pattern = _INLINE_KEYS if inline else _KEY_AT
    out: set = set()
    rows = [text] if inline else text.split("\n")
    for row in rows:
        for match in pattern.finditer(row) if inline else [pattern.match(row)]:
            if match:
                out.update(key_parts(match.group(1)) or ())
    return out


def context(text: str, line: int, column: int, yaml: bool = False) -> Context | None:
    """The place at ``line`` / ``column`` (0-based, code points) to complete, or None."""
    lines = text.split("\n")
    if line >= len(lines):
        return None
    here = lines[line][:column]
    if yaml:
        match = _YAML_TARGET.match(here)
        if match is None:
            return None
        where = _make(TARGET, (), match, column)
        where.yaml = True
        return where
    path = header_path(lines, line)
    start = _table_start(lines, line)
    before = _before(lines, line, column, start)
    match = _INLINE_VALUE.search(here)
    if match:
        return _make(TARGET, machine_prefix(path), match, column)
    match = _INLINE_KEY.search(before)
    if match:
        kind = OUTCOME if match.group(1) == "transitions" else ARGUMENT
        state = path if _state_of(path) == path else None
        rest = lines[line][column:]
        rest = rest[rest.find(",") + 1:] if "," in rest.split("}")[0] else ""
        given = _keys(match.group(2), inline=True) | _keys("," + rest.split("}")[0], inline=True)
        return _make(kind, machine_prefix(path), match, column, group=3, state=state, key=True, given=given)
    if path and path[-1] in ("transitions", "arguments") and _state_of(path) == path[:-1]:
        table_lines = lines[start:line + 1]
        match = _TABLE_VALUE.match(here)
        if match and path[-1] == "transitions":
            return _make(TARGET, machine_prefix(path[:-1]), match, column)
        match = _TABLE_KEY.match(here)
        if match:
            kind = OUTCOME if path[-1] == "transitions" else ARGUMENT
            written: set = set()
            for row in [*table_lines[:-1], *lines[line + 1:]]:
                if _HEADER.match(row):
                    break
                found = _KEY_AT.match(row)
                if found:
                    written.update(key_parts(found.group(1)))
            return _make(kind, machine_prefix(path[:-1]), match, column, state=path[:-1], key=True, given=written)
    match = _PARAM.search(here)
    if match:
        return _make(PARAM, machine_of(path), match, column)
    match = _STATES.search(before)
    if match:
        given = {m.group(1) for m in _STRING.finditer(match.group(1))}
        after = "\n".join([lines[line][column:], *lines[line + 1:line + _LOOKBACK]]).split("]")[0]
        if match.group(2):  # the rest of the string being typed (its closing quote) is not a name
            after = after[after.find('"') + 1:] if '"' in after else ""
        given |= {m.group(1) for m in _STRING.finditer(after)}
        return _make(STATE, path, match, column, group=2, given=given)
    match = _MACHINE.search(here)
    if match:
        return _make(MACHINE, machine_of(path), match, column, state=_state_of(path))
    match = _CLASS.search(here)
    if match:
        table = "\n".join(lines[start:])
        table = table[: _next_header(table)]
        module = _MODULE_KEY.search(lines[line]) or _MODULE_KEY.search(table)
        return _make(CLASS, machine_of(path), match, column, state=_state_of(path) or path,
                     module=module.group(1) if module else None)
    return None


def _next_header(table: str) -> int:
    offset = 0
    for row in table.split("\n"):
        if _HEADER.match(row):
            return offset
        offset += len(row) + 1
    return len(table)


def _make(kind, machine, match, column, group=1, state=None, key=False, given=(), module=None):
    quoted, typed = match.group(group), match.group(group + 1)
    return Context(kind, machine, typed, column - len(typed), bool(quoted), state, key, given, module)


# --- what may go there ------------------------------------------------------------------


def complete(path: str, text: str, line: int, column: int, document, dialect=None, limit: int | None = None):
    """``(context, items, total)``: what may be written at ``line`` / ``column``, ranked, the first
    ``limit``; ``total`` counts every candidate. None when the cursor is at no such place or no
    document of the file ever parsed."""
    yaml = dialect is not None and getattr(dialect, "name", dialect) == "yaml"
    if dialect is None and path.endswith((".yaml", ".yml")):
        yaml = True
    where = context(text, line, column, yaml)
    if where is None or not isinstance(document, dict):
        return None
    candidates = _candidates(path, document, where)
    candidates = [c for c in candidates if c[0] not in where.given]
    chosen = ranked(candidates, where.typed, limit)
    items = [Item(name, kind, detail, _text(name, where)) for name, kind, detail in chosen]
    return where, items, len(candidates)


def _text(name: str, where: Context) -> str:
    if where.quoted:
        return name.replace("\\", "\\\\").replace('"', '\\"')
    if where.key and _BARE.match(name):
        return name
    if where.yaml and _YAML_NAME.match(name):
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


_YAML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]*\Z")


def _candidates(path: str, document: dict, where: Context) -> list:
    machine = machine_at(document, where.machine) or {}
    if where.kind == TARGET:
        return [(name, kind, kind) for name, kind in targets(document, where.machine)]
    if where.kind == STATE:
        described = machine.get("state_descriptions")  # those listed: left out from the text as it is now
        return [(n, STATE, _state_detail(s)) for n, s in (described.items() if isinstance(described, dict) else ())
                if isinstance(n, str)]
    if where.kind == PARAM:
        parameters = machine.get("parameters")
        return [(n, PARAM, f"parameter = {v!r}") for n, v in (parameters.items() if isinstance(parameters, dict) else ())]
    if where.kind == MACHINE:
        return machine_references(path, document, where.typed)
    state = machine_at(document, where.state) if where.state else None
    if where.kind == OUTCOME:
        return outcome_keys(path, document, where.machine, where.state, state)
    if where.kind == ARGUMENT:
        return argument_keys(path, document, state)
    if where.kind == CLASS:
        module = where.module or (state.get("state_module_name") if isinstance(state, dict) else None)
        return classes(path, module) if isinstance(module, str) else []
    return []


def _state_detail(state) -> str:
    from smdl.lsp.features import kind_of

    kind = kind_of(state)
    if kind == "leaf" and isinstance(state, dict):
        module, cls = state.get("state_module_name"), state.get("state_class_name")
        if isinstance(module, str) and isinstance(cls, str):
            return f"{module}.{cls}"
    return f"{kind} state"


def targets(document, machine) -> list:
    """What a transition of the machine at key path ``machine`` may name: its states (listed,
    then described), then its outcomes, each once, as ``(name, "state" | "outcome")``."""
    table = machine_at(document, machine) if isinstance(document, dict) else None
    if table is None:
        return []
    out: list = []
    seen: set = set()
    listed = table.get("states")
    described = table.get("state_descriptions")
    names = [*(listed if isinstance(listed, list) else ()), *(described if isinstance(described, dict) else ())]
    for name in names:
        if isinstance(name, str) and name not in seen:
            seen.add(name)
            out.append((name, "state"))
    outcomes = table.get("outcomes")
    for name in outcomes if isinstance(outcomes, list) else ():
        if isinstance(name, str) and name not in seen:
            seen.add(name)
            out.append((name, "outcome"))
    return out


def outcome_keys(path: str, document: dict, machine_key: tuple, state_key, state) -> list:
    """The outcomes a state may map: its class's (or machine's) when they can be known; else
    every key the other states of the document map, most used first. (What the state maps
    already is left out by the caller, from the text as it is now.)"""
    declared = None
    if isinstance(state, dict):
        if "machine" in state:
            used = used_machine(path, document, state["machine"])
            outcomes = used[1].get("outcomes") if used is not None else None
            declared = [o for o in outcomes if isinstance(o, str)] if isinstance(outcomes, list) else None
            where = "outcome of the machine"
        else:
            facts = class_facts(path, state.get("state_module_name"), state.get("state_class_name"))
            declared = sorted(facts.outcomes) if facts is not None and facts.outcomes is not None else None
            where = f"outcome of {state.get('state_class_name')}"
    if declared is not None:
        return [(o, OUTCOME, where) for o in declared]
    counts: dict = {}
    _count_keys(document, counts, state_key)
    order = sorted(counts, key=lambda k: (-counts[k], k))
    return [(o, OUTCOME, f"mapped by {counts[o]} other state{'s' if counts[o] != 1 else ''}") for o in order]


def _count_keys(node, counts: dict, skip, prefix=()) -> None:
    if not isinstance(node, dict):
        return
    described = node.get("state_descriptions")
    if isinstance(described, dict):
        for name, state in described.items():
            key = (*prefix, "state_descriptions", name)
            if not isinstance(state, dict):
                continue
            transitions = state.get("transitions")
            if key != skip and isinstance(transitions, dict):
                for outcome in transitions:
                    if isinstance(outcome, str):
                        counts[outcome] = counts.get(outcome, 0) + 1
            if isinstance(state.get("machine"), dict):
                _count_keys(state["machine"], counts, skip, (*key, "machine"))
    machines = node.get("machines") if not prefix else None
    if isinstance(machines, dict):
        for name, machine in machines.items():
            _count_keys(machine, counts, skip, ("machines", name))


def argument_keys(path: str, document: dict, state) -> list:
    """The argument keys a state may be given: its class's constructor parameters (what it
    takes and reads), or its machine's parameters. (Those given already: see the caller.)"""
    if not isinstance(state, dict):
        return []
    if "machine" in state:
        used = used_machine(path, document, state["machine"])
        parameters = used[1].get("parameters") if used is not None else None
        return [(n, ARGUMENT, f"parameter = {v!r}") for n, v in (parameters.items() if isinstance(parameters, dict) else ())]
    facts = class_facts(path, state.get("state_module_name"), state.get("state_class_name"))
    if facts is None or facts.accepted is None:
        return []
    from smdl.source.check import CONTEXT

    order = [p.name for p in facts.signature.params] if facts.signature is not None else []
    names = [n for n in order if n in facts.accepted] + sorted(facts.accepted - set(order))
    cls = state.get("state_class_name")
    return [(n, ARGUMENT, f"argument of {cls}") for n in names if n not in CONTEXT]


# --- other files: the source roots, referenced specs ---------------------------------------


def _project(path: str):
    from smdl.source import Project
    from smdl.validate.config import ConfigError, source_roots

    try:
        roots = source_roots((), [path])
    except ConfigError:
        return None
    return Project.reuse(roots) if roots else None


def class_facts(path: str, module_name, class_name):
    """The facts of ``module_name.class_name`` under the source roots of ``path``, or None."""
    if not isinstance(module_name, str) or not isinstance(class_name, str):
        return None
    project = _project(path)
    if project is None:
        return None
    from smdl.source.facts import class_facts as facts_of
    from smdl.source.project import ClassRef

    module = project.module(module_name)
    if module is None or module.tree is None:
        return None
    found = project.resolve_in(module, class_name)
    return facts_of(project, found) if isinstance(found, ClassRef) else None


def classes(path: str, module_name: str) -> list:
    """The classes module ``module_name`` defines, then those it imports by name (only its
    ``__all__`` when it has one; no ``_private`` name otherwise)."""
    project = _project(path)
    module = project.module(module_name) if project is not None else None
    if module is None or module.tree is None:
        return []
    from smdl.source.project import ClassRef

    out = [(n, CLASS, f"class in {module_name}") for n in module.classes]
    for name, (source, _attribute) in module.imports.items():
        if name not in module.classes and isinstance(project.resolve_in(module, name), ClassRef):
            out.append((name, CLASS, f"class imported from {source}"))
    if module.exports is not None:
        return [c for c in out if c[0] in module.exports]
    return [c for c in out if not c[0].startswith("_")]


def used_machine(path: str, document: dict, reference):
    """``(path, machine table)`` that a state's ``machine`` value names, or None: an inline
    table, ``#NAME`` of this document, or a file next to ``path`` (``file.toml#NAME``)."""
    if isinstance(reference, dict):
        return path, reference
    if not isinstance(reference, str):
        return None
    file, _, name = reference.partition("#")
    if file:
        target = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), file))
        other = _read_toml(target)
        if other is None:
            return None
        document, path = other, target
    if name:
        machines = document.get("machines")
        machine = machines.get(name) if isinstance(machines, dict) else None
        return (path, machine) if isinstance(machine, dict) else None
    return path, document


def _read_toml(path: str):
    import tomli

    from smdl.language.read import read_regular

    try:
        data = tomli.loads(read_regular(path).decode("utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def machine_references(path: str, document: dict, typed: str) -> list:
    """What ``machine = "`` may name: ``#NAME``s of this document, then the spec files near
    it by relative path; after ``file.toml#``, that file's ``#NAME``s."""
    out = []
    file, hash_, _name = typed.partition("#")
    if hash_ and file:
        other = used_machine(path, {}, file)
        machines = other[1].get("machines") if other is not None else None
        return [(f"{file}#{n}", MACHINE, "named machine") for n in (machines if isinstance(machines, dict) else ())]
    machines = document.get("machines")
    for name in machines if isinstance(machines, dict) else ():
        out.append((f"#{name}", MACHINE, "named machine of this file"))
    folder = os.path.dirname(os.path.abspath(path))
    for relative in spec_files(folder, os.path.abspath(path)):
        out.append((relative, "file", "spec file"))
    return out


def spec_files(folder: str, itself: str) -> list:
    """TOML spec files (and libraries) under ``folder``, at most :data:`_DEPTH` folders down,
    by path relative to it, with ``/``; hidden folders and virtualenvs left out."""
    from smdl.language.detect import mentions_spec_key

    out: list = []
    for top, dirs, files in os.walk(folder):
        depth = os.path.relpath(top, folder).count(os.sep) + (top != folder)
        dirs[:] = sorted(d for d in dirs if not d.startswith((".", "__")) and d not in ("node_modules", "venv"))
        if depth >= _DEPTH:
            dirs[:] = []
        for name in sorted(files):
            full = os.path.join(top, name)
            if not name.endswith(".toml") or name == "pyproject.toml" or full == itself:
                continue
            try:
                with open(full, encoding="utf-8", errors="replace") as handle:
                    head = handle.read(65536)
            except OSError:
                continue
            if mentions_spec_key(head):
                out.append(os.path.relpath(full, folder).replace(os.sep, "/"))
            if len(out) >= _FILES:
                return out
    return out


def ranked(candidates, typed: str, limit: int | None = None) -> list:
    """``candidates`` (tuples whose first item is the name) in did-you-mean order for
    ``typed``, the first ``limit``: names that start with it (case aside) first, shortest
    first; then the others, closest first by difflib's ratio (computed only when the first
    group leaves room); all of them, in their order, when nothing is typed."""
    candidates = list(candidates)
    if not typed:
        return candidates[:limit]
    lowered = typed.lower()
    starts: list = []
    rest: list = []
    for item in candidates:
        (starts if item[0].lower().startswith(lowered) else rest).append(item)
    starts.sort(key=lambda item: (len(item[0]), item[0]))
    if limit is not None and len(starts) >= limit:
        return starts[:limit]
    import difflib
    import heapq

    matcher = difflib.SequenceMatcher()
    matcher.set_seq2(lowered)

    def closeness(item):
        matcher.set_seq1(item[0].lower())
        return (-matcher.ratio(), item[0])

    room = None if limit is None else limit - len(starts)
    rest = sorted(rest, key=closeness) if room is None else heapq.nsmallest(room, rest, key=closeness)
    return starts + rest
