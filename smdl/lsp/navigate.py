"""Navigation across the files of composed specs: definition, references, hover (no pygls).

A :class:`Workspace` holds the TOML specs an editor request may reach: the files it is
given (the open buffers, whose unsaved text wins over the disk), the TOML specs in their
folders, and every file those reference (``machine = "p.toml#N"``, ``extends``),
transitively (never outside the folder references must stay in, as validation reads them:
:class:`smdl.compose.references.Within`). Each file is parsed once (the TOML dialect's parser and the full
:mod:`smdl.language.index`), its machine bodies and references found by the composition
layer (:func:`smdl.compose.bodies.discover`, :func:`smdl.compose.references.split`).

Every name written in a body is an :class:`Occurrence` of a *symbol*:
``(kind, owner, name)``, where ``owner`` is the body that declares the name (for a body
that ``extends`` another, the topmost one of its chain that declares it, so a child's
override of a state is the parent's state) and ``kind`` is one of :data:`STATE`,
:data:`OUTCOME`, :data:`PARAMETER`; ``(MACHINE, body, None)`` is a machine body and
``(CLASS, module, class)`` a state class. A transition key of a state that uses a machine
is an outcome of that machine; an argument key of such a state is one of its parameters.
Definition, references, hover and rename (:mod:`smdl.lsp.rename`) all read these lists.

Positions here are smdl's: offsets into the text, lines 1-based and columns in code points
(spans ``(line, column, end_line, end_column)``, 1-based as :mod:`smdl.lsp.server` takes them).
"""

from __future__ import annotations

import ast
import os
import re
from bisect import bisect_right

from smdl.compose.bodies import ROOT_BODY, discover
from smdl.compose.references import Within, split

STATE = "state"
OUTCOME = "outcome"
PARAMETER = "parameter"
MACHINE = "machine"
CLASS = "class"

# What an occurrence is, in its file.
DECLARATION = "declaration"  # a state's table header, an `outcomes` entry, a `[parameters]` key, `[machines.N]`
LISTED = "listed"  # an entry of `states = [...]`
TARGET = "target"  # a transition value, a `success_outcomes` entry
KEY = "key"  # a transition key or argument key of a state that uses a machine
PARAM = "param"  # `{ param = "N" }`
USE = "use"  # `machine = "..."`, `extends = "..."`
NAMED = "named"  # `state_class_name` / `state_module_name`

MAX_SIBLINGS = 500  # TOML files read from the folder of an open file at most
_SHAPED = ("state_descriptions", "machines", "extends")
_HEADER_PART = re.compile(r'[ \t]*("(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|[A-Za-z0-9_-]+)[ \t]*(\.|\]\]?)')


_KEPT_FILES = 2000  # parsed files kept between requests (each is parsed again only when its text changes)
_parsed: dict = {}  # real path -> SpecFile
_last: list = []  # the last Workspace.reuse answer


def _stamp(path: str):
    try:
        info = os.stat(path)
    except OSError:
        return None
    return info.st_mtime_ns, info.st_size


def _real(path: str) -> str:
    try:
        return os.path.realpath(path)
    except (OSError, ValueError):
        return os.path.abspath(path)


