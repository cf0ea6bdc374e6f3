"""What a state class declares, read from its code: outcomes, constructor, userdata.

Every fact is either certain or ``None`` (unknown). The constructor is followed up
the base classes found under the roots, binding each ``super().__init__(...)`` call
to the base's signature, down to SMACH's ``State`` or ``smdl.State``, whose
behaviour smdl knows; a base that cannot be read makes what depends on it unknown.
"""

from __future__ import annotations

import ast

from smdl.source import values
from smdl.source.project import MISSING, SMACH, SMDL, UNKNOWN, ClassRef, Known
from smdl.source.userdata import UserdataFacts, userdata_facts
from smdl.source.uses import alias_uses, mapping_uses, parents, self_name, text, walk

_DEPTH = 20
_UNSET = values.UNKNOWN.__class__("UNSET")  # no outcomes passed along the constructor chain


class ClassFacts:
    """The facts of one class; ``None`` in a field means it cannot be known statically."""

    __slots__ = ("ref", "outcomes", "signature", "accepted", "returns", "userdata")

    def __init__(self, ref: ClassRef):
        self.ref = ref
        self.outcomes: frozenset | None = None
        self.signature: values.Signature | None = None  # of the constructor that runs
        self.accepted: frozenset | None = None  # argument names the constructor takes and reads
        self.returns: list | None = None  # (outcome, line) of each `return "literal"` in execute
        self.userdata: UserdataFacts | None = None

    @property
    def path(self) -> str:
        return self.ref.module.file.path

    @property
    def line(self) -> int:
        return self.ref.node.lineno

    @property
    def column(self) -> int:
        return self.ref.module.column(self.ref.node)


class _Init:
    """What running one constructor (with known parameter values) sets up."""

    __slots__ = ("outcomes", "outputs", "accepted")

    def __init__(self, outcomes=None, outputs=None, accepted=None):
        self.outcomes = outcomes  # frozenset, _UNSET or None
        self.outputs = outputs  # declared output keys: frozenset or None
        self.accepted = accepted


def class_facts(project, ref: ClassRef) -> ClassFacts:
    """The facts of ``ref`` (cached per run in ``project``)."""
    key = (ref.module.file.path, ref.node.lineno, ref.node.name)
    cached = project._facts.get(key)
    if cached is None:
        cached = project._facts[key] = _compute(project, ref)
    return cached


def chain(project, ref: ClassRef):
    """``(classes, end)``: ``ref`` and its bases in order, ending in a Known, None (object) or UNKNOWN."""
    classes = [ref]
    current = ref
    while True:
        node = current.node
        if node.decorator_list or node.keywords or _defines(node, "__new__", "__init_subclass__"):
            return classes, UNKNOWN
        bases = [b for b in node.bases if not (isinstance(b, ast.Name) and b.id == "object")]
        if not bases:
            return classes, None
        if len(bases) > 1 or len(classes) > _DEPTH:
            return classes, UNKNOWN
        found = project.resolve_expr(current.module, bases[0])
        if isinstance(found, Known):
            return classes, found
        if not isinstance(found, ClassRef) or any(c.node is found.node for c in classes):
            return classes, UNKNOWN
        classes.append(found)
        current = found


def _defines(node, *names):
    for item in node.body:
        if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) and item.name in names:
            return True
    return False


def method(classes, end, name):
    """``(class, FunctionDef)`` of the first definition of ``name``, Known/None at the end, or UNKNOWN."""
    for cls in classes:
        for item in cls.node.body:
            if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) and item.name == name:
                return cls, item
            if isinstance(item, (ast.Assign, ast.AnnAssign)) and name in _targets(item):
                return UNKNOWN
    return end


def _targets(item):
    targets = item.targets if isinstance(item, ast.Assign) else [item.target]
    return {t.id for t in targets if isinstance(t, ast.Name)}


def _compute(project, ref: ClassRef) -> ClassFacts:
    facts = ClassFacts(ref)
    if ref.node.decorator_list or ref.node.keywords:
        return facts  # a decorator or metaclass may replace anything
    classes, end = chain(project, ref)
    init = _effective_init(classes, end, 0)
    if init is not UNKNOWN:
        facts.signature = init[2]
        env = {p.name: values.UNKNOWN for p in init[2].params}
        result = _run_init(project, classes, end, init, env, 0)
        facts.accepted = result.accepted
        facts.outcomes = _outcomes(classes, end, result.outcomes)
        outputs = result.outputs
    else:
        outputs = None
    facts.returns = _returns(classes, end)
    facts.userdata = _userdata(classes, end, outputs)
    return facts


