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
    for node, parent in walk(method, skip_nested=False):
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
        found.certain.update(_certain_reads(method.body, names, table) & found.reads)
    return found


def _certain_reads(body, names, table) -> set:
    """Keys read outside any branch, loop body or handler, before the first statement that may return."""
    keys: set = set()
    for statement in body:
        if isinstance(statement, ast.With):
            for item in statement.items:
                keys |= _expression_reads(item.context_expr, names, table)
            keys |= _certain_reads(statement.body, names, table)
            if _leaves(statement):
                break
            continue
        if isinstance(statement, (ast.If, ast.While)):
            keys |= _expression_reads(statement.test, names, table)
        elif isinstance(statement, (ast.For, ast.AsyncFor)):
            keys |= _expression_reads(statement.iter, names, table)
        elif not isinstance(statement, (ast.Try, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Match)):
            keys |= _expression_reads(statement, names, table)
        if _leaves(statement):
            break
    return keys


def _leaves(statement) -> bool:
    return any(isinstance(n, (ast.Return, ast.Raise)) for n in ast.walk(statement))


_BRANCHING = (ast.BoolOp, ast.IfExp, ast.Lambda, ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)


def _expression_reads(node, names, table) -> set:
    keys = set()
    stack = [node]
    while stack:
        current = stack.pop()
        if isinstance(current, ast.BoolOp):
            stack.append(current.values[0])
            continue
        if isinstance(current, ast.IfExp):
            stack.append(current.test)
            continue
        if isinstance(current, _BRANCHING):
            continue
        if isinstance(current, ast.Attribute) and isinstance(current.value, ast.Name) and current.value.id in names:
            parent = table.get(id(current))
            if isinstance(current.ctx, ast.Load) and not (isinstance(parent, ast.Call) and parent.func is current):
                keys.add(current.attr)
        elif isinstance(current, ast.Subscript) and isinstance(current.value, ast.Name) and current.value.id in names:
            if isinstance(current.ctx, ast.Load) and text(current.slice) is not None:
                keys.add(text(current.slice))
        stack.extend(ast.iter_child_nodes(current))
    return keys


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