class SpecFile:
    """One TOML spec (or library of machines) as parsed for navigation."""

    __slots__ = ("path", "real", "text", "document", "index", "bodies", "occurrences", "_starts", "_parts", "_sorted",
                 "_sorted_starts")

    def __init__(self, path, text, document, index):
        self.path = path
        self.real = _real(path)
        self.text = text
        self.document = document
        self.index = index  # smdl.language.index.PositionIndex of the whole text
        self.bodies: dict = {}
        self.occurrences: list = []
        self._starts = None
        self._parts = None
        self._sorted = None
        self._sorted_starts: list = []

    def offset(self, line: int, column: int) -> int:
        """The offset of 0-based ``line`` / code-point ``column``."""
        if self._starts is None:
            starts = [0]
            position = self.text.find("\n")
            while position >= 0:
                starts.append(position + 1)
                position = self.text.find("\n", position + 1)
            self._starts = starts
        if line >= len(self._starts):
            return len(self.text)
        start = self._starts[line]
        end = self._starts[line + 1] - 1 if line + 1 < len(self._starts) else len(self.text)
        return min(start + column, end)

    def span(self, start: int, end: int) -> tuple:
        line, column = self.index.position(start)
        end_line, end_column = self.index.position(end)
        return line, column, end_line, end_column

    def header_parts(self) -> dict:
        """Key path (strings only) -> offsets of its last part, in every table header that writes it."""
        if self._parts is None:
            parts: dict = {}
            text = self.text
            for start, _end in sorted(set(self.index.headers.values())):
                position = start + (2 if text.startswith("[[", start) else 1)
                names: list = []
                while True:
                    match = _HEADER_PART.match(text, position)
                    if match is None:
                        break
                    names.append(_unquote(match.group(1)))
                    parts.setdefault(tuple(names), []).append(match.span(1))
                    position = match.end()
                    if match.group(2) != ".":
                        break
            self._parts = parts
        return self._parts

    def at(self, offset: int):
        """The occurrence whose token holds ``offset`` (its ends included), or None."""
        if self._sorted is None:
            self._sorted = sorted(self.occurrences, key=lambda o: (o.start, o.end))
            self._sorted_starts = [o.start for o in self._sorted]
        index = bisect_right(self._sorted_starts, offset) - 1
        while index >= 0:
            found = self._sorted[index]
            if found.start <= offset <= found.end:
                return found
            if found.end < offset - 200:
                return None
            index -= 1
        return None

    def __repr__(self) -> str:
        return f"SpecFile({self.path!r})"


def _unquote(token: str) -> str:
    if token.startswith('"'):
        if "\\" not in token:
            return token[1:-1]
        import tomli

        try:
            return tomli.loads("k = " + token)["k"]
        except tomli.TOMLDecodeError:
            return token[1:-1]
    if token.startswith("'"):
        return token[1:-1]
    return token


class Occurrence:
    """A name written in a file: its symbol, token offsets (quotes included), what it is there."""

    __slots__ = ("symbol", "file", "start", "end", "role", "is_key", "body", "siblings", "state")

    def __init__(self, symbol, file, start, end, role, is_key=False, body=None, siblings=(), state=None):
        self.symbol = symbol
        self.file = file
        self.start = start
        self.end = end
        self.role = role
        self.is_key = is_key  # a TOML key (bare or quoted), else a string value
        self.body = body  # the body it is written in
        self.siblings = siblings  # for a key: the other keys of its table
        self.state = state  # the state (name) it is written in, when in one

    @property
    def span(self) -> tuple:
        return self.file.span(self.start, self.end)

    @property
    def name(self) -> str:
        return self.symbol[2]

    def __repr__(self) -> str:
        return f"Occurrence({self.symbol[0]} {self.symbol[2]!r} {self.role} in {self.file.path}:{self.span[0]})"


def body_key(body) -> tuple:
    return body.file.real, body.prefix


