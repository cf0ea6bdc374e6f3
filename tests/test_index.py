"""The position index finds keys, values and headers in every TOML form."""

from __future__ import annotations

import pytest

from smdl.language.index import build
from smdl.rules.diagnostics import KEY, TABLE, VALUE

TEXT = '''#:schema ../schemas/smdl-spec.schema.json
sm_id = "x"  # trailing comment
states = [
  "A",  # a comment inside an array
  "Ünï",
]
arguments = { speed = 0.5, nested = { deep = [1, 2] } }
"quoted key" = 1
a.b.c = 2

[state_descriptions.A]
note = """
[state_descriptions.FAKE]
# not a comment, not a header
"""
literal = \'\'\'it's "raw" [x]\'\'\'
when = 1979-05-27 07:32:00Z
[[state_descriptions.A.arguments.areas]]
id = "1"
[[state_descriptions.A.arguments.areas]]
id = "2"
[state_descriptions.A.arguments.areas.sub]
q = -inf
[state_descriptions."Ünï"]
transitions = {done = "DONE"}
'''


@pytest.fixture(scope="module")
def index():
    return build(TEXT)


@pytest.mark.parametrize(
    "key, anchor, span",
    [
        (("sm_id",), KEY, (2, 1, 2, 6)),
        (("sm_id",), VALUE, (2, 9, 2, 12)),
        (("states", 1), VALUE, (5, 3, 5, 8)),
        (("states",), VALUE, (3, 10, 6, 2)),
        (("arguments", "nested", "deep", 1), VALUE, (7, 50, 7, 51)),
        (("quoted key",), KEY, (8, 1, 8, 13)),
        (("a", "b", "c"), KEY, (9, 5, 9, 6)),
        (("state_descriptions", "A"), TABLE, (11, 1, 11, 23)),
        (("state_descriptions", "A", "note"), VALUE, (12, 8, 15, 4)),
        (("state_descriptions", "A", "literal"), VALUE, (16, 11, 16, 31)),
        (("state_descriptions", "A", "when"), VALUE, (17, 8, 17, 28)),
        (("state_descriptions", "A", "arguments", "areas", 1, "id"), KEY, (21, 1, 21, 3)),
        (("state_descriptions", "A", "arguments", "areas", 1), TABLE, (20, 1, 20, 41)),
        (("state_descriptions", "A", "arguments", "areas", 1, "sub", "q"), VALUE, (23, 5, 23, 9)),
        (("state_descriptions", "Ünï", "transitions", "done"), VALUE, (25, 23, 25, 29)),
    ],
)
def test_spans(index, key, anchor, span):
    assert index.span(key, anchor) == span


def test_headers_inside_multiline_strings_are_not_tables(index):
    assert ("state_descriptions", "FAKE") not in index.headers


def test_missing_key_falls_back_to_its_table(index):
    assert index.span(("state_descriptions", "A", "state_class_name"), TABLE) == (11, 1, 11, 23)
    assert index.span(("nothing", "here"), KEY)[:2] == (1, 1)


def test_comments_are_real_comments_only(index):
    assert index.comments[2] == "# trailing comment"
    assert index.comments[4] == "# a comment inside an array"
    assert 14 not in index.comments


def test_suppression_codes():
    index = build('a = 1  # smdl: ignore[SM101, sm106]\nb = 2 # smdl: ignore\nc = 3\n')
    assert index.suppressions(1) == {"SM101", "SM106"}
    assert index.suppressions(2) == {"*"}
    assert index.suppressions(3) == frozenset()


@pytest.mark.parametrize(
    "text, key, anchor, span",
    [
        ('a = "x"\r\n[t]\r\nb = 3\r\n', ("t", "b"), VALUE, (3, 5, 3, 6)),
        ('a = "x"\r\n[t]\r\nb = 3\r\n', ("t",), TABLE, (2, 1, 2, 4)),
        ('a   =   "x"   # note\n', ("a",), VALUE, (1, 9, 1, 12)),
        ("a = 1979-05-27 07:32:00\n", ("a",), VALUE, (1, 5, 1, 24)),
        ('a = ""\nb = """\nx"""\n', ("b",), VALUE, (2, 5, 3, 5)),
        ('a = "q\\"" # c\n', ("a",), VALUE, (1, 5, 1, 10)),
        ("[a . b]\nc = 1\n", ("a", "b", "c"), KEY, (2, 1, 2, 2)),
        ("[a.b]\nc = 1", ("a", "b", "c"), VALUE, (2, 5, 2, 6)),
    ],
)
def test_fast_and_slow_statement_forms(text, key, anchor, span):
    assert build(text).span(key, anchor) == span


def test_the_line_table_is_compact():
    index = build("a = 1\n" * 1000)
    assert index._line_starts.itemsize == 8 and len(index._line_starts) == 1001
