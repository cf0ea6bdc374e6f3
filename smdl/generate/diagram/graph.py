"""The parts of the intermediate graph every diagram renderer draws: nodes, edges, lint marks.

:mod:`smdl.generate.diagram.compose` builds the graph once from the model (and, for the lint
overlay, the validator's findings), in document order, so each renderer is a plain loop
and every format shows the same thing. Findings are read through their structured
``subject`` (which state, outcome or transition they are about), never by decoding
codes' key paths.

Two kinds of identifier: ``Node.id`` (``s0``, ``o0``, ``m0``) is generated, so no renderer
ever uses a user's name as syntax; ``Node.stable_id`` (``state-PICK``) is derived from the
name, escaped to id-safe characters, and written into DOT/SVG so that a page can find a
state without matching label text.
"""

from __future__ import annotations

from typing import NamedTuple

START = "start"  # the initial marker (a dot)
STATE = "state"
OUTCOME = "outcome"
MISSING = "missing"  # an undefined transition target

# Marks (the lint overlay); their order is the legend's.
INITIAL = "initial"
SUCCESS = "success"  # an outcome counted as success
UNREACHABLE = "unreachable"  # SM106 state, SM107 outcome, or an edge leaving an unreachable state
CUT_OFF = "cut_off"  # a state or outcome an SM101 cuts off (it stands for their SM106/SM107), drawn as unreachable
TRAP = "trap"  # SM108
UNDEFINED = "undefined"  # SM101: the edge and its dangling target
UNDESCRIBED = "undescribed"  # SM104: listed in `states`, no description
SEVERAL_INITIAL = "several_initial"  # SM103: every arrow from the start marker
NO_INITIAL = "no_initial"  # SM102: a mark of the whole graph (nothing to draw it on)
UNTAKEN = "untaken"  # field coverage (`smdl runs coverage --diagram`): no stored run took the edge's transitions

LEGEND = {
    UNREACHABLE: "unreachable (SM106, SM107)",
    TRAP: "no outcome reachable: trap (SM108)",
    UNDEFINED: "undefined target (SM101)",
    CUT_OFF: "cannot be reached because of an undefined target (SM101)",
    UNDESCRIBED: "state not described (SM104)",
    SEVERAL_INITIAL: "several initial states (SM103)",
    NO_INITIAL: "no initial state (SM102)",
}
LINT_MARKS = tuple(LEGEND)
GREYED = frozenset([UNREACHABLE, CUT_OFF])  # the marks drawn grey and dashed

_BY_CODE = {
    "SM101": UNDEFINED,
    "SM102": NO_INITIAL,
    "SM103": SEVERAL_INITIAL,
    "SM106": UNREACHABLE,
    "SM107": UNREACHABLE,
    "SM108": TRAP,
}

# Characters kept as they are in a stable id; every other one is written as `-HEX-`.
_ID_SAFE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_")


def id_part(name: str) -> str:
    """``name`` with every character outside ``[A-Za-z0-9_]`` written as ``-HEX-`` (injective).

    ``-`` is never kept, so it only opens and closes an escape: two different names never
    give the same text, and the result is a valid XML id, CSS identifier part and URL
    fragment.
    """
    if _ID_SAFE.issuperset(name):
        return name
    return "".join(ch if ch in _ID_SAFE else f"-{ord(ch):x}-" for ch in name)


def stable_id(kind: str, path) -> str:
    """The id a renderer writes for a node: ``state-PICK``, ``outcome-DONE``, ``missing-GO_HOME``.

    ``path`` is the tuple of names from the root machine down to the node (one name for a
    flat machine); parts are joined by ``.``, which :func:`id_part` never produces.
    """
    if kind == START:
        return "start"
    if len(path) == 1:
        return f"{kind}-{id_part(path[0])}"
    return f"{kind}-" + ".".join(id_part(part) for part in path)


class Node(NamedTuple):
    id: str
    name: str
    kind: str
    marks: frozenset = frozenset()
    path: tuple = ()  # names of the enclosing machines' states, for nested machines (empty: top level)
    copy: int = 0  # > 0: the N-th drawing of an outcome drawn once per incoming edge (smdl.generate.diagram.layout)
    label: str = ""  # the text drawn, when not the name (a collapsed composite); rows of an outcome map
    rows: tuple = ()  # an outcome map node (smdl.generate.diagram.compose): (port, text) per entry

    @property
    def stable_id(self) -> str:
        """Unique in a picture; a copy's is ``<outcome id>-copy<N>`` (never an id of a name: escapes are hex)."""
        base = stable_id(self.kind, (*self.path, self.name))
        return f"{base}-copy{self.copy}" if self.copy else base

    @property
    def css_class(self) -> str:
        """What every drawing of the same state or outcome shares: its id without the copy number."""
        return stable_id(self.kind, (*self.path, self.name))


class Edge(NamedTuple):
    source: str
    target: str
    labels: tuple  # outcome names, in document order
    marks: frozenset = frozenset()
    note: str = ""  # a lint note drawn on the edge instead of labels (an initial arrow of SM103)
    lhead: str = ""  # the cluster the edge enters (DOT `lhead`, composed machines)
    port: str = ""  # the port of the source node it leaves (an outcome map's entry)

    @property
    def loop(self) -> bool:
        return self.source == self.target


_NONE: frozenset = frozenset()
