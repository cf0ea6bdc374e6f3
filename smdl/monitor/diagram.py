"""The diagram of a run for the monitor's pages: smdl's own SVG (``smdl render diagram``'s
graph, DOT and Graphviz), with what the page needs to light it.

Where the picture comes from: the spec, when a ``--spec-dir`` folder holds a file whose
resolved machine has the run's ``spec_sha256`` (else one with the run's ``sm_id``), drawn
with its lint marks; otherwise the structure the run's ``started`` event carries (each
machine's transitions), one machine at a time. A spec found that has errors is not drawn:
its diagnostics are answered instead, so the page shows them rather than a blank diagram.

The SVG is ``render``'s without Graphviz's comments and ``<title>`` elements (DOT ids, not
names: a fifth of a big drawing's elements). Node ids are those ``render`` writes (``state-<path>``, see
:func:`smdl.generate.diagram.graph.stable_id`). Each edge's group gets ``data-keys``: the
transitions it draws as a JSON list of ``[state path, outcome]`` (``"PICK/GRASP"``), so the
page marks taken edges (``smdl-taken``) and never taken ones without reading label text.
Nested machines are drawn as one box until opened (``opened``: the path of the composite
whose inside is shown, its enclosing composites open too).
"""

from __future__ import annotations

import hashlib
import html
import json
import logging
import os
import re
import threading
from collections.abc import Iterable
from typing import Any, NamedTuple

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.store.stats import load, structure

log = logging.getLogger("smdl.monitor")

SPEC_SUFFIXES = (".toml",)
MAX_SPEC_FILES = 2000  # files looked at per folder: a spec folder, not a disk
CACHED_DRAWINGS = 16  # SVGs kept: Graphviz takes about a second for a 300-state machine, the page wants it at once


class Drawing(NamedTuple):
    """What the diagram route answers: the SVG, or why there is none (with a spec's diagnostics)."""

    svg: str | None
    source: str  # "spec", "events", or "" when nothing could be drawn
    problem: str = ""
    diagnostics: tuple = ()
    etag: str = ""  # of the SVG: a page loaded again is answered 304 (If-None-Match)


class Known(NamedTuple):
    path: str
    stamp: tuple  # (mtime_ns, size): read again when it changes
    digest: str
    sm_id: str | None
    checked: Any


class SpecIndex:
    """The spec files of ``--spec-dir`` folders, each validated once (again when it changes)."""

    def __init__(self, folders: Iterable[str]) -> None:
        self.folders = [str(folder) for folder in folders]
        self.known: dict[str, Known] = {}
        self.lock = threading.Lock()

    def files(self) -> list[str]:
        found: list[str] = []
        for folder in self.folders:
            if os.path.isfile(folder):
                found.append(folder)
                continue
            for root, dirs, names in os.walk(folder):
                dirs[:] = sorted(d for d in dirs if not d.startswith("."))
                found.extend(os.path.join(root, name) for name in sorted(names) if name.endswith(SPEC_SUFFIXES))
                if len(found) > MAX_SPEC_FILES:
                    return found[:MAX_SPEC_FILES]
        return found

    def entries(self) -> list[Known]:
        from smdl.validate import Session, Source

        with self.lock:
            session = None
            entries = []
            for path in self.files():
                try:
                    info = os.stat(path)
                except OSError:
                    continue
                stamp = (info.st_mtime_ns, info.st_size)
                known = self.known.get(path)
                if known is None or known.stamp != stamp:
                    session = session or Session()
                    checked = session.validate(Source(path))
                    document = checked.result.document
                    sm_id = document.get("sm_id") if isinstance(document, dict) else None
                    known = self.known[path] = Known(path, stamp, checked.digest, sm_id if isinstance(sm_id, str)
                                                     else None, checked)
                entries.append(known)
            return entries

    def find(self, digest: str | None, sm_id: str) -> Known | None:
        """The spec of a run: the file with its digest, else one with its ``sm_id`` (an error-free one first)."""
        entries = self.entries()
        for known in entries:
            if digest and known.digest == digest:
                return known
        same = [known for known in entries if known.sm_id == sm_id]
        same.sort(key=lambda known: not known.checked.usable)
        return same[0] if same else None


def diagnostics_of(checked) -> tuple:
    """The error diagnostics of a spec and of the files it references, as JSON objects."""
    listed = []
    for result in checked.results:
        for found in result.diagnostics:
            listed.append({"file": os.path.basename(str(result.path)), "line": found.line, "column": found.column,
                           "code": found.code, "severity": found.severity, "message": found.message})
    return tuple(listed)