def _effective_init(classes, end, start):
    """``(index, FunctionDef or None, Signature)`` of the constructor that runs from ``classes[start]``."""
    for index in range(start, len(classes)):
        found = method([classes[index]], MISSING, "__init__")
        if found is UNKNOWN:
            return UNKNOWN
        if found is not MISSING:
            signature = values.Signature.of(found[1])
            return UNKNOWN if signature is None else (index, found[1], signature)
    if end is None:
        return len(classes), None, values.OBJECT
    if isinstance(end, Known):
        return len(classes), None, values.SMACH_STATE if end.kind == SMACH else values.SMDL_STATE
    return UNKNOWN


def _run_init(project, classes, end, init, env, depth) -> _Init:
    index, fn, signature = init
    if fn is None:
        return _known_init(end, env)
    if depth > _DEPTH:
        return _Init()
    calls = _parent_calls(project, classes, end, index, fn)
    table = parents(fn)
    accepted = signature.named()
    kwargs = None
    if signature.varkw is not None:
        kwargs = mapping_uses(fn, signature.varkw, [call for call, _ in calls], table)
        others = [m for c in classes for m in c.node.body if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))]
        for attr in kwargs.aliases:
            alias_uses(others, attr, kwargs)
    if kwargs is not None:
        accepted = accepted | kwargs.reads if kwargs.known else None
    if len(calls) != 1:  # no base constructor runs, or several do
        if kwargs is not None and kwargs.forwards:
            accepted = None
        return _Init(_UNSET if not calls else None, frozenset() if not calls else None, accepted)
    call, target = calls[0]
    base_init = _effective_init(classes, end, target) if target is not UNKNOWN else UNKNOWN
    explicit: set = set()
    if base_init is UNKNOWN:
        base = _Init()
    else:
        at_call = _at_call(fn, call, env, table)
        bound = values.bind(base_init[2], _call_args(call), call.keywords, at_call, {signature.varkw} if signature.varkw else set())
        if bound is None:
            base = _Init()
        else:
            base = _run_init(project, classes, end, base_init, bound[0], depth + 1)
            explicit = bound[2]
    if kwargs is not None and kwargs.forwards and accepted is not None:
        accepted = None if base.accepted is None else accepted | (base.accepted - explicit)
    return _Init(base.outcomes, base.outputs, accepted)


def _at_call(fn, call, env, table) -> dict:
    """The values of ``fn``'s names where ``call`` runs.

    ``name = value`` statements of the function's own block before the call's statement
    are followed in order (``output_keys = output_keys or []``); a name bound any other
    way (in a branch or loop, by ``+=``, ``for``, ``with``, an import, a nested
    ``nonlocal``) is unknown.
    """
    statement = call
    while table.get(id(statement)) is not fn:
        statement = table[id(statement)]
    at = next(index for index, item in enumerate(fn.body) if item is statement)
    followed = {id(item) for item in fn.body[:at] if _plain_assignment(item)}
    unknown = set()
    for node, parent in walk(fn, skip_nested=False):
        if isinstance(node, ast.Name) and not isinstance(node.ctx, ast.Load):
            if id(parent) not in followed and _top(fn, node, table) <= at:
                unknown.add(node.id)
        elif isinstance(node, (ast.Nonlocal, ast.Global)):
            unknown.update(node.names)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            unknown.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            unknown.add(node.name)
        elif isinstance(node, (ast.MatchAs, ast.MatchStar)) and node.name:
            unknown.add(node.name)
        elif isinstance(node, ast.MatchMapping) and node.rest:
            unknown.add(node.rest)
    local = dict(env)
    for item in fn.body[:at]:
        if id(item) in followed:
            name = item.targets[0].id
            local[name] = values.UNKNOWN if name in unknown else values.evaluate(item.value, local)
    for name in unknown:
        local[name] = values.UNKNOWN
    return local


def _plain_assignment(item) -> bool:
    return isinstance(item, ast.Assign) and len(item.targets) == 1 and isinstance(item.targets[0], ast.Name)


def _top(fn, node, table) -> int:
    """Index in ``fn.body`` of the statement that holds ``node`` (a nested function's: where it is defined)."""
    while table.get(id(node)) is not fn:
        node = table[id(node)]
    return next(index for index, item in enumerate(fn.body) if item is node)


def _known_init(end, env) -> _Init:
    if end is None:
        return _Init(_UNSET, frozenset(), frozenset())
    if end.kind == SMACH:
        outcomes = values.strings(env.get("outcomes"))
        outputs = values.strings(env.get("output_keys"))
        io = values.strings(env.get("io_keys"))
        outputs = outputs | io if outputs is not None and io is not None else None
        return _Init(outcomes, outputs, frozenset(values.SMACH_STATE.named()))
    given = env.get("outcomes")
    outcomes = _UNSET if given is None else values.strings(given)
    return _Init(outcomes, frozenset(), frozenset({"outcomes", "sm_id", "state_name"}))


def _call_args(call):
    """Positional arguments of a base constructor call, without the explicit ``self``."""
    if isinstance(call.func.value, ast.Call):  # super().__init__(...)
        return call.args
    return call.args[1:]


