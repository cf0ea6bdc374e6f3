"""The TOML locator's targeted search answers exactly what the full position index answers."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import tomli
from conftest import examples

from smdl.language.dialects.toml_locator import TomlLocator
from smdl.language.index import PositionIndex
from smdl.rules.diagnostics import HEADER, KEY, TABLE, VALUE

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus"
ANCHORS = (KEY, VALUE, TABLE, HEADER)

TRICKY = '''sm_id = "x"
states = [
  "A",
  "B", # [state_descriptions.B]
]
outcomes = ["DONE"]
state_descriptions.C.state_module_name = "m"
[arguments]
list = [
  [1.5],
  [2, 3],
]
[state_descriptions.B.transitions]
done = "DONE"
[ state_descriptions . "A" ]
state_module_name = 'm' # smdl: ignore[SM004]
transitions = { done = "DONE", "odd key" = "B" }
[state_descriptions.A.arguments]
speed = 1
[state_descriptions.B]
state_class_name = "K"
[[state_descriptions.B.arguments.areas]]
id = 1
[[state_descriptions.B.arguments.areas]]
id = 2
'''


def _paths(node, prefix=()):
    """Every key path of a document, plus a missing child under every table."""
    yield prefix
    if isinstance(node, dict):
        yield prefix + ("no_such_key",)
        for key, value in node.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, prefix + (index,))


def _texts():
    yield "tricky", TRICKY
    yield "crlf", TRICKY.replace("\n", "\r\n")
    for path in sorted((ROOT / "examples").rglob("*.toml")):
        yield path.name, path.read_text(encoding="utf-8", errors="replace")
    if CORPUS.is_dir():
        for path in sorted(CORPUS.rglob("*.toml*"))[::3]:
            text = path.read_text(encoding="utf-8", errors="replace")
            try:
                tomli.loads(text)
            except tomli.TOMLDecodeError:  # the locator only serves text tomli accepted
                continue
            yield path.name, text


@pytest.mark.parametrize("name, text", list(_texts()), ids=lambda v: v if isinstance(v, str) and len(v) < 60 else "")
def test_targeted_spans_equal_full_index(name, text):
    try:
        document = tomli.loads(text)
    except tomli.TOMLDecodeError:
        pytest.skip("not TOML: the locator only serves text tomli accepted")
    full = PositionIndex(text)
    paths = list(_paths(document))
    for key in paths[:: max(1, len(paths) // 60)]:  # an even sample keeps big files fast
        for anchor in ANCHORS:
            locator = TomlLocator(text, document)  # fresh: every lookup targeted
            assert locator.span(key, anchor) == full.span(key, anchor), (name, key, anchor)


def test_targeted_search_does_not_scan_the_whole_file():
    text = TRICKY + "".join(f'[state_descriptions.S{i}]\nstate_class_name = "K"\n' for i in range(200))
    locator = TomlLocator(text, tomli.loads(text))
    assert locator.span(("state_descriptions", "B", "transitions", "done"), VALUE) == (14, 8, 14, 14)
    assert locator._full is None


def test_doubtful_texts_use_the_full_index():
    text = 'sm_id = """\n[state_descriptions.A]\n"""\n[state_descriptions.B]\nx = 1\n'
    locator = TomlLocator(text, tomli.loads(text))
    assert locator.span(("state_descriptions", "B", "x"), KEY) == (5, 1, 5, 2)
    assert locator._full is not None


def test_suppressions_equal_full_index():
    text = TRICKY + 'note = "# smdl: ignore"\nother = 1 # smdl: ignore\n'
    full = PositionIndex(text)
    locator = TomlLocator(text, tomli.loads(text))
    for line in range(1, text.count("\n") + 2):
        assert locator.suppressions(line) == full.suppressions(line), line
    assert locator._full is None


# -- random TOML: targeted answers equal full-index answers ----------------------------

from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_NAMES = st.sampled_from(["a", "b", "state_descriptions", "x-1", "true", "1", '"q k"', "'lit'", '"a.b"', "'t\tab'", '"Ü"'])
_VALUES = st.sampled_from(
    [
        "1", '"s # [a.b]"', "'[x]'", "[1, 2]", "[\n  [1.5],\n  [true],\n]", '[\n  ["a"],\n]', "{ k = 1, m = { n = 2 } }",
        "1979-05-27 07:32:00", '"""\n[a.b]\n"""', "-inf", '"e\\"s"',
    ]
)


@st.composite
def _toml_texts(draw):
    lines = []
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.sampled_from(["pair", "header", "array header"]))
        path = ".".join(draw(st.lists(_NAMES, min_size=1, max_size=3)))
        if kind == "pair":
            lines.append(f"{path} = {draw(_VALUES)}" + draw(st.sampled_from(["", "  # smdl: ignore", " # c"])))
        elif kind == "header":
            lines.append(f"[{path}]")
        else:
            lines.append(f"[[{path}]]")
    return "\n".join(lines) + "\n"


@settings(max_examples=examples(300), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(_toml_texts())
def test_targeted_equals_full_on_random_toml(text):
    try:
        document = tomli.loads(text)
    except tomli.TOMLDecodeError:
        assume(False)
        return
    full = PositionIndex(text)
    for key in _paths(document):
        for anchor in ANCHORS:
            assert TomlLocator(text, document).span(key, anchor) == full.span(key, anchor), (key, anchor)
    locator = TomlLocator(text, document)
    for line in range(1, text.count("\n") + 2):
        assert locator.suppressions(line) == full.suppressions(line), line


@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(_toml_texts())
def test_scanner_fast_paths_record_what_the_general_path_records(text):
    from unittest import mock

    import smdl.language.index as index_module

    try:
        tomli.loads(text)
    except tomli.TOMLDecodeError:
        assume(False)
        return
    fast = PositionIndex(text)
    never = re.compile("(?!)")
    with mock.patch.multiple(index_module, _SIMPLE_PAIR=never, _SIMPLE_HEADER=never, _SIMPLE_BASIC=never):
        general = PositionIndex(text)
    assert (fast.keys, fast.values, fast.headers, fast.comments) == (general.keys, general.values, general.headers, general.comments)