def parse_opened(text: str | None) -> tuple[str, ...]:
    """``?open=PICK/GRASP``: the path of the composite whose inside is shown (``()``: the root)."""
    if not text:
        return ()
    return tuple(part for part in text.split("/") if part)


class Drawings:
    """The newest drawings, keyed by what they are drawn from (a spec file as it is now, or a
    ``started`` structure) and the machine opened: runs of one machine share them. A drawing
    is made once however many ask for it at the same time (the others wait for it)."""

    def __init__(self, size: int = CACHED_DRAWINGS) -> None:
        self.size = size
        self.kept: dict[tuple, Drawing] = {}
        self.lock = threading.Lock()
        self.drawing: dict[tuple, threading.Lock] = {}  # the keys being drawn now

    def making(self, key: tuple) -> threading.Lock:
        """The lock of drawing ``key``: held by whoever draws it."""
        with self.lock:
            return self.drawing.setdefault(key, threading.Lock())

    def made(self, key: tuple) -> None:
        with self.lock:
            self.drawing.pop(key, None)

    def get(self, key: tuple) -> Drawing | None:
        with self.lock:
            found = self.kept.pop(key, None)
            if found is not None:
                self.kept[key] = found  # the newest last
            return found

    def put(self, key: tuple, drawing: Drawing) -> None:
        with self.lock:
            self.kept[key] = drawing
            while len(self.kept) > self.size:
                del self.kept[next(iter(self.kept))]


def draw_run(row: Any, index: SpecIndex | None, opened: tuple[str, ...] = (), cache: Drawings | None = None) -> Drawing:
    """The drawing of a stored run's machine (``row``: the store's :class:`RunRow`), from ``cache`` when it has it."""
    known = index.find(row.spec_sha256, row.sm_id) if index is not None else None
    key = ("spec", known.path, known.stamp, opened) if known is not None else ("events", row.sm_id, row.started_event,
                                                                               opened)
    return _cached(key, cache, lambda: _draw(row, known, opened))


def _cached(key: tuple, cache: Drawings | None, draw: Any) -> Drawing:
    if cache is None:
        return _tagged(draw())
    drawing = cache.get(key)
    if drawing is not None:
        return drawing
    making = cache.making(key)
    with making:  # one drawer per key: the others wait here, then find it kept
        drawing = cache.get(key)
        if drawing is None:
            drawing = _tagged(draw())
            if drawing.svg is not None or drawing.diagnostics:
                cache.put(key, drawing)
    cache.made(key)
    return drawing


def _tagged(drawing: Drawing) -> Drawing:
    if drawing.svg is None:
        return drawing
    return drawing._replace(etag='"' + hashlib.sha256(drawing.svg.encode("utf-8")).hexdigest()[:32] + '"')


def warm(index: SpecIndex, cache: Drawings) -> int:
    """Draw the machine of each error-free spec of ``--spec-dir`` (closed, as a run page opens
    it) into ``cache`` ahead of any page, as many as it keeps: a 300-state machine takes Graphviz
    about a second, which the first page of its runs then does not wait for. How many it drew."""
    drawn = 0
    for known in index.entries():
        if drawn >= cache.size:
            break
        if not known.checked.usable or not known.sm_id:
            continue
        _cached(("spec", known.path, known.stamp, ()), cache,
                lambda known=known: _draw(_Row(known.digest, known.sm_id), known, ()))
        drawn += 1
    return drawn


class _Row(NamedTuple):
    spec_sha256: str
    sm_id: str
    started_event: str = "{}"


def _draw(row: Any, known: Known | None, opened: tuple[str, ...]) -> Drawing:
    from smdl.generate.diagram.graphviz import GraphvizError

    try:
        if known is not None:
            if not known.checked.usable:
                return Drawing(None, "", f"the spec of `{row.sm_id}` ({os.path.basename(known.path)}) has errors",
                               diagnostics_of(known.checked))
            graph = c.build(known.checked.spec, known.checked.results, lint=True, rankdir="auto",
                            opened=[opened[:size] for size in range(1, len(opened) + 1)])
            return Drawing(svg_of(graph), "spec")
        started = load(row.started_event)
        machines = structure(row.started_event)
        if not any(machines.values()):
            return Drawing(None, "", "the run's `started` event has no transitions to draw (no --spec-dir file "
                                     f"has the machine `{row.sm_id}`)")
        level = opened if opened in machines else ()
        initial = started.get("initial") if isinstance(started.get("initial"), str) else None
        return Drawing(svg_of(structure_graph(row.sm_id, machines, level, initial if not level else None)), "events")
    except GraphvizError as error:
        return Drawing(None, "", str(error))


