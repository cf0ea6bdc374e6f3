"""Legacy YAML, step 1: compose the text into PyYAML nodes, safely and within bounds.

Positions come from the nodes' own marks (PyYAML's composer, libyaml's when the
machine has it), so no second scanner is needed. Nothing is ever constructed from a
tag: values are built here from the plain YAML types only, and every problem of the
text (syntax, a second document, a duplicate key, a tag, an alias bomb, a huge file)
is an SM002 diagnostic at the parser's position, never an exception.
"""

from __future__ import annotations

import re
from bisect import bisect_right

import yaml  # type: ignore[import-untyped]
from yaml.constructor import SafeConstructor  # type: ignore[import-untyped]
from yaml.error import Mark  # type: ignore[import-untyped]
from yaml.nodes import MappingNode, ScalarNode, SequenceNode  # type: ignore[import-untyped]

from smdl.rules.diagnostics import FILE, VALUE
from smdl.rules.gates import SYNTAX

LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when installed: same nodes, faster
C_LOADER = LOADER is not yaml.SafeLoader

MAX_BYTES = 16 * 1024 * 1024  # a composed node tree costs ~30x its text; refuse beyond this
ALIAS_BUDGET = 10_000  # nodes an alias may add beyond the text's own size (billion laughs)

_TAG = "tag:yaml.org,2002:"
_STR_TAG = _TAG + "str"
_MERGE_TAG = _TAG + "merge"
_PLAIN = {_TAG + t for t in ("null", "bool", "int", "float", "str", "timestamp", "seq", "map")}
_constructor = SafeConstructor()
_SCALARS = {
    _TAG + "null": _constructor.construct_yaml_null,
    _TAG + "bool": _constructor.construct_yaml_bool,
    _TAG + "int": _constructor.construct_yaml_int,
    _TAG + "float": _constructor.construct_yaml_float,
    _TAG + "timestamp": _constructor.construct_yaml_timestamp,
}


class YamlProblem(Exception):
    """A reason the text cannot be read, with the node or mark it concerns."""

    def __init__(self, message: str, mark=None, end=None):
        super().__init__(message)
        self.message = message
        self.mark = mark
        self.end = end


def compose(text: str):
    """The root node of ``text`` (None for an empty document): ``(node, diagnostics)``."""
    if len(text) > MAX_BYTES:
        size = len(text) / 1024 / 1024  # characters: no second copy of a huge text
        message = (
            f"YAML file is too large to read safely ({size:.0f} MB; the limit is {MAX_BYTES // 1024 // 1024} MB); "
            "split the machine or convert it to TOML with a streaming tool"
        )
        return None, [SYNTAX(message, anchor=FILE, position=(1, 1, 1, 1))]
    try:
        root = yaml.compose(text, Loader=LOADER)
    except yaml.MarkedYAMLError as exc:
        if _OTHER_BREAKS.search(text):
            fix = _renumbering(text)
            exc.problem_mark, exc.context_mark = fix(exc.problem_mark), fix(exc.context_mark)
        return None, [_syntax_diagnostic(exc, text)]
    except yaml.YAMLError as exc:  # a reader error (a character YAML forbids) or similar
        return None, [SYNTAX(f"YAML syntax error: {_clean(str(exc))}", anchor=FILE, position=_reader_position(exc, text))]
    except RecursionError:
        return None, [SYNTAX("YAML syntax error: nested too deeply to read", anchor=FILE, position=(1, 1, 1, 1))]
    if root is not None and _OTHER_BREAKS.search(text):
        fix = _renumbering(text)
        for node in _nodes(root):
            node.start_mark, node.end_mark = fix(node.start_mark), fix(node.end_mark)
    tagged = _refused_tag_node(root)
    if tagged is not None:
        return None, [problem_diagnostic(refused_tag(tagged))]
    return root, []


# YAML ends a line at U+0085, U+2028 and U+2029 too; editors, the Language Server Protocol
# and the rest of smdl do not (they end lines at LF, CRLF or CR only), so marks after one
# of them are counted again from the text.
_OTHER_BREAKS = re.compile("[\x85\u2028\u2029]")
_BREAKS = re.compile("\r\n?|\n")