class Workspace:
    """The specs a request may reach, each read once; the open buffers' text wins over the disk."""

    def __init__(self, texts=None):
        self.texts = {_real(path): text for path, text in (texts or {}).items()}
        self.files: dict = {}  # real path -> SpecFile, or None: not a TOML spec
        self._by_key: dict = {}
        self._uses: dict = {}  # symbol -> [Occurrence]
        self._parents: dict = {}
        self._chains: dict = {}
        self._names: dict = {}
        self.within = Within()
        self._stamps: dict = {}  # real path of each file and folder read from the disk -> its stamp
        self.started: set = set()  # real paths gathered from
        self._indexed = False

    # --- loading -----------------------------------------------------------------------

    def load(self, path: str):
        real = _real(path)
        if real in self.files:
            return self.files[real]
        self.files[real] = None
        text = self.texts.get(real)
        if text is None:
            self._stamps[real] = _stamp(real)
            if not path.endswith(".toml") or not os.path.isfile(real):
                return None
            try:
                with open(real, encoding="utf-8") as handle:
                    text = handle.read()
            except (OSError, UnicodeDecodeError):
                return None
        kept = _parsed.get(real)
        if kept is not None and kept.text == text:
            self.files[real] = kept
            return kept
        from smdl.language.dialects.toml import TOML
        from smdl.language.index import build

        try:
            document, _ = TOML.parse(text)
        except Exception:  # noqa: BLE001 - a parser bug must not stop navigation in the other files
            document = None
        if not isinstance(document, dict) or not any(key in document for key in _SHAPED):
            return None
        found = SpecFile(path, text, document, build(text))
        found.bodies = discover(found)
        self.files[real] = found
        _parsed[real] = found
        while len(_parsed) > _KEPT_FILES:
            _parsed.pop(next(iter(_parsed)))
        return found

    def gather(self, paths, siblings: bool = True) -> None:
        """Load ``paths``, the TOML files of their folders (``siblings``) and everything they reference."""
        queue = []
        folders = set()
        for path in paths:
            queue.append(path)
            folder = os.path.dirname(os.path.abspath(path))
            if siblings and folder not in folders:
                folders.add(folder)
                self._stamps[folder] = _stamp(folder)
                try:
                    names = sorted(n for n in os.listdir(folder) if n.endswith(".toml"))[:MAX_SIBLINGS]
                except OSError:
                    names = []
                queue.extend(os.path.join(folder, n) for n in names)
        while queue:
            path = queue.pop()
            if _real(path) in self.files:
                continue
            loaded = self.load(path)
            if loaded is None:
                continue
            for body in loaded.bodies.values():
                for ref in body.refs:
                    target, _name = split(ref.text or "")
                    if target:
                        target = target if os.path.isabs(target) else os.path.join(os.path.dirname(loaded.path), target)
                        if self.within.refuses(loaded.path, target) is None:  # as validation reads no further
                            queue.append(target)
        self._indexed = False
        self._parents, self._chains, self._names = {}, {}, {}
        self.started.update(_real(path) for path in paths)

    @classmethod
    def reuse(cls, texts, paths) -> Workspace:
        """The workspace of the last call, when it started from these paths with these buffers and
        nothing it read from the disk (files, folder listings) has changed; else a new one."""
        wanted = {_real(path): text for path, text in texts.items()}
        if _last:
            old = _last[0]
            if old.texts == wanted and old.started >= {_real(p) for p in paths} and old.unchanged():
                return old
        found = cls(texts)
        found.gather(paths)
        _last[:] = [found]
        return found

    def unchanged(self) -> bool:
        return all(_stamp(path) == stamp for path, stamp in self._stamps.items())

    def file(self, path: str):
        return self.files.get(_real(path))

    # --- bodies ------------------------------------------------------------------------

    def target(self, body, ref):
        """The body a reference of ``body`` names, or None."""
        if ref.text is None:
            return ref.target  # an inline machine: a body of the same file
        if not ref.text:
            return None
        path, name = split(ref.text)
        if path:
            file = self.files.get(_real(path if os.path.isabs(path) else os.path.join(os.path.dirname(body.file.path), path)))
        else:
            file = body.file
        if file is None:
            return None
        return file.bodies.get(ROOT_BODY if name is None else ("machines", name))

    def parent(self, body):
        key = body_key(body)
        if key not in self._parents:
            self._parents[key] = self.target(body, body.extends) if body.extends is not None else None
        return self._parents[key]

    def chain(self, body) -> list:
        """``body``, then its parent, and so on (a cycle stops the chain)."""
        key = body_key(body)
        found = self._chains.get(key)
        if found is None:
            found = self._chains[key] = self._chain(body)
        return found

    def _chain(self, body) -> list:
        out = [body]
        seen = {body_key(body)}
        while True:
            up = self.parent(out[-1])
            if up is None or body_key(up) in seen:
                return out
            seen.add(body_key(up))
            out.append(up)

    def names(self, body, kind: str):
        """The names of ``kind`` that ``body`` writes itself (computed once per body)."""
        key = (body_key(body), kind)
        found = self._names.get(key)
        if found is None:
            found = self._names[key] = declared(body.raw, kind)
        return found

    def owner(self, body, kind: str, name: str):
        """The topmost body of ``body``'s chain that declares ``name`` as a ``kind``; ``body`` if none does."""
        found = body
        for link in self.chain(body):
            if name in self.names(link, kind):
                found = link
        return found

    def declares(self, body, kind: str, name: str) -> bool:
        return any(name in self.names(link, kind) for link in self.chain(body))

    def family(self, body) -> list:
        """The bodies that share ``body``'s names: its chain and every body whose chain holds it."""
        self.index()
        key = body_key(body)
        out = {body_key(b): b for b in self.chain(body)}
        for file in self.files.values():
            if file is None:
                continue
            for other in file.bodies.values():
                if any(body_key(link) == key for link in self.chain(other)):
                    out[body_key(other)] = other
        return list(out.values())

    def body(self, key):
        real, prefix = key
        file = self.files.get(real)
        return file.bodies.get(prefix) if file is not None else None

    # --- occurrences -------------------------------------------------------------------

    def index(self) -> None:
        if self._indexed:
            return
        self._indexed = True
        self._uses = {}
        for file in self.files.values():
            if file is None:
                continue
            file.occurrences = []
            file._sorted = None
            for body in file.bodies.values():
                _Scan(self, body).run()
            for occurrence in file.occurrences:
                self._uses.setdefault(occurrence.symbol, []).append(occurrence)

    def at(self, path: str, line: int, column: int):
        """The occurrence under the cursor (0-based line, code-point column) of ``path``, or None."""
        self.index()
        file = self.file(path)
        if file is None:
            return None
        return file.at(file.offset(line, column))

    def uses(self, symbol) -> list:
        """Every occurrence of ``symbol``, by file and position."""
        self.index()
        return sorted(self._uses.get(symbol, ()), key=lambda o: (o.file.path, o.start))

    # --- answers -----------------------------------------------------------------------

    def definition(self, path: str, line: int, column: int) -> list:
        """``[(path, span)]`` of what the name under the cursor names."""
        here = self.at(path, line, column)
        if here is None:
            return []
        return self.declaration(here.symbol)

    def declaration(self, symbol) -> list:
        kind, owner, name = symbol
        if kind == CLASS:
            return _class_location(owner, name, self._roots_near(symbol))
        if kind == MACHINE:
            body = self.body(owner)
            if body is None:
                return []
            from smdl.rules.diagnostics import TABLE, VALUE

            if body.kind == "named":
                return [(body.file.path, body.file.index.span(body.prefix, TABLE))]
            if body.kind == "inline":
                return [(body.file.path, body.file.index.span(body.prefix, VALUE))]
            from smdl.language.index import file_start

            return [(body.file.path, file_start(body.file.text))]
        found = [o for o in self.uses(symbol) if o.role == DECLARATION and body_key(o.body) == owner]
        if not found:
            found = [o for o in self.uses(symbol) if o.role == LISTED and body_key(o.body) == owner]
        if kind == STATE and found and found[0].role == DECLARATION:
            from smdl.rules.diagnostics import TABLE

            first = found[0]
            return [(first.file.path, first.file.index.span((*first.body.prefix, "state_descriptions", name), TABLE))]
        return [(o.file.path, o.span) for o in found[:1]]

    def references(self, path: str, line: int, column: int, include_declaration: bool = True) -> list:
        """``[(path, span)]`` of every occurrence of the name under the cursor."""
        here = self.at(path, line, column)
        if here is None:
            return []
        found = self.uses(here.symbol)
        if not include_declaration:
            found = [o for o in found if o.role != DECLARATION]
        return [(o.file.path, o.span) for o in found]

    def hover(self, path: str, line: int, column: int):
        """Markdown about the state or class under the cursor, or None."""
        here = self.at(path, line, column)
        if here is None:
            return None
        kind, owner, name = here.symbol
        if kind == STATE:
            return self._state_hover(here)
        if kind == CLASS:
            return class_hover(owner, name, self._roots_near(here.symbol, here.file.path))
        return None

    def _roots_near(self, symbol, path=None) -> list:
        from smdl.validate.config import ConfigError, source_roots

        if path is None:
            for occurrence in self.uses(symbol):
                path = occurrence.file.path
                break
        if path is None:
            return []
        try:
            return source_roots((), [path])
        except ConfigError:
            return []

    def _state_hover(self, here) -> str | None:
        name = here.symbol[2]
        description: dict | None = None
        for link in reversed(self.chain(here.body)):  # the parent's description, then each child's changes
            table = link.raw.get("state_descriptions")
            own = table.get(name) if isinstance(table, dict) else None
            if not isinstance(own, dict):
                continue
            if own.get("remove") is True or description is None:
                description = {}
            for key, value in own.items():
                kept = description.get(key)
                if key in ("transitions", "arguments") and isinstance(kept, dict) and isinstance(value, dict):
                    description[key] = {**kept, **value}  # merged key by key, as inheritance does
                else:
                    description[key] = value
        if not description or description.get("remove") is True:
            return None
        return state_summary(name, description)


