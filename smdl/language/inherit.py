"""Inheritance on neutral documents: a child machine merged into its parent.

This is the resolver of mas_execution_manager's externally given parent
(``--parent FILE``), without its bugs, and the one a TOML ``extends`` can reuse
(composition design, rule R2): states merge key by key, ``remove = true`` drops one,
the order is the parent's then the child's new states, and a transition left pointing
at a removed state is SM117. It works on plain documents (dicts), knows no file
format, and reports by neutral key path; the caller locates the findings.
"""

from __future__ import annotations

from smdl.rules import RULES, define
from smdl.rules.diagnostics import ERROR, KEY, STATE, TRANSITION, VALUE, name
from smdl.rules.gates import WRONG_TYPE


def _rule(code, slug, summary, explanation):
    """Define a composition rule unless the composition stage already has."""
    return RULES.get(code) or define(code, slug, ERROR, summary, explanation)


NOT_INHERITED = _rule(
    "SM115",
    "remove-without-parent",
    "`remove` on a state the parent does not define, or without a parent",
    """
    `remove` drops a state inherited from the parent machine. The parent has no state
    of that name (often a typo), or the machine has no parent at all (in a YAML spec:
    it was validated without `--parent`), so there is nothing to remove.

    Bad:
        [state_descriptions.FIND_OBJECTS]   # the parent calls it FIND_OBJECT
        remove = true

    Good:
        [state_descriptions.FIND_OBJECT]
        remove = true
    """,
)

REMOVE_WITH_KEYS = _rule(
    "SM116",
    "removed-state-has-keys",
    "A removed state's table holds other keys",
    """
    A state marked `remove = true` is dropped whole, so any other key beside it would
    be silently ignored: it is a sign that the state was meant to be redefined instead.

    Bad:
        [state_descriptions.FIND_OBJECT]
        remove = true
        state_class_name = "LocateObject"

    Good:
        [state_descriptions.FIND_OBJECT]
        remove = true
    """,
)

DANGLING = _rule(
    "SM117",
    "transition-into-removed-state",
    "A transition leads to a state the child removed",
    """
    The child machine removes a state, but a transition (usually one inherited from
    the parent) still leads to it. The original loader did not check this, and SMACH
    failed only when the machine was started on the robot. Redefine the transition in
    the child, or keep the state.

    Bad:
        # parent: GO_TO_TABLE.succeeded = "FIND_OBJECT"
        [state_descriptions.FIND_OBJECT]
        remove = true

    Good:
        [state_descriptions.FIND_OBJECT]
        remove = true
        [state_descriptions.GO_TO_TABLE.transitions]
        succeeded = "GRASP_OBJECT"
    """,
)

FIRST = "first"  # legacy YAML: the first state in resolved order is initial (SMACH's first `add`)
MARKS = "marks"  # TOML: `initial_state` marks, the child's clearing inherited ones (R2)


class Written:
    """The neutral key paths whose value the child wrote, asked ``key in written``.

    A set, but for the states the child merges or adds: for those the child's own table is
    kept and read when asked (the state, each key it writes, each entry of its `transitions`
    and `arguments`), instead of a key path being built for each of them up front.
    """

    __slots__ = ("keys", "states")

    def __init__(self):
        self.keys: set = set()
        self.states: dict = {}  # state -> the table the child wrote for it (merged, or new)

    def add(self, key) -> None:
        self.keys.add(key)

    def update(self, keys) -> None:
        self.keys.update(keys)

    def __contains__(self, key) -> bool:
        if key in self.keys:
            return True
        if len(key) < 2 or key[0] != "state_descriptions":
            return False
        table = self.states.get(key[1])
        if table is None:
            return False
        if len(key) == 2:
            return True
        if key[2] not in table:
            return False
        if len(key) == 3:
            return True
        value = table[key[2]]
        return len(key) == 4 and key[2] in ("transitions", "arguments") and isinstance(value, dict) and key[3] in value


class Resolution:
    """A resolved machine: its neutral document, findings, and where each part came from."""

    __slots__ = ("document", "diagnostics", "removed", "dangling", "from_child", "removed_names")

    def __init__(self):
        self.document: dict = {}
        self.diagnostics: list = []
        self.removed: dict = {}  # removed state -> key path of its `remove` in the child
        self.dangling: set = set()  # transition key paths reported as SM117 (no SM101 for them)
        self.from_child = Written()  # neutral key paths whose value the child wrote
        self.removed_names: set = set()  # states dropped because `replace` named no inherited state