def _renumbering(text: str):
    """A function giving a mark again with ``line`` and ``column`` counted from its character
    ``index`` by ``_BREAKS`` (libyaml's marks are read-only: a new mark is made)."""
    starts = [0] + [match.end() for match in _BREAKS.finditer(text)]

    def fix(mark):
        if mark is None or getattr(mark, "index", None) is None:
            return mark
        line = bisect_right(starts, mark.index) - 1
        return Mark(mark.name, mark.index, line, mark.index - starts[line], None, None)

    return fix


def _nodes(root):
    """Every node under ``root`` once (aliases share nodes), without recursion."""
    stack, seen = [root], set()
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        yield node
        if isinstance(node, SequenceNode):
            stack.extend(reversed(node.value))
        elif isinstance(node, MappingNode):
            for key_node, value_node in reversed(node.value):
                stack.extend((value_node, key_node))


_COLLECTION_TAGS = {SequenceNode: _TAG + "seq", MappingNode: _TAG + "map"}


def _refused_tag_node(root):
    """The first node (in text order) whose tag names no plain type: on a scalar, a list,
    a mapping or the document itself (`!!python/object/apply:` on a mapping), else None."""
    if root is None:
        return None
    for node in _nodes(root):
        if isinstance(node, ScalarNode):
            if node.tag != _STR_TAG and node.tag not in _SCALARS and node.tag != _MERGE_TAG:
                return node
        elif node.tag != _COLLECTION_TAGS.get(type(node)):
            return node
    return None


def _syntax_diagnostic(exc, text: str):
    mark = exc.problem_mark or exc.context_mark
    problem = exc.problem or exc.context or "cannot be read"
    if isinstance(exc, yaml.composer.ComposerError) and "another document" in problem:
        message = "YAML error: a spec file holds one YAML document, but a second one starts here (`---`)"
    else:
        message = f"YAML syntax error: {_clean(problem)}"
        if exc.context and exc.problem and exc.context != exc.problem:
            message += f" ({_clean(exc.context)})"
        if mark is not None and _char_at(text, mark) == "\t":
            message += "; YAML does not allow tabs for indentation: use spaces"
    return SYNTAX(message, anchor=VALUE, position=_mark_span(mark, text))


def _char_at(text: str, mark) -> str:
    index = getattr(mark, "index", None)
    return text[index] if index is not None and 0 <= index < len(text) else ""


def _clean(message: str) -> str:
    message = " ".join(message.split()).rstrip(".")
    return message.replace("'\\t'", "a tab")


def _reader_position(exc, text: str):
    position = getattr(exc, "position", None)
    if position is None:
        return (1, 1, 1, 1)
    return point(text, position)


def point(text: str, offset: int):
    """Span of the character at ``offset`` (lines as ``_BREAKS`` ends them)."""
    offset = max(0, min(offset, len(text)))
    starts = [0] + [match.end() for match in _BREAKS.finditer(text, 0, offset)]
    line = bisect_right(starts, offset)
    column = offset - starts[line - 1] + 1
    return (line, column, line, column + 1)


def _mark_span(mark, text: str):
    if mark is None:
        return (1, 1, 1, 1)
    line, column = mark.line + 1, mark.column + 1
    return (line, column, line, column + 1)


def node_span(node, end_node=None):
    """``(line, column, end_line, end_column)`` of a node (1-based, end exclusive)."""
    start = node.start_mark
    end = (end_node or node).end_mark
    return (start.line + 1, start.column + 1, end.line + 1, end.column + 1)


