"""The userdata keys a state's ``execute`` reads and writes, read from its code.

Reads are what the code certainly reads (``userdata.k``, ``userdata['k']``); a key the
code first tests (``'k' in userdata``, ``userdata.get('k')``, ``hasattr``) is *guarded*
and never reported missing. Writes over-approximate: when userdata escapes the method
(passed to an unknown function, written with a computed key), the state may write
anything, so no later state is warned about.
"""

from __future__ import annotations

import ast

from smdl.source.uses import parents, self_attribute, self_name, text, walk

_QUIET = frozenset({"keys", "items", "values", "copy", "__contains__", "__iter__", "__len__"})
_DEPTH = 4  # helper methods followed at most this deep


class UserdataFacts:
    __slots__ = ("reads", "certain", "guarded", "writes")

    def __init__(self):
        self.reads: set = set()
        self.certain: set = set()  # reads that happen on every run of execute that gets that far (not in a branch)
        self.guarded: set = set()
        self.writes: set | None = set()  # None: may write any key

    def write_all(self):
        self.writes = None

    def write(self, key):
        if self.writes is not None:
            self.writes.add(key)


def userdata_facts(method, methods, depth=0, found=None):
    """Userdata use of ``method`` (a FunctionDef); ``methods`` maps names to the class's other methods."""
    found = found if found is not None else UserdataFacts()
    args = [*method.args.posonlyargs, *method.args.args]
    if len(args) < 2:
        if method.args.vararg is not None or method.args.kwarg is not None:
            found.write_all()
        return found
    names = {args[1].arg}
    table = parents(method)
    me = self_name(method)
    for node, _ in walk(method, skip_nested=False):
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Name) and node.value.id in names:
            for target in node.targets:
                if isinstance(target, ast.Name):
                    names.add(target.id)
                else:
                    found.write_all()
    for node, parent in walk(method, skip_nested=False):
        if isinstance(node, ast.Name) and node.id in names and isinstance(node.ctx, ast.Load):
            _use(node, parent, table, found, methods, me, depth)
    if depth == 0:
        found.certain.update(_certain_reads(method, names, table))
    return found


def _certain_reads(method, names, table) -> set:
    """Keys read outside any branch, loop body or handler, before the first statement that may return."""
    body = method.body
    index = {id(statement): position for position, statement in enumerate(body)}
    limit = len(body)
    for node, _ in walk(method):
        if isinstance(node, (ast.Return, ast.Raise)):
            limit = min(limit, _top(node, table, index, method))
    keys = set()
    for node, parent in walk(method):
        key = _read_key(node, parent, names)
        if key is not None and _certain(node, table, index, method, limit):
            keys.add(key)
    return keys


def _read_key(node, parent, names):
    """The key when ``node`` is a plain read ``userdata.k`` / ``userdata['k']`` (not a method call)."""
    if not (isinstance(node, (ast.Attribute, ast.Subscript)) and isinstance(node.value, ast.Name)):
        return None
    if node.value.id not in names or not isinstance(node.ctx, ast.Load):
        return None
    if isinstance(node, ast.Subscript):
        return text(node.slice)
    if isinstance(parent, ast.Call) and parent.func is node:
        return None
    return node.attr


def _top(node, table, index, method) -> int:
    while True:
        parent = table.get(id(node))
        if parent is method or parent is None:
            return index.get(id(node), len(index))
        node = parent


def _certain(node, table, index, method, limit) -> bool:
    """Whether ``node`` is evaluated on every run that reaches statement ``limit``."""
    while True:
        parent = table.get(id(node))
        if parent is None:
            return False
        if parent is method:
            return index.get(id(node), limit + 1) <= limit and not isinstance(node, ast.Try)
        if isinstance(parent, (ast.If, ast.While, ast.IfExp)) and node is not parent.test:
            return False
        if isinstance(parent, (ast.For, ast.AsyncFor)) and node is not parent.iter:
            return False
        if isinstance(parent, ast.BoolOp) and node is not parent.values[0]:
            return False
        if isinstance(parent, _BRANCHING) and not isinstance(parent, (ast.BoolOp, ast.IfExp)):
            return False
        node = parent


_BRANCHING = (
    ast.BoolOp, ast.IfExp, ast.Lambda, ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp,
    ast.Try, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.ExceptHandler, ast.Match,
)


def _use(node, parent, table, found, methods, me, depth):
    if isinstance(parent, ast.Attribute) and parent.value is node:
        call = table.get(id(parent))
        if isinstance(call, ast.Call) and call.func is parent:
            _method_call(parent.attr, call, found, table)
        elif parent.attr.startswith("_"):
            found.write_all()  # the container's internals
        elif isinstance(parent.ctx, ast.Store):
            found.write(parent.attr)
        elif isinstance(parent.ctx, ast.Load):
            found.reads.add(parent.attr)
        return
    if isinstance(parent, ast.Subscript) and parent.value is node:
        key = text(parent.slice)
        if isinstance(parent.ctx, ast.Store):
            found.write(key) if key is not None else found.write_all()
        elif isinstance(parent.ctx, ast.Load) and key is not None:
            found.reads.add(key)
        return
    if isinstance(parent, ast.Compare) and node in parent.comparators:
        key = text(parent.left)
        if key is not None:
            found.guarded.add(key)
        return
    if isinstance(parent, ast.Assign) and parent.value is node:
        return  # an alias, followed by the caller
    if isinstance(parent, ast.Call) and node in parent.args:
        _call_argument(node, parent, found, methods, me, depth)
        return
    if isinstance(parent, (ast.Expr, ast.FormattedValue, ast.JoinedStr)):
        return
    found.write_all()


def _method_call(attr, call, found, table):
    key = text(call.args[0]) if call.args else None
    test = table.get(id(call))
    if attr == "keys" and isinstance(test, ast.Compare) and call in test.comparators:
        key = text(test.left)
        if key is not None:
            found.guarded.add(key)
    elif attr == "get":
        if key is not None:
            found.guarded.add(key)
    elif attr not in _QUIET:
        found.write_all()  # update, setdefault, pop, merge...: anything may change


def _call_argument(node, call, found, methods, me, depth):
    func = call.func
    if isinstance(func, ast.Name) and func.id in ("hasattr", "getattr", "setattr") and call.args[0] is node:
        key = text(call.args[1]) if len(call.args) > 1 else None
        if func.id == "setattr":
            found.write(key) if key is not None else found.write_all()
        elif key is not None and func.id == "getattr" and len(call.args) == 2:
            found.reads.add(key)
        elif key is not None:
            found.guarded.add(key)
        return
    if isinstance(func, ast.Name) and func.id in ("len", "print", "str", "repr", "isinstance", "id", "type"):
        return
    name = self_attribute(func, me)
    helper = methods.get(name) if name is not None else None
    if helper is None or depth >= _DEPTH or call.keywords or any(isinstance(a, ast.Starred) for a in call.args):
        found.write_all()
        return
    position = call.args.index(node) + 1  # after self
    params = [*helper.args.posonlyargs, *helper.args.args]
    if position >= len(params):
        found.write_all()
        return
    inner = ast.FunctionDef(name=helper.name, args=_shifted(helper.args, position), body=helper.body, decorator_list=[])
    userdata_facts(inner, methods, depth + 1, found)


def _shifted(args, position):
    """Arguments of ``helper`` with the parameter at ``position`` moved to the userdata slot."""
    params = [*args.posonlyargs, *args.args]
    chosen = params[position]
    return ast.arguments(posonlyargs=[], args=[params[0], chosen], vararg=None, kwonlyargs=[], kw_defaults=[], kwarg=None, defaults=[])
