"""Resolve one body: merge it over its parent, build its spec, link its composites, check it.

Called by :mod:`smdl.compose.resolve` in dependency order, so the parent and every
nested body are already resolved. Findings are made with keys relative to the body;
:mod:`smdl.compose.place` puts them into the right file.
"""

from __future__ import annotations

from smdl.language import inherit, model
from smdl.language.model import CONCURRENCE, LEAF, MACHINE
from smdl.language.schema import MISSING_KEY
from smdl.rules.diagnostics import name

_SCHEMA_CODES = ("SM003", "SM004", "SM005")


def resolve_body(body) -> list:
    """Resolve and check ``body``; its findings (keys relative to the body), or [] when it failed."""
    parent = body.extends.target if body.extends is not None else None
    if body.extends is not None:
        if body.extends.broken or parent is None or parent.failed or parent.resolution is None:
            body.failed = True  # the root cause (SM113/SM114, or the parent's own) is reported elsewhere
            return []
        resolution = inherit.merge(parent.resolution.document, body.raw, inherit.MARKS, inherit_id=False)
        resolution.diagnostics = [d for d in resolution.diagnostics if d.code != "SM004"]  # the schema's
    else:
        resolution = inherit.standalone(body.raw, "add `extends` to name the parent")
        resolution.diagnostics = [d for d in resolution.diagnostics if _value_is_true(body.raw, d.key)]
        if resolution.removed and isinstance(resolution.document.get("states"), list):  # SM115 only, no SM104
            resolution.document["states"] = [s for s in resolution.document["states"] if s not in resolution.removed]
    document = resolution.document
    document.pop("machines", None)
    document.pop("extends", None)
    if "sm_id" not in body.raw and body.name is not None:
        document["sm_id"] = body.name  # never inherited; a named or inline machine's name
    body.resolution = resolution
    incomplete = _incomplete(body.raw, parent.resolution.document) if parent is not None else []
    # SM115-SM117 leave the rest of the machine sound: they do not make checks skip it
    spec = model.build(document, [*_schema_share(body), *incomplete], _inherited_leaves(body.raw, parent) if parent is not None else None)
    found = [*resolution.diagnostics, *incomplete]
    spec.source_path = body.file.path
    body.spec = spec
    _link(body, spec, parent)
    found.extend(_check(body, spec, parent))
    found = [d for d in found if not (d.code == "SM101" and d.key in resolution.dangling)]
    return found


def _inherited_leaves(raw, parent) -> dict:
    """The parent's leaf states whose merged table is the parent's but for `arguments` (see model.build)."""
    written = raw.get("state_descriptions")
    written = written if isinstance(written, dict) else {}
    tables = parent.resolution.document.get("state_descriptions")
    tables = tables if isinstance(tables, dict) else {}
    found = {}
    for state_name, state in parent.spec.descriptions.items():
        if state.kind != LEAF or not isinstance(tables.get(state_name), dict):
            continue
        own = written.get(state_name)
        if own is None or (isinstance(own, dict) and own.keys() <= _ARGUMENTS_ONLY):
            found[state_name] = state
    return found


_ARGUMENTS_ONLY = frozenset(("arguments",))
# The keys that can make a state the child writes need keys of its own (see `_incomplete`).
_WHOLE_KEYS = frozenset(("state_module_name", "state_class_name", "machine", "concurrence", "remove", "replace"))


def _value_is_true(raw, key) -> bool:
    """SM115 only for `remove = true`/`replace = true`: another value is the schema's SM004."""
    value = raw
    for part in key:
        value = value.get(part) if isinstance(value, dict) else None
    return value is True


def _schema_share(body) -> list:
    """The file's schema findings inside this body and not inside a body nested in it (relative keys)."""
    prefixes = [p for p in body.file.bodies if len(p) > len(body.prefix) and p[: len(body.prefix)] == body.prefix]
    size = len(body.prefix)
    share = []
    for diagnostic in body.file.diagnostics:
        key = diagnostic.key
        if diagnostic.code not in _SCHEMA_CODES or key[:size] != body.prefix:
            continue
        if any(key[: len(p)] == p for p in prefixes):
            continue
        share.append(diagnostic._replace(key=key[size:]))
    return share