def merge(parent: dict, child: dict, initial: str = MARKS, inherit_id: bool = True) -> Resolution:
    """Resolve ``child`` over ``parent`` (both neutral documents, parent already resolved).

    ``inherit_id`` False: the child's ``sm_id`` is never the parent's (composition, R2).
    """
    out = Resolution()
    doc = out.document
    for key in ("sm_id", "success_outcomes"):
        if key in child:
            doc[key] = child[key]
            out.from_child.add((key,))
        elif key in parent and (inherit_id or key != "sm_id"):
            doc[key] = parent[key]
    for key in ("states", "outcomes"):
        doc[key] = _union(parent.get(key), child.get(key))
        if key in child:
            out.from_child.add((key,))
    for table in ("arguments", "parameters"):  # merged key by key, values replaced whole
        merged = _table(parent.get(table))
        merged.update(_table(child.get(table)))
        if merged or table in parent or table in child:
            doc[table] = merged
        for key in _table(child.get(table)):
            out.from_child.add((table, key))
    for key, value in child.items():  # anything else the child says (the schema judges it)
        if key not in doc and key != "state_descriptions":
            doc[key] = value
    doc["state_descriptions"] = _descriptions(parent, child, out, initial)
    if out.removed or out.removed_names:
        gone = out.removed.keys() | out.removed_names
        if isinstance(doc["states"], list):  # neither file may list states (SM003 says so)
            doc["states"] = [s for s in doc["states"] if not (isinstance(s, str) and s in gone)]
        _report_dangling(out)
    return out


def _union(first, second):
    if not isinstance(first, list) or not isinstance(second, list):
        return second if isinstance(second, list) else first if first is not None else second
    seen = set()
    merged = []
    for item in [*first, *second]:
        marker = item if isinstance(item, str) else repr(item)
        if marker not in seen:
            seen.add(marker)
            merged.append(item)
    return merged


def _table(value) -> dict:
    return dict(value) if isinstance(value, dict) else {}


def _descriptions(parent, child, out: Resolution, initial: str) -> dict:
    # The parent's state tables are shared, not copied: a table is copied when this child changes it
    # (copy on write), so the parent's document, and every sibling's, never sees the child's changes.
    states = _table(parent.get("state_descriptions"))
    own = _table(child.get("state_descriptions"))
    if initial == FIRST:  # a YAML child's first description is not its initial state: the parent's is
        own = {k: {x: y for x, y in b.items() if x != "initial_state"} if isinstance(b, dict) else b for k, b in own.items()}
        states = {state: dict(body) if isinstance(body, dict) else body for state, body in states.items()}  # marks set below
    child_marks = False
    if initial == MARKS:
        for body in own.values():  # a loop, not any() over a generator: once per state of every child
            if isinstance(body, dict) and body.get("initial_state") is True:
                child_marks = True
                break
    if child_marks:
        for state, body in states.items():
            if isinstance(body, dict) and "initial_state" in body:
                states[state] = {key: value for key, value in body.items() if key != "initial_state"}
    for state, body in own.items():
        if not isinstance(body, dict):
            states[state] = body
            continue
        if "remove" in body:
            _remove(state, body, states, out)
            continue
        if "replace" in body:
            body = _replace(state, body, states, out)
            if body is None:
                continue
        out.from_child.states[state] = body  # the state, its keys, its transitions' and arguments' entries
        merged = states.get(state)
        if not isinstance(merged, dict):
            states[state] = dict(body)
            continue
        merged = states[state] = dict(merged)  # the parent's table, or a copy already: this child's own now
        if "state_module_name" in body or "state_class_name" in body or "machine" in body or "concurrence" in body:
            _drop_other_body(merged, body)  # a body of another kind drops the parent's (none given: nothing to drop)
        for key, value in body.items():
            if (key == "transitions" or key == "arguments") and isinstance(value, dict):
                before = merged.get(key)
                merged[key] = {**before, **value} if isinstance(before, dict) else value
            else:
                merged[key] = value
    if initial == FIRST:
        bodies = [body for body in states.values() if isinstance(body, dict)]
        for body in bodies:
            body.pop("initial_state", None)
        if bodies:
            bodies[0]["initial_state"] = True
    return states


_BODY_KEYS = {"leaf": ("state_module_name", "state_class_name"), "machine": ("machine",), "concurrence": ("concurrence",)}


def _kinds(body) -> set:
    kinds = set()
    if "state_module_name" in body or "state_class_name" in body:
        kinds.add("leaf")
    if "machine" in body:
        kinds.add("machine")
    if "concurrence" in body:
        kinds.add("concurrence")
    return kinds