class Builder:
    """Turns nodes into plain Python values, refusing tags and bounding alias expansion.

    Aliases are shared nodes in the composed tree; expanding them is where a
    "billion laughs" document explodes. Every node built is counted, and a document
    may not build more nodes than its text has characters (plus a small budget):
    without aliases that is impossible to exceed, so only alias bombs are refused.
    """

    def __init__(self, text: str):
        self.budget = len(text) + ALIAS_BUDGET
        self.built = 0

    def value(self, node):
        """The Python value of ``node`` (raises :class:`YamlProblem`)."""
        self.built += 1
        if self.built > self.budget:
            raise YamlProblem(
                "YAML error: aliases expand to more values than the file holds (an alias bomb?); "
                "write the values out instead of repeating `*alias` references",
                node.start_mark,
                node.end_mark,
            )
        tag = node.tag
        if isinstance(node, ScalarNode):
            if tag == _TAG + "str":
                return node.value
            build = _SCALARS.get(tag)
            if build is None:
                raise refused_tag(node)
            try:
                return build(node)
            except Exception as exc:  # noqa: BLE001 -- `2024-02-30`, `!!int x`, 5,000 digits: the text is at fault
                raise unreadable_scalar(node, exc) from None
        if tag not in _PLAIN:
            raise refused_tag(node)
        if isinstance(node, SequenceNode):
            return [self.value(item) for item in node.value]
        return self.mapping(node)

    def mapping(self, node: MappingNode) -> dict:
        out: dict = {}
        for key_node, value_node in node.value:
            key = self.key(key_node)
            if key in out:
                raise duplicate_key(key_node, key)
            out[key] = self.value(value_node)
        return out

    def key(self, node) -> str:
        """A mapping key: text only (TOML and the loader's kwargs need strings)."""
        if node.tag == _STR_TAG and isinstance(node, ScalarNode):
            self.built += 1
            return node.value
        if isinstance(node, ScalarNode) and node.tag == _TAG + "merge":
            raise YamlProblem("YAML error: merge keys (`<<`) are not supported; write the keys out", node.start_mark, node.end_mark)
        value = self.value(node)
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise YamlProblem(f"YAML error: a mapping key must be text, not {_kind(value)}", node.start_mark, node.end_mark)
        return str(value) if not isinstance(value, str) else value


_WHAT = {"null": "null", "bool": "a boolean", "int": "an integer", "float": "a number", "timestamp": "a date or time"}


def unreadable_scalar(node, exc: Exception) -> YamlProblem:
    """SM002 for a scalar whose type YAML resolves (or a tag names) but whose value cannot be built."""
    import sys

    what = _WHAT.get(node.tag.replace(_TAG, ""), "a value")
    shown = node.value if len(node.value) <= 40 else node.value[:37] + "..."
    reason = str(exc) if isinstance(exc, ValueError) else ""
    if "digits" in reason:
        reason = f"it has more than {getattr(sys, 'get_int_max_str_digits', lambda: 4300)()} digits"
    reason = reason.rstrip(".")
    because = f" ({reason})" if reason else ""
    return YamlProblem(
        f"YAML error: `{shown}` reads as {what} but is not a valid one{because}; "
        f"quote it (`'{shown}'`) if it is meant as text",
        node.start_mark,
        node.end_mark,
    )


def refused_tag(node) -> YamlProblem:
    tag = node.tag.replace(_TAG, "!!")
    return YamlProblem(
        f"YAML error: the tag `{tag}` is not allowed: a spec holds plain values only "
        "(strings, numbers, booleans, null, lists and mappings), nothing is ever constructed",
        node.start_mark,
        node.end_mark,
    )


def duplicate_key(node, key) -> YamlProblem:
    from smdl.rules.diagnostics import name

    return YamlProblem(
        f"YAML error: key {name(key)} is given twice in this mapping (YAML forbids it; the old loader kept the last)",
        node.start_mark,
        node.end_mark,
    )


def problem_diagnostic(problem: YamlProblem):
    """SM002 at the node a :class:`YamlProblem` names."""
    if problem.mark is None:
        return SYNTAX(problem.message, anchor=FILE, position=(1, 1, 1, 1))
    start, end = problem.mark, problem.end or problem.mark
    position = (start.line + 1, start.column + 1, end.line + 1, max(end.column + 1, start.column + 2) if end.line == start.line else end.column + 1)
    return SYNTAX(problem.message, anchor=VALUE, position=position)


def _kind(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return f"a {type(value).__name__}"