def declared(raw, kind: str) -> frozenset:
    """The names of ``kind`` a machine table writes itself."""
    if not isinstance(raw, dict):
        return frozenset()
    if kind == STATE:
        table = raw.get("state_descriptions")
        listed = raw.get("states")
        names = set(table) if isinstance(table, dict) else set()
        if isinstance(listed, list):
            names.update(n for n in listed if isinstance(n, str))
        return frozenset(names)
    if kind == OUTCOME:
        outcomes = raw.get("outcomes")
        return frozenset(n for n in outcomes if isinstance(n, str)) if isinstance(outcomes, list) else frozenset()
    if kind == PARAMETER:
        parameters = raw.get("parameters")
        return frozenset(parameters) if isinstance(parameters, dict) else frozenset()
    return frozenset()


class _Scan:
    """The occurrences of one body, added to its file."""

    def __init__(self, workspace, body):
        self.ws = workspace
        self.body = body
        self.file = body.file
        self.index = body.file.index

    def add(self, symbol, offsets, role, is_key=False, siblings=(), state=None):
        if offsets is None:
            return
        self.file.occurrences.append(Occurrence(symbol, self.file, offsets[0], offsets[1], role, is_key,
                                                self.body, siblings, state))

    def value(self, path):
        return self.index.values.get(tuple(path))

    def key(self, path):
        return self.index.keys.get(tuple(path))

    def name_symbol(self, body, kind, name):
        return (kind, body_key(self.ws.owner(body, kind, name)), name)

    def run(self) -> None:
        body, raw, prefix = self.body, self.body.raw, self.body.prefix
        if body.kind == "named":
            for offsets in self.file.header_parts().get(prefix, ())[:1] or [self.key(prefix)]:
                self.add((MACHINE, body_key(body), None), offsets, DECLARATION)
        listed = raw.get("states")
        if isinstance(listed, list):
            for position, name in enumerate(listed):
                if isinstance(name, str):
                    self.add(self.name_symbol(body, STATE, name), self.value((*prefix, "states", position)), LISTED)
        for field, role in (("outcomes", DECLARATION), ("success_outcomes", TARGET)):
            names = raw.get(field)
            if isinstance(names, list):
                for position, name in enumerate(names):
                    if isinstance(name, str):
                        self.add(self.name_symbol(body, OUTCOME, name), self.value((*prefix, field, position)), role)
        parameters = raw.get("parameters")
        if isinstance(parameters, dict):
            for name in parameters:
                self.add(self.name_symbol(body, PARAMETER, name), self.key((*prefix, "parameters", name)),
                         DECLARATION, True, tuple(parameters))
        if body.extends is not None:
            self.use(body.extends)
        self.params(raw.get("arguments"), (*prefix, "arguments"), None)
        table = raw.get("state_descriptions")
        if isinstance(table, dict):
            for name, description in table.items():
                self.state(name, description)

    def use(self, ref):
        target = self.ws.target(self.body, ref)
        if ref.text is not None and target is not None:
            self.add((MACHINE, body_key(target), None), self.value(ref.key), USE)
        return target

    def state(self, name, description) -> None:
        prefix = self.body.prefix
        key = (*prefix, "state_descriptions", name)
        symbol = self.name_symbol(self.body, STATE, name)
        spans = list(self.file.header_parts().get(key, ()))
        first = self.key(key)
        if first is not None and first not in spans:
            spans.append(first)
        for offsets in spans:
            self.add(symbol, offsets, DECLARATION, True, state=name)
        if not isinstance(description, dict):
            return
        ref = self.body.sites.get((name,))
        used = self.use(ref) if ref is not None else self.inherited_machine(name, description)
        transitions = description.get("transitions")
        if isinstance(transitions, dict):
            keys = tuple(transitions)
            for outcome, target in transitions.items():
                where = (*key, "transitions", outcome)
                if isinstance(target, str):
                    self.add(self.target_symbol(target), self.value(where), TARGET, state=name)
                if used is not None:
                    self.add(self.name_symbol(used, OUTCOME, outcome), self.key(where), KEY, True, keys, name)
        arguments = description.get("arguments")
        if isinstance(arguments, dict):
            if used is not None:
                keys = tuple(arguments)
                for argument in arguments:
                    if self.ws.declares(used, PARAMETER, argument):
                        self.add(self.name_symbol(used, PARAMETER, argument), self.key((*key, "arguments", argument)),
                                 KEY, True, keys, name)
            self.params(arguments, (*key, "arguments"), name)
        module, cls = description.get("state_module_name"), description.get("state_class_name")
        if isinstance(module, str) and isinstance(cls, str):
            for field in ("state_module_name", "state_class_name"):
                self.add((CLASS, module, cls), self.value((*key, field)), NAMED, state=name)
        concurrence = description.get("concurrence")
        branches = concurrence.get("branches") if isinstance(concurrence, dict) else None
        if isinstance(branches, dict):
            self.branches((name,), key, concurrence, branches)

    def branches(self, site, key, concurrence, branches) -> None:
        """A concurrence's branches: their machine uses and arguments, and the branch outcomes
        its ``outcome_map`` names (outcomes of a branch's machine); a branch that is a
        concurrence in turn, the same."""
        name = site[0]
        machines = {}
        for branch, value in branches.items():
            branch_ref = self.body.sites.get((*site, branch))
            machines[branch] = self.use(branch_ref) if branch_ref is not None else None
            if isinstance(value, dict):
                where = (*key, "concurrence", "branches", branch, "arguments")
                arguments = value.get("arguments")
                if machines[branch] is not None and isinstance(arguments, dict):
                    for argument in arguments:
                        if self.ws.declares(machines[branch], PARAMETER, argument):
                            self.add(self.name_symbol(machines[branch], PARAMETER, argument), self.key((*where, argument)),
                                     KEY, True, tuple(arguments), name)
                self.params(arguments, where, name)
                inner = value.get("concurrence")
                inner_branches = inner.get("branches") if isinstance(inner, dict) else None
                if isinstance(inner_branches, dict):
                    self.branches((*site, branch), (*key, "concurrence", "branches", branch), inner, inner_branches)
        outcome_map = concurrence.get("outcome_map")
        if not isinstance(outcome_map, dict):
            return
        for outcome, entry in outcome_map.items():
            if not isinstance(entry, dict):
                continue
            for branch, wanted in entry.items():
                used = machines.get(branch)
                if used is None:
                    continue
                where = (*key, "concurrence", "outcome_map", outcome, branch)
                names = [(wanted, where)] if isinstance(wanted, str) else (
                    [(w, (*where, i)) for i, w in enumerate(wanted)] if isinstance(wanted, list) else [])
                for written, path in names:
                    if isinstance(written, str):
                        self.add(self.name_symbol(used, OUTCOME, written), self.value(path), TARGET, state=name)

    def inherited_machine(self, name, description):
        """The machine a state uses through the parent's description, when its own changes no body."""
        if any(key in description for key in ("state_module_name", "state_class_name", "concurrence", "remove")):
            return None
        for link in self.ws.chain(self.body)[1:]:
            ref = link.sites.get((name,))
            if ref is not None:
                return self.ws.target(link, ref)
            table = link.raw.get("state_descriptions")
            if isinstance(table, dict) and name in table:
                return None
        return None

    def target_symbol(self, target: str):
        if self.ws.declares(self.body, STATE, target) or not self.ws.declares(self.body, OUTCOME, target):
            return self.name_symbol(self.body, STATE, target)
        return self.name_symbol(self.body, OUTCOME, target)

    def params(self, value, path, state) -> None:
        """Every ``{ param = "N" }`` inside ``value`` (at key path ``path``): a parameter of this body."""
        from smdl.language.values import reference

        stack = [(value, path)]
        while stack:
            value, path = stack.pop()
            name = reference(value)
            if name is not None:
                self.add(self.name_symbol(self.body, PARAMETER, name), self.value((*path, "param")), PARAM, state=state)
            elif isinstance(value, dict):
                stack.extend((item, (*path, key)) for key, item in value.items())
            elif isinstance(value, list):
                stack.extend((item, (*path, position)) for position, item in enumerate(value))