def structure_graph(sm_id: str, machines: dict, level: tuple[str, ...], initial: str | None) -> c.DiagramGraph:
    """One machine of a run's structure as a diagram graph: its states (a nested machine as one
    box), the outcomes its transitions reach, the start arrow when the initial state is known."""
    edges = machines.get(level, [])
    states = list(dict.fromkeys(edge["source"] for edge in edges))
    if initial is not None and initial not in states:
        states.insert(0, initial)
    ids: dict[str, str] = {}
    items: list = []
    for number, name in enumerate(states):
        ids[name] = f"s{number}"
        marks = frozenset([g.INITIAL]) if name == initial else frozenset()
        if (*level, name) in machines:
            items.append(g.Node(ids[name], name, c.COLLAPSED, marks, level, label=f"{name}\nmachine"))
        else:
            items.append(g.Node(ids[name], name, g.STATE, marks, level))
    for edge in edges:
        target = edge["target"]
        if target not in ids:
            ids[target] = f"o{len(ids)}"
            items.append(g.Node(ids[target], target, g.OUTCOME, frozenset(), level))
    merged: dict[tuple[str, str], list[str]] = {}
    for edge in edges:
        merged.setdefault((ids[edge["source"]], ids[edge["target"]]), []).append(edge["name"])
    lines = [g.Edge(source, target, tuple(labels)) for (source, target), labels in merged.items()]
    if initial is not None:
        items.insert(0, g.Node("start", "", g.START))
        lines.insert(0, g.Edge("start", ids[initial], ()))
    from smdl.generate.diagram.layout import direction

    rankdir = direction([node.id for node in items], [(edge.source, edge.target) for edge in lines])
    name = sm_id if not level else f"{sm_id} / {'/'.join(level)}"
    return c.DiagramGraph(name, tuple(items), tuple(lines), rankdir)


def edge_keys(graph) -> list[list[list[str]]]:
    """For each edge of ``graph`` (in order), the transitions it draws as ``[state path, outcome]``."""
    nodes = {node.id: node for node in graph.nodes}
    answer = []
    for edge in graph.edges:
        node = nodes.get(edge.source)
        keys: list[list[str]] = []
        if node is not None and node.kind in (g.STATE, c.COLLAPSED):
            keys = [["/".join((*node.path, node.name)), label] for label in edge.labels]
        elif node is not None and node.kind == g.OUTCOME and node.path:  # an exit of a nested machine
            keys = [["/".join(node.path), label] for label in edge.labels]
        elif node is not None and node.kind == c.OUTCOME_MAP:  # a concurrence's outcome map
            keys = [["/".join((*node.path, node.name)), label] for label in edge.labels]
        answer.append(keys)
    return answer


_EDGE = re.compile(r'<g id="edge(\d+)" class="edge">')
_HEAD = re.compile(r"^.*?(?=<svg)", re.S)  # the XML declaration, doctype and comments before <svg>
# Graphviz's comments and <title>s (DOT ids such as `s0`, `s0->s1`: nothing a reader wants as a
# tooltip): a fifth of a big drawing's elements, which the page would parse and lay out for nothing
_CHAFF = re.compile(r"<!--.*?-->\n?|<title>[^<]*</title>\n?", re.S)


def svg_of(graph) -> str:
    """The SVG of ``graph`` as ``render`` draws it, each edge's group carrying its ``data-keys``."""
    from smdl.generate.diagram import render
    from smdl.generate.diagram.layout import arrange

    drawn, _ = arrange(graph)  # what render_dot draws (arranging again changes nothing): edges in DOT order
    keys = edge_keys(drawn)
    svg = render(drawn, "svg").decode("utf-8")

    def annotate(match: re.Match) -> str:
        number = int(match[1]) - 1
        listed = keys[number] if 0 <= number < len(keys) else []
        return f'<g id="edge{match[1]}" class="edge" data-keys="{html.escape(json.dumps(listed), quote=True)}">'

    return _CHAFF.sub("", _HEAD.sub("", _EDGE.sub(annotate, svg), count=1))
