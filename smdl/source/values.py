"""Constructor signatures and the few values a static reader can be sure of.

A value is a Python literal, or ``UNKNOWN`` when it depends on run time (a spec
argument, a computation). Binding a call to a signature follows Python's rules as far
as they can be decided without running anything; whatever cannot be decided is
``UNKNOWN``, never a guess.
"""

from __future__ import annotations

import ast

from smdl.source.project import UNKNOWN

POSITIONAL_ONLY = "positional-only"
POSITIONAL = "positional-or-keyword"
KEYWORD_ONLY = "keyword-only"

_EMPTY: dict = {"list": [], "tuple": (), "set": set(), "dict": {}, "frozenset": frozenset()}


class Param:
    __slots__ = ("name", "kind", "has_default", "default")

    def __init__(self, name, kind, has_default=False, default=UNKNOWN):
        self.name = name
        self.kind = kind
        self.has_default = has_default
        self.default = default


class Signature:
    """The parameters after ``self``, plus the names of ``*args`` and ``**kwargs`` if any."""

    __slots__ = ("params", "varargs", "varkw")

    def __init__(self, params, varargs=None, varkw=None):
        self.params = list(params)
        self.varargs = varargs
        self.varkw = varkw

    @classmethod
    def of(cls, fn: ast.FunctionDef | ast.AsyncFunctionDef):
        """The signature of a method, or None when it has no ``self`` to skip."""
        args = fn.args
        positional = [(a, POSITIONAL_ONLY) for a in args.posonlyargs] + [(a, POSITIONAL) for a in args.args]
        if not positional:
            return None
        positional = positional[1:]  # self
        defaults = [None] * (len(positional) + 1 - len(args.defaults)) + list(args.defaults)
        defaults = defaults[1:]
        params = [_param(a.arg, kind, d) for (a, kind), d in zip(positional, defaults, strict=True)]
        params += [_param(a.arg, KEYWORD_ONLY, d) for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)]
        return cls(params, args.vararg.arg if args.vararg else None, args.kwarg.arg if args.kwarg else None)

    def named(self) -> set:
        """Names a keyword argument can fill."""
        return {p.name for p in self.params if p.kind != POSITIONAL_ONLY}

    def required(self) -> list:
        return [p for p in self.params if not p.has_default]


def _param(name, kind, default_node):
    if default_node is None:
        return Param(name, kind)
    return Param(name, kind, True, evaluate(default_node, {}))


SMACH_STATE = Signature([Param(n, POSITIONAL, True, []) for n in ("outcomes", "input_keys", "output_keys", "io_keys")])
SMDL_STATE = Signature([Param("outcomes", POSITIONAL, True, None)], varkw="kwargs")
OBJECT = Signature([])


def evaluate(node, env: dict):
    """The value of ``node`` when it is a literal or names a known value, else UNKNOWN."""
    if isinstance(node, ast.Name):
        return env.get(node.id, UNKNOWN)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        if node.func.id in _EMPTY and not node.args:
            return type(_EMPTY[node.func.id])()
        if node.func.id in ("list", "tuple", "set", "frozenset") and len(node.args) == 1:
            inner = evaluate(node.args[0], env)
            return list(inner) if isinstance(inner, (list, tuple, set, frozenset)) else UNKNOWN
        return UNKNOWN
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = evaluate(node.left, env), evaluate(node.right, env)
        if isinstance(left, (list, tuple)) and isinstance(right, (list, tuple)):
            return list(left) + list(right)
        return UNKNOWN
    if isinstance(node, ast.BoolOp):  # `x or []`: the first truthy operand (`and`: the first falsy one)
        value = UNKNOWN
        for operand in node.values:
            value = evaluate(operand, env)
            if value is UNKNOWN or bool(value) == isinstance(node.op, ast.Or):
                return value
        return value
    if isinstance(node, ast.IfExp):  # `x if x else []`, `[] if x is None else x`
        test = evaluate(node.test, env)
        return UNKNOWN if test is UNKNOWN else evaluate(node.body if test else node.orelse, env)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        inner = evaluate(node.operand, env)
        return UNKNOWN if inner is UNKNOWN else not inner
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and isinstance(node.ops[0], (ast.Is, ast.IsNot)):
        left, right = evaluate(node.left, env), evaluate(node.comparators[0], env)
        if left is UNKNOWN or right is UNKNOWN or None not in (left, right):
            return UNKNOWN  # identity is certain only against None
        return (left is right) == isinstance(node.ops[0], ast.Is)
    if isinstance(node, (ast.List, ast.Tuple, ast.Set)):
        items = [evaluate(item, env) for item in node.elts]
        return UNKNOWN if any(i is UNKNOWN for i in items) or any(isinstance(e, ast.Starred) for e in node.elts) else items
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        return UNKNOWN


def strings(value):
    """``value`` as a frozenset of strings, or None when it is not a known list of strings."""
    if isinstance(value, (list, tuple, set, frozenset)) and all(isinstance(v, str) for v in value):
        return frozenset(value)
    if isinstance(value, str):
        return frozenset(value)  # SMACH's set(outcomes) of a string: its characters
    return None


def bind(signature: Signature, args, keywords, env: dict, forward: set):
    """Bind a call's arguments: ``(values by parameter, forwards **kwargs, names bound explicitly)``.

    None when the call cannot bind.

    ``forward`` holds the caller's names for its own ``**kwargs`` (a ``**kwargs`` of
    any other mapping makes the unbound parameters unknown, as does ``*args``).
    """
    values: dict = {}
    loose = False
    forwarded = False
    positional = [p for p in signature.params if p.kind != KEYWORD_ONLY]
    for index, arg in enumerate(args):
        if isinstance(arg, ast.Starred):
            loose = True
            break
        if index >= len(positional):
            if signature.varargs is None:
                return None
            continue
        values[positional[index].name] = evaluate(arg, env)
    for keyword in keywords:
        if keyword.arg is None:
            loose = True
            forwarded = forwarded or (isinstance(keyword.value, ast.Name) and keyword.value.id in forward)
            continue
        if keyword.arg in values:
            return None
        if keyword.arg not in signature.named() and signature.varkw is None:
            return None
        values[keyword.arg] = evaluate(keyword.value, env)
    explicit = set(values)
    for param in signature.params:
        if param.name not in values:
            values[param.name] = UNKNOWN if loose or not param.has_default else param.default
    return values, forwarded, explicit
