"""How a function uses one of its names: the keys read from ``**kwargs`` or from userdata.

Both readers walk a function body with each node's parent at hand and sort every use
of the name into a few patterns they understand; any other use makes the answer
unknown rather than guessed.
"""

from __future__ import annotations

import ast
from ast import AST

_NESTED = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)
# Fields whose nodes no reader looks at: a name's load/store context and the operators, each
# a node of its own (shared ones, in CPython) below nearly every expression.
_UNREAD = frozenset({"ctx", "op", "ops"})
_FIELDS: dict = {}  # node class -> the fields walked


def walk(node, skip_nested=True):
    """Every node below ``node`` as ``(node, parent)``; nested functions and classes are skipped.

    One traversal per node, kept on it: the readers walk the same methods many times
    (each state class of a run walks its base classes too). The order is that of a
    depth-first walk taking the last child first; each pair is one tuple, shared by both
    lists (the parsed modules are most of what a cold ``--source`` run allocates).
    Contexts and operators (``ast.Load``, ``ast.Add``...) are not walked: no reader
    looks for them, they are read through their parent (``node.ctx``, ``node.ops``).
    """
    found = getattr(node, "_smdl_walk_all", None)
    if found is None:
        found = []
        outer = []
        stack: list = []
        pop, push, keep, keep_outer = stack.pop, stack.append, found.append, outer.append
        child, nested = node, False
        while True:
            fields = _FIELDS.get(child.__class__)
            if fields is None:
                fields = _FIELDS[child.__class__] = tuple(f for f in child._fields if f not in _UNREAD)
            for field in fields:  # ast.iter_child_nodes, without its two generators
                value = getattr(child, field, None)
                if isinstance(value, list):
                    for item in value:
                        if isinstance(item, AST):
                            push((item, child, nested))
                elif isinstance(value, AST):
                    push((value, child, nested))
            if not stack:
                break
            child, parent, nested = pop()
            pair = (child, parent)
            keep(pair)
            if not nested:
                keep_outer(pair)
                nested = isinstance(child, _NESTED)
        node._smdl_walk_all = found
        node._smdl_walk_outer = outer
    return node._smdl_walk_outer if skip_nested else found


def parents(fn):
    """``{id(node): parent}`` for every node of ``fn`` (nested functions included), kept on ``fn``."""
    table = getattr(fn, "_smdl_parents", None)
    if table is None:
        table = {id(child): parent for child, parent in walk(fn, skip_nested=False)}
        fn._smdl_parents = table
    return table


def text(node):
    """A string constant's value, else None."""
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def self_attribute(node, self_name):
    """``attr`` when ``node`` is ``self.attr``, else None."""
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == self_name:
        return node.attr
    return None


def self_name(fn):
    args = [*fn.args.posonlyargs, *fn.args.args]
    return args[0].arg if args else None


class Mapping:
    """Keys read from a mapping name (``kwargs``): ``get``/``pop``/``setdefault``, ``[k]``, ``k in``."""

    _READS = ("get", "pop", "setdefault", "__getitem__", "__contains__")
    _HARMLESS = ("keys", "items", "values", "copy")

    def __init__(self):
        self.reads: set = set()
        self.known = True
        self.aliases: set = set()  # self attributes the mapping is stored in
        self.forwards: list = []  # Call nodes that get the mapping as **name

    def use(self, node, parent, table):
        """Classify one load of the name (``node``, whose parent is ``parent``)."""
        if isinstance(parent, ast.Attribute) and parent.value is node:
            call = table.get(id(parent))
            if isinstance(call, ast.Call) and call.func is parent and parent.attr in self._READS:
                key = text(call.args[0]) if call.args else None
                if key is None:
                    self.known = False
                else:
                    self.reads.add(key)
                return
            self.known = False
        elif isinstance(parent, ast.Subscript) and parent.value is node:
            key = text(parent.slice)
            if key is None or not isinstance(parent.ctx, ast.Load):
                self.known = False
            else:
                self.reads.add(key)
        elif isinstance(parent, ast.Compare) and node in parent.comparators and len(parent.ops) == 1:
            key = text(parent.left)
            if key is None or not isinstance(parent.ops[0], (ast.In, ast.NotIn)):
                self.known = False
            else:
                self.reads.add(key)
        elif isinstance(parent, ast.keyword) and parent.arg is None:
            self.forwards.append(table.get(id(parent)))
        else:
            self.known = False


def mapping_uses(fn, name, parent_calls, table=None):
    """How ``fn`` uses its ``**name``: a :class:`Mapping` (``forwards`` outside ``parent_calls`` make it unknown)."""
    table = table if table is not None else parents(fn)
    found = Mapping()
    names = {name}
    me = self_name(fn)
    for node, _ in walk(fn, skip_nested=False):
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Name) and node.value.id in names:
            for target in node.targets:
                attr = self_attribute(target, me)
                if attr is not None:
                    found.aliases.add(attr)
                elif isinstance(target, ast.Name):
                    names.add(target.id)
                else:
                    found.known = False
    for node, parent in walk(fn, skip_nested=False):
        if isinstance(node, ast.Name) and node.id in names:
            if isinstance(node.ctx, ast.Store):
                if not isinstance(parent, ast.Assign) or parent.value is node:
                    found.known = False
                continue
            if isinstance(parent, ast.Assign) and parent.value is node:
                continue  # an alias, followed above
            found.use(node, parent, table)
    if any(call not in parent_calls for call in found.forwards):
        found.known = False
    return found


def alias_uses(methods, attr, found: Mapping):
    """Add the uses of ``self.<attr>`` (a stored ``**kwargs``) in ``methods`` to ``found``."""
    for fn in methods:
        me = self_name(fn)
        table = parents(fn)
        for node, parent in walk(fn, skip_nested=False):
            if self_attribute(node, me) == attr and isinstance(node, ast.Attribute):
                if isinstance(node.ctx, ast.Store):
                    if not (isinstance(parent, ast.Assign) and isinstance(parent.value, ast.Name)):
                        found.known = False
                    continue
                if isinstance(parent, ast.keyword) and parent.arg is None:
                    found.known = False
                    continue
                found.use(node, parent, table)