# --- summaries ----------------------------------------------------------------------------


def _toml_value(value) -> str:
    from smdl.language.values import reference

    name = reference(value)
    if name is not None:
        return f'{{ param = "{name}" }}'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    return repr(value)


def state_summary(name: str, description: dict) -> str:
    """A state's body, arguments and transitions as Markdown."""
    machine = description.get("machine")
    concurrence = description.get("concurrence")
    if isinstance(machine, str):
        what = f"machine state: `machine = \"{machine}\"`"
    elif isinstance(machine, dict):
        states = machine.get("states")
        what = "machine state: an inline machine" + (f" of {len(states)} states" if isinstance(states, list) else "")
    elif isinstance(concurrence, dict):
        branches = concurrence.get("branches")
        names = ", ".join(f"`{b}`" for b in branches) if isinstance(branches, dict) else ""
        what = f"concurrence of branches {names}" if names else "concurrence"
    else:
        module, cls = description.get("state_module_name"), description.get("state_class_name")
        what = f"`{module}.{cls}`" if isinstance(module, str) and isinstance(cls, str) else "leaf state"
    out = [f"**{name}**: {what}"]
    if description.get("initial_state") is True:
        out.append("initial state")
    arguments = description.get("arguments")
    if isinstance(arguments, dict) and arguments:
        out.append("arguments:\n" + "\n".join(f"- `{k} = {_toml_value(v)}`" for k, v in arguments.items()))
    transitions = description.get("transitions")
    if isinstance(transitions, dict) and transitions:
        out.append("transitions:\n" + "\n".join(f"- `{k}` → `{v}`" for k, v in transitions.items()))
    return "\n\n".join(out)