def _incomplete(raw, parent_document) -> list:
    """SM003 for the states a child writes whole: new ones, `replace = true`, or of another body kind."""
    own = raw.get("state_descriptions")
    inherited = parent_document.get("state_descriptions")
    inherited = inherited if isinstance(inherited, dict) else {}
    found = []
    for state, table in (own.items() if isinstance(own, dict) else ()):
        if isinstance(table, dict) and isinstance(inherited.get(state), dict) and table.keys().isdisjoint(_WHOLE_KEYS):
            continue  # an inherited state the child only changes (arguments, transitions): merged, complete
        if not isinstance(table, dict) or "remove" in table or (table.get("replace") is True and not isinstance(inherited.get(state), dict)):
            continue
        before = inherited.get(state)
        kinds = model.body_kinds(table)
        if len(kinds) > 1:
            continue  # several bodies: SM118 is the root cause
        whole = not isinstance(before, dict) or table.get("replace") is True
        changed = isinstance(before, dict) and kinds and not set(kinds) & set(model.body_kinds(before))
        if not (whole or changed):
            continue
        path = ("state_descriptions", state)
        missing = []
        if not kinds:
            what = "new" if not isinstance(before, dict) else "replaced"
            message = (
                f"State {name(state)} is {what} in this machine, so it needs a body: "
                "`state_module_name` and `state_class_name`, a `machine` or a `concurrence`"
            )
            found.append(MISSING_KEY(message, path + ("state_module_name",), "table"))
        elif LEAF in kinds:
            missing = [k for k in ("state_module_name", "state_class_name") if k not in table]
        if whole and "transitions" not in table:
            missing.append("transitions")
        for key in missing:
            found.append(MISSING_KEY(f"Missing required key `{key}` in table `state_descriptions.{state}`", path + (key,), "table"))
    return found


# -- linking composites ------------------------------------------------------------------


def _link(body, spec, parent):
    written = body.resolution.from_child
    for state_name, state in spec.descriptions.items():
        if state.kind == LEAF:
            continue
        path = ("state_descriptions", state_name)
        if parent is None or path + (state.kind,) in written:
            owner = body
        else:
            owner = parent.owners.get(state_name, parent)
        body.owners[state_name] = owner
        _attach(state, owner, (state_name,))


def _attach(state, owner, site):
    """Link a composite state (or branch) to the spec it runs; its possible outcomes."""
    if state.kind == MACHINE:
        ref = owner.sites.get(site)
        target = None if ref is None or ref.broken else ref.target
        if target is None or target.failed or target.spec is None:
            state.machine, state.possible = None, None  # unresolved: reported at the reference
            return
        state.machine = target.spec
        # a transition for a name that is no outcome at all is SM120's: no unreachability behind it
        state.possible = target.reachable_outcomes | {o for o in state.transitions if o not in target.spec.outcomes}
    elif state.kind == CONCURRENCE:
        for branch_name, branch in state.concurrence.branches.items():
            _attach(branch, owner, site + (branch_name,))
        possible = concurrence_outcomes(state.concurrence)
        if possible is not None:
            possible = possible | {o for o in state.transitions if o not in state.concurrence.outcomes}
        state.possible = possible


def branch_can_end(branch) -> bool:
    return branch.possible is None or len(branch.possible) > 0


