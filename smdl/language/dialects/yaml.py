"""The legacy YAML dialect (mas_execution_manager's list-of-wrappers form).

Read with PyYAML's composer (libyaml's when available): safe, positions from the
nodes' marks. :mod:`smdl.language.dialects.yaml_load` composes within bounds,
:mod:`smdl.language.dialects.yaml_form` turns the wrapper lists into the neutral document and,
when a finding needs a position, records where each neutral key path is written.
"""

from __future__ import annotations

import re
from bisect import bisect_right

from yaml.nodes import MappingNode, ScalarNode, SequenceNode  # type: ignore[import-untyped]

from smdl.language.detect import SPEC_KEYS
from smdl.language.dialects.base import Words, claims_yaml
from smdl.language.dialects.yaml_form import Form, Spans
from smdl.language.dialects.yaml_load import YamlProblem, compose, node_span, problem_diagnostic
from smdl.language.result import suppressed_codes
from smdl.rules.diagnostics import FILE, HEADER, KEY, TABLE, VALUE, format_key

YAML_WORDS = Words("YAML", "mapping", "list", "key", format_key)


class YamlDialect:
    """The :class:`smdl.language.dialects.Dialect` of legacy YAML specs."""

    name = "yaml"
    composes = False  # the original loaders had no nested machines: composition keys are SM005

    def __init__(self):
        self._last: tuple | None = None  # (text, root node) of the last parse, for the locator

    def claims(self, path: str) -> bool:
        return claims_yaml(path)

    def parse(self, text: str):
        """``(neutral document | None, diagnostics)``: the document as written, `remove` entries kept.

        Inheritance is not the parser's business: :mod:`smdl.validate.pipeline` resolves a spec
        read on its own (a `remove` without a parent is SM115) and :mod:`smdl.validate.parent`
        merges a child over its parent, each with :mod:`smdl.language.inherit`.
        """
        root, diagnostics = compose(text)
        if diagnostics:
            return None, diagnostics
        form = Form(text)
        try:
            document = form.document(root)
        except YamlProblem as problem:
            return None, [problem_diagnostic(problem)]
        except RecursionError:
            return None, [problem_diagnostic(YamlProblem("YAML error: values are nested too deeply to read"))]
        self._last = (text, root)
        return document, form.diagnostics

    def is_spec(self, document) -> bool:
        return isinstance(document, dict) and any(key in document for key in SPEC_KEYS)

    def locator(self, text: str, document=None) -> YamlLocator:
        root = self._last[1] if self._last is not None and self._last[0] is text else None
        return YamlLocator(text, root)

    def words(self) -> Words:
        return YAML_WORDS

    def __repr__(self) -> str:
        return "YamlDialect()"


DIALECT = YamlDialect()


class YamlLocator:
    """Spans of neutral key paths in one YAML text, found by walking its nodes again."""

    def __init__(self, text: str, root=None):
        self.text = text
        self._root = root
        self._spans: Spans | None = None
        self._scalars: list | None = None
        self._line_starts: list | None = None

    def _nodes(self):
        if self._root is None:
            self._root, problems = compose(self.text)
        return self._root

    @property
    def spans(self) -> Spans:
        if self._spans is None:
            self._spans = Spans()
            try:
                Form(self.text, self._spans).document(self._nodes())
            except (YamlProblem, RecursionError):
                pass  # keep what was recorded; lookups fall back to enclosing keys
        return self._spans

    def span(self, key, anchor: str = KEY):
        """Best span for ``anchor`` of ``key``, falling back to the nearest enclosing key."""
        key = tuple(key)
        if anchor != FILE:
            spans = self.spans
            while True:
                node = _lookup(spans, key, anchor)
                if node is not None:
                    return node_span(node)
                if not key or anchor == HEADER:
                    break
                key, anchor = key[:-1], TABLE
        return self._file_start()

    def _file_start(self):
        end = self.text.find("\n")
        first = self.text if end < 0 else self.text[:end]
        return (1, 1, 1, max(2, len(first.rstrip("\r")) + 1) if first else 1)

    def suppressions(self, line: int):
        """Codes suppressed on ``line`` by a ``# smdl: ignore[SM107]`` comment (``{"*"}``: all)."""
        if self._line_starts is None:  # computed once; empty when the text has no `smdl:` at all
            marked = "smdl:" in self.text
            self._line_starts = [0] + [m.end() for m in re.finditer("\n", self.text)] if marked else []
        if not self._line_starts or line < 1 or line > len(self._line_starts):
            return frozenset()
        start = self._line_starts[line - 1]
        end = self.text.find("\n", start)
        content = self.text[start : end if end >= 0 else len(self.text)]
        for match in re.finditer(r"(?:^|(?<=\s))#", content):
            if self._inside_scalar(start + match.start()):
                continue  # a `#` inside a quoted or block string is not a comment
            return suppressed_codes(content[match.end():])  # the one grammar, as in TOML
        return frozenset()

    def _inside_scalar(self, offset: int) -> bool:
        if self._scalars is None:
            self._scalars = sorted(_scalar_ranges(self._nodes()))
        index = bisect_right(self._scalars, (offset, float("inf"))) - 1
        return index >= 0 and self._scalars[index][0] <= offset < self._scalars[index][1]


def _lookup(spans: Spans, key, anchor):
    order: tuple
    if anchor == VALUE:
        order = (spans.values, spans.keys, spans.tables)
    elif anchor in (TABLE, HEADER):
        order = (spans.tables, spans.keys)
    else:
        order = (spans.keys, spans.tables)
    for table in order:
        node = table.get(key)
        if node is not None:
            return node
    return None


def _scalar_ranges(root):
    """Character ranges of every scalar (for telling comments from `#` in strings)."""
    stack = [root] if root is not None else []
    seen = set()
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, ScalarNode):
            yield (node.start_mark.index, node.end_mark.index)
        elif isinstance(node, SequenceNode):
            stack.extend(node.value)
        elif isinstance(node, MappingNode):
            for key_node, value_node in node.value:
                stack.extend((key_node, value_node))