def _drop_other_body(merged: dict, body: dict):
    """A child that gives a body of another kind drops the parent's body (R2)."""
    given = _kinds(body)
    if given and not given & _kinds(merged):
        for kind in _kinds(merged):
            for key in _BODY_KEYS[kind]:
                merged.pop(key, None)


def _replace(state, body, states, out: Resolution):
    """``replace = true``: the child's table, without it, is the whole state (None: reported)."""
    rest = {key: value for key, value in body.items() if key != "replace"}
    if body["replace"] is not True:  # `replace = false` is the schema's SM004: merge as usual
        return rest
    path = ("state_descriptions", state)
    if state not in states:  # reported once: no findings about a state that was never meant to be new
        message = f"State {name(state)} is marked `replace`, but the parent machine has no such state"
        out.diagnostics.append(NOT_INHERITED(message, path + ("replace",), KEY, subject=(STATE, state)))
        out.from_child.update((path, path + ("replace",)))
        out.removed_names.add(state)
        return None
    out.from_child.add(path)
    out.from_child.update(path + (key,) for key in body)
    for key in ("transitions", "arguments"):
        if isinstance(rest.get(key), dict):
            out.from_child.update(path + (key, k) for k in rest[key])
    states[state] = rest
    return None


def _remove(state, body, states, out: Resolution):
    path = ("state_descriptions", state, "remove")
    out.from_child.update(("state_descriptions", state, key) for key in body)
    out.from_child.add(("state_descriptions", state))
    if body["remove"] is not True:
        message = f"`remove` of state {name(state)} must be `true`; to keep an inherited state, leave `remove` out"
        out.diagnostics.append(WRONG_TYPE(message, path, VALUE, subject=(STATE, state)))
        return
    if state not in states:
        message = f"State {name(state)} is marked `remove`, but the parent machine has no such state"
        out.diagnostics.append(NOT_INHERITED(message, path, KEY, subject=(STATE, state)))
        return
    extra = [key for key in body if key != "remove"]
    if extra:
        keys = ", ".join(f"`{key}`" for key in extra)
        message = f"State {name(state)} is removed, so its other keys ({keys}) would be ignored; remove them or drop `remove`"
        out.diagnostics.append(REMOVE_WITH_KEYS(message, ("state_descriptions", state, extra[0]), KEY, subject=(STATE, state)))
    del states[state]
    out.removed[state] = path


def _report_dangling(out: Resolution):
    for state, body in out.document["state_descriptions"].items():
        transitions = body.get("transitions") if isinstance(body, dict) else None
        if not isinstance(transitions, dict):
            continue
        for outcome, target in transitions.items():
            if isinstance(target, str) and target in out.removed:
                path = ("state_descriptions", state, "transitions", outcome)
                message = (
                    f"Transition {name(outcome)} of state {name(state)} leads to {name(target)}, "
                    "which the child machine removes; redefine the transition in the child"
                )
                out.diagnostics.append(DANGLING(message, path, VALUE, subject=(TRANSITION, state, outcome, target)))
                out.dangling.add(path)


def standalone(document: dict, hint: str = "give the parent with `--parent FILE`") -> Resolution:
    """A machine without a parent: every ``remove = true`` is SM115 and its state is dropped
    (``remove = false`` removes nothing: the state stays, the schema reports the value).

    So is every ``replace = true``, its state kept as written (composition only).
    """
    out = Resolution()
    out.document = dict(document)
    table = document.get("state_descriptions")
    if not isinstance(table, dict) or not any(isinstance(b, dict) and ("remove" in b or "replace" in b) for b in table.values()):
        return out
    kept = {}
    for state, body in table.items():
        if isinstance(body, dict) and body.get("replace") is True and "remove" not in body:
            message = f"State {name(state)} is marked `replace`, but this machine has no parent to replace it in ({hint})"
            out.diagnostics.append(NOT_INHERITED(message, ("state_descriptions", state, "replace"), KEY, subject=(STATE, state)))
            kept[state] = {k: v for k, v in body.items() if k != "replace"}
            continue
        if isinstance(body, dict) and "remove" in body and body["remove"] is not True:
            # `remove = false` removes nothing: the state stays (its value is the schema's SM004)
            kept[state] = {k: v for k, v in body.items() if k != "remove"}
            continue
        if isinstance(body, dict) and "remove" in body:
            message = f"State {name(state)} is marked `remove`, but this machine has no parent to remove it from"
            message += f" ({hint})"
            out.diagnostics.append(NOT_INHERITED(message, ("state_descriptions", state, "remove"), KEY, subject=(STATE, state)))
            out.removed[state] = ("state_descriptions", state, "remove")
            continue
        kept[state] = body
    out.document["state_descriptions"] = kept
    return out
