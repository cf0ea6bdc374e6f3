"""Diagrams: the intermediate graph, DOT and Mermaid text, golden files, real `dot` parsing."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.diagram import graph as g
from smdl.diagram import render_text
from smdl.pipeline import validate_path, validate_text
from tests.testgen_support.specs import EXAMPLES, POSTERS, ROOT, corpus_files, spec_toml

GOLDEN = ROOT / "tests" / "golden" / "diagrams"
UPDATE = os.environ.get("SMDL_UPDATE_GOLDEN") == "1"
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz `dot` is not installed (apt-get install graphviz)")


def draw(result, fmt="dot", **options):
    return render_text(g.build(result.spec, result.diagnostics, **options), fmt)


def dot_json(text: str) -> dict:
    done = subprocess.run(["dot", "-Tjson"], input=text.encode(), capture_output=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr.decode()
    assert not done.stderr, done.stderr.decode()  # no syntax warnings either
    return json.loads(done.stdout)


def expected_counts(spec):
    """Nodes and edges the picture must have, computed from the spec alone."""
    states = set(spec.states) | set(spec.descriptions)
    outcomes = set(spec.outcomes) - states
    known = states | outcomes
    missing = {t for _, _, t in spec.transitions() if t not in known}
    pairs = {(s, t) for s, _, t in spec.transitions()}
    starts = len(spec.initial_states)
    return len(states) + len(outcomes) + len(missing) + (1 if starts else 0), len(pairs) + starts


def drawn_counts(data: dict):
    nodes = [o for o in data.get("objects", []) if "nodes" not in o and "edges" not in o]
    return len(nodes), len(data.get("edges", []))


def golden(name: str, text: str) -> None:
    path = GOLDEN / name
    if UPDATE:
        path.write_text(text, encoding="utf-8", newline="")
    assert path.exists(), f"missing golden file {name}; run with SMDL_UPDATE_GOLDEN=1"
    assert text == path.read_text(encoding="utf-8"), f"{name} differs; rerun with SMDL_UPDATE_GOLDEN=1 if intended"


@pytest.mark.parametrize("path", POSTERS, ids=lambda p: p.stem)
@pytest.mark.parametrize(("fmt", "suffix"), [("dot", "dot"), ("mermaid", "mmd"), ("markdown", "md")])
def test_poster_examples_match_golden_files(path, fmt, suffix):
    golden(f"{path.stem}.{suffix}", draw(validate_path(str(path)), fmt))


@pytest.mark.parametrize("path", POSTERS, ids=lambda p: p.stem)
def test_poster_examples_top_to_bottom_match_golden_files(path):
    golden(f"{path.stem}.tb.dot", draw(validate_path(str(path)), rankdir="TB"))


@needs_dot
@pytest.mark.parametrize("path", POSTERS, ids=lambda p: p.stem)
def test_poster_svg_is_made_from_the_golden_dot(path):
    from smdl.diagram import render

    svg = render(g.build(validate_path(str(path)).spec), "svg").decode()
    assert svg.lstrip().startswith("<?xml") and "</svg>" in svg
    for name in validate_path(str(path)).spec.descriptions:
        assert f">{name}</text>" in svg
    assert (GOLDEN / f"{path.stem}.dot").read_text(encoding="utf-8") == draw(validate_path(str(path)))


@needs_dot
@pytest.mark.parametrize("path", EXAMPLES + corpus_files(), ids=lambda p: str(p.relative_to(p.parents[1])))
def test_dot_parses_and_counts_match_the_spec(path):
    result = validate_path(str(path))
    if result.spec is None:
        pytest.skip("not a spec")
    for lint in (True, False):
        assert drawn_counts(dot_json(draw(result, lint=lint))) == expected_counts(result.spec)


def test_corpus_is_there_when_shared_folder_is():
    if not (ROOT.parent / "shared").is_dir():
        pytest.skip("the shared corpus is absent (a user's clone)")
    assert len(corpus_files()) >= 40


def test_parallel_edges_are_merged_and_self_loops_kept():
    text = spec_toml("m", ["A", "B"], ["DONE"], {"A": {"x": "B", "y": "B", "again": "A"}, "B": {"ok": "DONE"}})
    graph = g.build(validate_text(text).spec)
    edges = {(e.source, e.target): e.labels for e in graph.edges}
    assert edges == {("start", "s0"): (), ("s0", "s1"): ("x", "y"), ("s0", "s0"): ("again",), ("s1", "o0"): ("ok",)}
    assert 's0 -> s1 [label="x\\ny"];' in render_text(graph, "dot")
    assert "s0 --> s1 : x, y" in render_text(graph, "mermaid")


def test_initial_state_and_outcomes_are_distinct_nodes():
    graph = g.build(validate_path(str(POSTERS[0])).spec)
    kinds = {n.name: (n.kind, n.marks) for n in graph.nodes}
    assert kinds["GO_TO_TABLE"] == (g.STATE, frozenset([g.INITIAL]))
    assert kinds["DONE"] == (g.OUTCOME, frozenset([g.SUCCESS]))
    assert kinds["FAILED"] == (g.OUTCOME, frozenset())
    assert graph.nodes[0].kind == g.START and graph.edges[0] == g.Edge("start", "s0", ())


UNDEFINED = spec_toml(
    "broken",
    ["A", "B", "C", "LOOP"],
    ["DONE", "FAILED"],
    {"A": {"done": "GO_HOME", "failed": "FAILED", "wait": "LOOP"}, "B": {"done": "C"}, "C": {"done": "DONE"}, "LOOP": {"again": "LOOP"}},
)


def test_lint_overlay_marks_findings_and_adds_a_legend():
    result = validate_text(UNDEFINED)
    graph = g.build(result.spec, result.diagnostics)
    marks = {n.name: n.marks for n in graph.nodes}
    assert marks["GO_HOME"] == {g.UNDEFINED}
    # B, C and DONE are cut off by the undefined target: named by its SM101, not SM106/SM107
    assert not (marks["B"] | marks["C"] | marks["DONE"]) & {g.UNREACHABLE}
    assert g.TRAP in marks["LOOP"]
    assert not marks["A"] - {g.INITIAL}
    dangling = [e for e in graph.edges if e.target.startswith("m")]
    assert [(e.labels, e.marks) for e in dangling] == [(("done",), frozenset([g.UNDEFINED]))]
    assert [m for m, _ in graph.legend] == [g.TRAP, g.UNDEFINED]
    dot = render_text(graph, "dot")
    assert 'label="GO_HOME\\n(undefined)"' in dot and "undefined target (SM101)" in dot
    assert "classDef trap" in render_text(graph, "mermaid")


def test_no_lint_draws_plain_picture():
    result = validate_text(UNDEFINED)
    graph = g.build(result.spec, result.diagnostics, lint=False)
    assert graph.legend == ()
    assert all(not (n.marks - {g.INITIAL, g.SUCCESS}) for n in graph.nodes)
    assert all(not e.marks for e in graph.edges)
    dot = render_text(graph, "dot")
    assert "dashed" not in dot and "SM10" not in dot


def test_output_is_deterministic():
    for path in POSTERS:
        first = draw(validate_path(str(path)))
        assert all(draw(validate_path(str(path))) == first for _ in range(3))


HOSTILE = ['"', "\\", "\\N", "a\\nb", "<b>", "{x}", "a|b", "line\nbreak", "ünïcødé ✓", "x;y", "%%", "#35;", "[*]", "-->", "tab\there", "ctl\x01", "end", "'"]
NAME = st.one_of(st.sampled_from(HOSTILE), st.text(st.characters(blacklist_categories=["Cs"]), min_size=1, max_size=12))


def hostile_spec(names):
    states = list(dict.fromkeys(names))
    outcome = "DONE \"<|>\""
    if outcome in states:
        states.remove(outcome)
    if not states:
        states = ["only"]
    transitions = {}
    for i, state in enumerate(states):
        transitions[state] = {state + " again": state, "ok {" + state + "}": states[i + 1] if i + 1 < len(states) else outcome}
    return spec_toml(names[0] + "\n\"id\"", states, [outcome], transitions)


@needs_dot
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(NAME, min_size=1, max_size=5))
def test_hostile_names_cannot_break_dot(names):
    result = validate_text(hostile_spec(names))
    assert result.spec is not None, result.diagnostics
    data = dot_json(draw(result))
    assert drawn_counts(data) == expected_counts(result.spec)
    labels = {o["label"] for o in data["objects"] if "nodes" not in o}
    for state in result.spec.descriptions:
        shown = g_visible(state).replace("\\", "\\\\").replace("\n", "\\n")
        assert shown in labels


def g_visible(text):
    from smdl.diagram.text import visible

    return visible(text)


_MERMAID_LINE = re.compile(
    r"^(%%.*|stateDiagram-v2|    direction (LR|TB)|    %% [^\n]*"
    r'|    state "[^"\n]*" as [smo]\d+'
    r"|    (\[\*\]|[smo]\d+) --> [smo]\d+( : [^\n]+)?"
    r"|    classDef \w+ [\w:#,\- ]+|    class [smo]\d+(,[smo]\d+)* \w+)$"
)


@settings(max_examples=60, deadline=None)
@given(st.lists(NAME, min_size=1, max_size=5))
def test_hostile_names_cannot_break_mermaid(names):
    result = validate_text(hostile_spec(names))
    text = draw(result, "mermaid")
    for line in text.splitlines():
        assert _MERMAID_LINE.match(line), line
        if " : " in line:
            label = line.split(" : ", 1)[1]
            assert not set(label) & set('"<>{}|:;[]#%\\') - {"#", ";"}, line
    states = sum(1 for line in text.splitlines() if line.startswith('    state "'))
    arrows = sum(1 for line in text.splitlines() if " --> " in line)
    nodes, edges = expected_counts(result.spec)
    assert (states + 1, arrows) == (nodes, edges)


def test_markdown_wraps_mermaid_in_a_fence():
    result = validate_path(str(POSTERS[1]))
    md = draw(result, "markdown")
    assert md.startswith("```mermaid\nstateDiagram-v2") is False  # the header comment comes first
    assert md.startswith("```mermaid\n%%") and md.endswith("\n```\n")
    assert md[len("```mermaid\n") : -len("```\n")] == draw(result, "mermaid")
