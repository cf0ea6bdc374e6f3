"""The machine bodies a file holds, and the references each one writes.

A body is a table holding a machine: a file's root, a ``[machines.NAME]`` table, or
an inline ``machine = { ... }`` table of a state or concurrence branch. Every body is
known by its file and its key path in that file (its *prefix*); findings about it are
reported under that prefix, in that file. A body's references are its ``extends`` and
the ``machine`` values its own states and branches write (an inline machine is a body
of its own, referenced by its key path).
"""

from __future__ import annotations

ROOT_BODY = ()
_BODY_HINTS = ("sm_id", "states", "outcomes", "state_descriptions", "extends")


class Ref:
    """One reference written in a body: where it is, what it says, what it names once resolved."""

    __slots__ = ("kind", "text", "key", "site", "target", "broken")

    def __init__(self, kind, text, key, site):
        self.kind = kind  # "extends" or "machine"
        self.text = text  # the reference string, or None for an inline machine
        self.key = key  # key path of the value in the file
        self.site = site  # (state, *branch path) of a machine reference, () for extends
        self.target = None  # the Body it names, once resolved
        self.broken = False  # SM113 or SM114 was reported at it


class Body:
    """A machine body of a file; the resolver fills in its resolution."""

    __slots__ = (
        "file", "prefix", "raw", "kind", "name", "refs", "extends", "sites",
        "done", "failed", "resolution", "spec", "facts", "reachable_outcomes", "owners", "own_findings", "graph",
    )

    def __init__(self, file, prefix, raw, kind, name):
        self.file = file
        self.prefix = prefix  # key path of the body in its file
        self.raw = raw  # the body's table as parsed
        self.kind = kind  # "root", "named" or "inline"
        self.name = name  # default sm_id: the machine's or state's name (None for a root)
        self.refs: list = []
        self.extends = None  # the Ref of `extends`, if any
        self.sites: dict = {}  # (state, *branch path) -> Ref of its machine
        self.done = False
        self.failed = False  # unusable: its parent cannot be resolved (reported there)
        self.resolution = None  # smdl.language.inherit.Resolution of the body over its parent
        self.spec = None  # the unbound MachineSpec (states linked to nested bodies' specs)
        self.facts = None
        self.reachable_outcomes: frozenset = frozenset()
        self.owners: dict = {}  # state -> Body whose `machine`/`concurrence` value the state has
        self.own_findings: set = set()  # (code, key relative to the body) of its findings
        self.graph = None  # (spec checked, graph facts, findings of the graph checks by code, reachable outcomes): reused by a child of the same graph

    @property
    def label(self) -> str:
        """How a chain of references names the body: ``pick.toml``, ``pick.toml#place``."""
        base = self.file.path.replace("\\", "/").rsplit("/", 1)[-1]
        if self.kind == "named":
            return f"{base}#{self.prefix[1]}"
        if self.kind == "inline":
            inner = [str(part) for part in self.prefix if part not in ("state_descriptions", "machine", "concurrence", "branches", "machines")]
            return f"{base}: inline machine of {'/'.join(inner)}"
        return base

    def __repr__(self) -> str:
        return f"Body({self.label})"


def discover(loaded) -> dict:
    """Every body of a parsed file, by prefix (root first, then named, then inline)."""
    document = loaded.document
    bodies: dict = {}
    if not isinstance(document, dict):
        return bodies
    pending = []
    if any(key in document for key in _BODY_HINTS) or "machines" not in document:
        pending.append(Body(loaded, ROOT_BODY, document, "root", None))
    machines = document.get("machines")
    if isinstance(machines, dict):
        for machine_name, raw in machines.items():
            if isinstance(raw, dict):
                pending.append(Body(loaded, ("machines", machine_name), raw, "named", machine_name))
    while pending:
        body = pending.pop(0)
        bodies[body.prefix] = body
        pending.extend(_references(body))
    return bodies


def _references(body) -> list:
    """Fill in ``body.refs``; return the inline bodies found."""
    raw = body.raw
    inline: list = []
    extends = raw.get("extends")
    if isinstance(extends, str):
        body.extends = Ref("extends", extends, body.prefix + ("extends",), ())
        body.refs.append(body.extends)
    table = raw.get("state_descriptions")
    if not isinstance(table, dict):
        return inline
    # Breadth first, as a queue: every state in order, then the branches found, in order. A state
    # without `machine` or `concurrence` (nearly all of them) writes no reference and is passed over
    # without building its key paths.
    stack: list = [((state,), body.prefix + ("state_descriptions", state), value) for state, value in table.items()
                   if isinstance(value, dict) and ("machine" in value or "concurrence" in value)]
    while stack:
        site, key, value = stack.pop(0)
        if not isinstance(value, dict):
            continue
        machine = value.get("machine")
        if isinstance(machine, str):
            ref = Ref("machine", machine, key + ("machine",), site)
        elif isinstance(machine, dict):
            ref = Ref("machine", None, key + ("machine",), site)
            ref.target = Body(body.file, key + ("machine",), machine, "inline", site[-1])
            inline.append(ref.target)
        else:
            ref = None
        if ref is not None:
            body.refs.append(ref)
            body.sites[site] = ref
        concurrence = value.get("concurrence")
        branches = concurrence.get("branches") if isinstance(concurrence, dict) else None
        if isinstance(branches, dict):
            for branch, branch_value in branches.items():
                stack.append((site + (branch,), key + ("concurrence", "branches", branch), branch_value))
    return inline