def _class_ref(module: str, name: str, roots):
    if not roots:
        return None, None
    from smdl.source.project import ClassRef, Project

    project = Project.reuse(roots)
    found = project.resolve(module, name)
    return (project, found) if isinstance(found, ClassRef) else (project, None)


def _class_location(module: str, name: str, roots) -> list:
    _project, ref = _class_ref(module, name, roots)
    if ref is None:
        return []
    node = ref.node
    line, column = node.lineno, ref.module.column(node)
    return [(ref.module.file.path, (line, column, line, column + len("class ") + len(node.name)))]


def class_hover(module: str, name: str, roots) -> str | None:
    """A state class's signature, declared outcomes and docstring, read with ``ast`` from ``roots``."""
    project, ref = _class_ref(module, name, roots)
    if ref is None:
        return None
    from smdl.source.facts import class_facts

    node = ref.node
    bases = ", ".join(ast.unparse(base) for base in node.bases)
    head = f"class {node.name}({bases})" if bases else f"class {node.name}"
    init = next((item for item in node.body if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef))
                 and item.name == "__init__"), None)
    facts = class_facts(project, ref)
    if init is not None:
        signature = f"def __init__({ast.unparse(init.args)})"
    elif facts.signature is not None:
        params = ["self", *(p.name for p in facts.signature.params)]
        if facts.signature.varargs:
            params.append(f"*{facts.signature.varargs}")
        if facts.signature.varkw:
            params.append(f"**{facts.signature.varkw}")
        signature = f"def __init__({', '.join(params)})  # inherited"
    else:
        signature = None
    out = [f"```python\n{head}" + (f"\n    {signature}" if signature else "") + "\n```"]
    if facts.outcomes is not None:
        out.append("outcomes: " + (", ".join(f"`{o}`" for o in sorted(facts.outcomes)) or "none"))
    else:
        out.append("outcomes: not known statically")
    doc = ast.get_docstring(node)
    if doc:
        out.append(doc)
    out.append(f"`{module}` ({ref.module.file.path}:{node.lineno})")
    return "\n\n".join(out)