def satisfiable(entry, branches) -> bool:
    """Whether an outcome-map entry can be satisfied, given what each branch can return.

    A malformed entry (SM125, SM126) counts as satisfiable: its finding is the root cause.
    """
    from smdl.checks.concurrence import branch_outcomes

    if not entry:
        return True
    for branch_name, outcomes in entry.items():
        branch = branches.get(branch_name)
        if branch is None or not outcomes:
            return True
        declared = branch_outcomes(branch)
        if declared is not None and not set(outcomes) <= set(declared):
            return True
    for branch_name, outcomes in entry.items():
        possible = branches[branch_name].possible
        if possible is not None and not set(outcomes) & possible:
            return False
    return True


def concurrence_outcomes(concurrence):
    """The outcomes a concurrence can end with (R5), or None when that cannot be known."""
    branches = concurrence.branches
    if not branches or not concurrence.default_outcome:
        return None
    every_branch_ends = all(branch_can_end(b) for b in branches.values())
    if concurrence.preempt == "never" and not every_branch_ends:
        return frozenset()
    possible = {o for o, entry in concurrence.outcome_map.items() if satisfiable(entry, branches)}
    if every_branch_ends:
        possible.add(concurrence.default_outcome)
    return frozenset(possible)


# -- checks --------------------------------------------------------------------------------


# The checks that read only a machine's graph: its names, each state's name, initial mark,
# transitions and possible outcomes, and which parts are sound (what `_same_graph` compares).
_GRAPH_MODULES = frozenset(("smdl.checks.transitions", "smdl.checks.initial", "smdl.checks.names", "smdl.checks.reachability"))


def _same_graph(spec, other) -> bool:
    """Whether a graph check reads the same of ``spec`` as of ``other``: names, soundness, and per state
    (in order) its name, initial mark, transitions (in order) and possible outcomes. Then the findings
    are equal (same run, same shown codes). Compared in place: a child's inherited states share the
    parent's transitions tables, so most compare by identity."""
    if (spec.states != other.states or spec.outcomes != other.outcomes or spec.success_outcomes != other.success_outcomes
            or spec.unsound != other.unsound or len(spec.descriptions) != len(other.descriptions)):
        return False
    for (name_, state), (other_name, other_state) in zip(spec.descriptions.items(), other.descriptions.items(), strict=True):
        if name_ != other_name or state.initial != other_state.initial or state.possible != other_state.possible:
            return False
        mine, theirs = state.transitions, other_state.transitions
        if mine is not theirs and (mine != theirs or list(mine) != list(theirs)):
            return False
    return True


def _check(body, spec, parent=None) -> list:
    from smdl.checks.graph import GraphFacts
    from smdl.compose.causes import explain
    from smdl.rules import RULES

    inherited = parent.graph if parent is not None and parent.graph is not None and _same_graph(spec, parent.graph[0]) else None
    if inherited is not None:  # a child that changed no part of the graph (only arguments, say): the parent's results
        _, facts, graph_found, reachable = inherited
    else:
        facts, graph_found, reachable = GraphFacts(spec), {}, None
    body.facts = facts
    found = []
    for code in sorted(RULES):
        rule = RULES[code]
        if rule.check is None or not spec.sound(*rule.needs):
            continue
        if rule.check.__module__ not in _GRAPH_MODULES:
            found.extend(rule.check(spec, facts))
        elif inherited is not None:
            found.extend(graph_found.get(code, ()))
        else:
            graph_found[code] = list(rule.check(spec, facts))
            found.extend(graph_found[code])
    body.reachable_outcomes = reachable if reachable is not None else _reachable_outcomes(spec, facts)
    body.graph = (spec, facts, graph_found, body.reachable_outcomes)
    return explain(found, body, spec, facts)


def _reachable_outcomes(spec, facts) -> frozenset:
    seen = facts.reachable if spec.sound(model.NAMES, model.DESCRIPTIONS, model.INITIAL, model.GRAPH) else None
    if seen is None:
        return frozenset(spec.outcomes)  # unknown: assume every declared outcome (no cascades)
    targets = facts.outcome_targets
    found: set = set()
    for state in seen:  # only states with a transition to an outcome are in `targets`
        if state in targets:
            found.update(targets[state])
    return frozenset(found)
