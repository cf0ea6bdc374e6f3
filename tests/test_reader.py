"""The reader port: dialect choice, crash-free locating, linear string scanning, wording."""

from __future__ import annotations

import tracemalloc

import pytest
from conftest import EXAMPLES, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.language import dialects, schema
from smdl.language.dialects.toml import SPEC_KEYS, TOML
from smdl.language.index import PositionIndex
from smdl.rules import all_rules
from smdl.validate.pipeline import validate_path, validate_text

KNOWN_CODES = {rule.code for rule in all_rules()}
POSTER = (EXAMPLES / "pick_and_place.toml").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "path, claimed",
    [
        ("spec.toml", True),
        ("dir/nav.toml.hbrs", True),
        ("nav.toml.c022", True),
        ("spec.yaml", False),
        ("spec.yml", False),
        ("notes.txt", False),
        ("<stdin>", False),
    ],
)
def test_toml_claims_by_file_name(path, claimed):
    assert (dialects.for_path(path) is TOML) == claimed


def test_unclaimed_names_default_to_toml():
    assert dialects.choose("<stdin>") is TOML
    assert dialects.choose("x.yaml", TOML) is TOML


@pytest.mark.parametrize(
    "document, spec",
    [({"sm_id": "x"}, True), ({"states": []}, True), ({"state_descriptions": {}}, True), ({"package": {}}, False), ({}, False)],
)
def test_a_document_with_any_top_level_key_is_a_spec(document, spec):
    assert TOML.is_spec(document) == spec


def test_spec_keys_are_keys_the_schema_requires():
    # a complete spec's required keys, plus the keys of composed specs and libraries
    complete = schema.load_schema()["allOf"][1]["else"]["else"]["required"]
    assert set(SPEC_KEYS) == {*complete, "extends", "machines"}


def test_validate_path_and_text_take_a_dialect(tmp_path):
    path = tmp_path / "poster.toml"
    path.write_text(POSTER, encoding="utf-8")
    assert validate_path(str(path), dialect=TOML).diagnostics == []
    assert validate_text(POSTER, "x.txt", dialect=TOML).diagnostics == []


class _Listy:
    """A dialect's words, as a YAML dialect would say them."""

    words = dialects.Words("YAML", "mapping", "list", "key", lambda key: "/".join(map(str, key)))


def test_schema_messages_take_the_dialects_words():
    document = {"sm_id": "x", "states": {}, "outcomes": [], "state_descriptions": {"A": {"bogus": 1}}}
    toml = [d.message for d in schema.check(document, dialects.TOML_WORDS)]
    yaml = [d.message for d in schema.check(document, _Listy.words)]
    assert "`states` must be an array, not a table" in toml
    assert "`states` must be a list, not a mapping" in yaml
    assert any("in mapping `state_descriptions/A`" in m for m in yaml), yaml
    assert not any("table" in m or "array" in m for m in yaml), yaml


# -- a syntax error next to a `# smdl:` comment (it crashed the index) ----------------


@pytest.mark.parametrize(
    "text, position",
    [
        ("= 1 # smdl: ignore", (1, 1)),
        ('a = "x\nb = 1 # smdl: ignore\n', (1, 7)),
        ("x = [1, # smdl: ignore[SM002]\n", (2, 1)),
        ('"k = 1 # smdl: ignore\n', (1, 22)),
    ],
)
def test_syntax_error_with_a_suppression_comment_is_sm002(text, position):
    [diagnostic] = validate_text(text).diagnostics
    assert diagnostic.code == "SM002"
    assert (diagnostic.line, diagnostic.column) == position


_PIECES = st.sampled_from(
    [
        "a", "b.c", '"q k"', "'lit'", " = ", "=", "1", "-2.5", "true", "1979-05-27", '"s"', '"e\\"s"',
        "'x'", '"""', "'''", "[", "]", "[[", "]]", "{", "}", ",", ".", "\n", " ", "\t", "\r\n", "#",
        "# smdl: ignore", "# smdl: ignore[SM101, SM002]", "smdl:", "\\", "state_descriptions", "[state_descriptions.A]",
        'sm_id = "x"', "states = [\"A\"]", "transitions = {done = \"A\"}",
    ]
)
TOMLISH = st.lists(_PIECES | st.text(max_size=3), max_size=40).map("".join)


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TOMLISH)
def test_any_tomlish_text_gives_known_codes_inside_the_file(text):
    result = validate_text(text, "fuzz.toml")
    lines = text.split("\n")
    for d in result.diagnostics:
        assert d.code in KNOWN_CODES
        assert 1 <= d.line <= len(lines) and 1 <= d.column <= len(lines[d.line - 1]) + 1, d


@settings(max_examples=examples(300), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TOMLISH)
def test_the_scanner_is_total(text):
    index = PositionIndex(text)  # must never raise, whatever the text
    for line in range(1, text.count("\n") + 2):
        assert isinstance(index.suppressions(line), frozenset)


# -- long strings: linear time, bounded memory ------------------------------------


@pytest.mark.parametrize(
    "value",
    [
        '"' + "x" * 3_000_000 + '"',
        '"' + "x\\\\" * 300_000 + '\\"' * 20_000 + '"',
        '"""' + "a\n" * 300_000 + 'a"\n' * 20_000 + '"""',
        "'''" + "b'\n" * 300_000 + "'''",
    ],
    ids=["basic", "escapes", "multi-line basic", "multi-line literal"],
)
def test_a_huge_string_is_scanned_in_bounded_memory(value):
    text = POSTER.replace('sm_id = "simple_pick_and_place"', f"sm_id = {value}\nsm_i = 1", 1)
    assert text != POSTER
    tracemalloc.start()
    try:
        result = validate_text(text, "big.toml")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    [finding] = [d for d in result.diagnostics if d.code == "SM005"]
    assert finding.line == value.count("\n") + 2
    assert peak < 8 * len(text), (peak, len(text))


@pytest.mark.parametrize(
    "args",
    [
        ("validate", "--format", "json"),
        ("render", "diagram", "-f", "dot"),
        ("generate", "executor"),
        ("run",),
    ],
)
def test_commands_report_sm002_next_to_a_suppression_comment(tmp_path, args):
    import json
    import os
    import subprocess
    import sys

    from conftest import ROOT

    spec = tmp_path / "bad.toml"
    spec.write_text("= 1 # smdl: ignore\n", encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    extra = ["-o", str(tmp_path / "out.py")] if args[0] == "generate" else []
    result = subprocess.run([sys.executable, "-m", "smdl", *args, str(spec), *extra], capture_output=True, text=True, env=env)
    assert "Traceback" not in result.stderr and "internal error" not in result.stderr, result.stderr
    if args[0] == "validate":
        assert result.returncode == 1
        [file] = json.loads(result.stdout)["files"]
        assert [d["code"] for d in file["diagnostics"]] == ["SM002"]
    else:
        assert result.returncode == 2 and "SM002" in result.stderr, result.stderr