def _parent_calls(project, classes, end, index, fn):
    """``[(call, chain index of the class whose constructor it runs)]`` for each base constructor call."""
    cls = classes[index]
    found = []
    me = self_name(fn)
    for node, _ in walk(fn):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "__init__"):
            continue
        target = node.func.value
        if isinstance(target, ast.Call) and isinstance(target.func, ast.Name) and target.func.id == "super":
            plain = not target.args or (
                len(target.args) == 2 and isinstance(target.args[0], ast.Name) and target.args[0].id == cls.node.name
            )
            found.append((node, index + 1 if plain else UNKNOWN))
        elif node.args and isinstance(node.args[0], ast.Name) and node.args[0].id == me:
            found.append((node, _explicit(project, classes, end, index, target)))
    return found


def _explicit(project, classes, end, index, target):
    """Chain index of ``Base`` in ``Base.__init__(self, ...)``: a later class, or the known end."""
    resolved = project.resolve_expr(classes[index].module, target)
    if isinstance(resolved, ClassRef):
        for later in range(index + 1, len(classes)):
            if classes[later].node is resolved.node:
                return later
        return UNKNOWN
    if isinstance(resolved, Known) and isinstance(end, Known) and resolved.kind == end.kind:
        return len(classes)
    return UNKNOWN


def _outcomes(classes, end, from_init):
    """Declared outcomes: from the constructor chain, else a class attribute; extended by ``register_outcomes``."""
    if from_init is None:
        return None
    outcomes = from_init
    if outcomes is _UNSET:
        outcomes = _class_attribute(classes, end)
        if outcomes is None:
            return None
    for cls in classes:
        extra = _registered(cls)
        if extra is None:
            return None
        outcomes = outcomes | extra
    return frozenset(outcomes)


_OUTCOME_ATTRIBUTES = frozenset({"_outcomes", "outcomes", "register_outcomes"})


def _registered(cls: ClassRef):
    """The outcomes the methods of a class add with ``self.register_outcomes([...])``; None when
    they set ``self.outcomes`` by hand or register what cannot be known. Kept on the class: each
    state class of a run reads the same base classes."""
    node = cls.node
    found = getattr(node, "_smdl_registered", _UNSET)
    if found is _UNSET:
        found = node._smdl_registered = _registered_by(cls)  # type: ignore[attr-defined]
    return found


def _registered_by(cls: ClassRef):
    outcomes: frozenset = frozenset()
    for fn in cls.node.body:
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        if not cls.module.mentions(fn, "outcomes"):
            continue  # every name that matters here ends in `outcomes`
        me = self_name(fn)
        for node, parent in walk(fn, skip_nested=False):
            if not (isinstance(node, ast.Attribute) and node.attr in _OUTCOME_ATTRIBUTES):
                continue
            if not (isinstance(node.value, ast.Name) and node.value.id == me):
                continue
            if node.attr != "register_outcomes":
                if isinstance(node.ctx, (ast.Store, ast.Del)):
                    return None  # outcomes set by hand: not followed
            elif isinstance(parent, ast.Call) and parent.func is node:
                extra = values.strings(values.evaluate(parent.args[0], {})) if len(parent.args) == 1 else None
                if extra is None:
                    return None
                outcomes = outcomes | extra
    return outcomes


def _class_attribute(classes, end):
    """A class-level ``outcomes = [...]`` (smdl-style), searched up the chain; ``()`` from smdl.State."""
    for cls in classes:
        for item in cls.node.body:
            if isinstance(item, (ast.Assign, ast.AnnAssign)) and "outcomes" in _targets(item):
                return values.strings(values.evaluate(item.value, {})) if item.value is not None else None
    if isinstance(end, Known) and end.kind == SMDL:
        return frozenset()
    return None


def _methods(cls):
    return [m for m in cls.node.body if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _returns(classes, end):
    """``(outcome, line)`` of every ``return "literal"`` in the ``execute`` that runs; None when unknown."""
    found = method(classes, end, "execute")
    if found is UNKNOWN:
        return None
    if not isinstance(found, tuple):
        return []  # SMACH's or smdl's own execute: raises, returns nothing
    _, fn = found
    return [(text(node.value), node.lineno) for node, _ in walk(fn) if isinstance(node, ast.Return) and text(node.value)]


def _userdata(classes, end, outputs):
    """Userdata read and written by ``execute``; declared output keys count as (possible) writes."""
    found = method(classes, end, "execute")
    if found is UNKNOWN:
        return None
    facts = UserdataFacts()
    if isinstance(found, tuple):
        owner, fn = found
        helpers = {}
        for cls in reversed(classes):
            helpers.update({m.name: m for m in _methods(cls)})
        facts = userdata_facts(fn, helpers)
    if outputs is None:
        facts.write_all()
    else:
        for key in outputs:
            facts.write(key)
    return facts
