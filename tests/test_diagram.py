"""Diagrams: the intermediate graph, DOT and Mermaid text, golden files, real `dot` parsing."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import pytest
from click.testing import CliRunner
from conftest import examples
from golden_support import compare
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram import render_text
from smdl.validate.pipeline import FileResult, validate_path, validate_text
from tests.testgen_support.specs import EXAMPLES, POSTERS, ROOT, corpus_files, spec_toml

GOLDEN = ROOT / "tests" / "golden" / "diagrams"
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz `dot` is not installed (apt-get install graphviz)")


def draw(result, fmt="dot", **options):
    return render_text(c.build(result.spec, [result], **options), fmt)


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
    compare(f"diagrams/{name}", text)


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
    from smdl.generate.diagram import render

    svg = render(c.build(validate_path(str(path)).spec), "svg").decode()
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
    graph = c.build(validate_text(text).spec)
    edges = {(e.source, e.target): e.labels for e in graph.edges}
    assert edges == {("start", "s0"): (), ("s0", "s1"): ("x", "y"), ("s0", "s0"): ("again",), ("s1", "o0"): ("ok",)}
    assert 's0 -> s1 [label="x\\ny"];' in render_text(graph, "dot")
    assert "s0 --> s1 : x, y" in render_text(graph, "mermaid")


def test_initial_state_and_outcomes_are_distinct_nodes():
    graph = c.build(validate_path(str(POSTERS[0])).spec)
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
    graph = c.build(result.spec, [result])
    marks = {n.name: n.marks for n in graph.nodes}
    assert marks["GO_HOME"] == {g.UNDEFINED}
    # B, C and DONE are cut off by the undefined target: named by its SM101, not SM106/SM107,
    # and drawn grey as it says (the legend names the SM101)
    assert not (marks["B"] | marks["C"] | marks["DONE"]) & {g.UNREACHABLE}
    assert g.CUT_OFF in marks["B"] & marks["C"] & marks["DONE"]
    assert g.TRAP in marks["LOOP"]
    assert not marks["A"] - {g.INITIAL}
    dangling = [e for e in graph.edges if e.target.startswith("m")]
    assert [(e.labels, e.marks) for e in dangling] == [(("done",), frozenset([g.UNDEFINED]))]
    assert [m for m, _ in graph.legend] == [g.TRAP, g.UNDEFINED, g.CUT_OFF]
    dot = render_text(graph, "dot")
    assert 'label="GO_HOME\\n(undefined)"' in dot and "undefined target (SM101)" in dot
    assert "classDef trap" in render_text(graph, "mermaid")


def test_no_lint_draws_plain_picture():
    result = validate_text(UNDEFINED)
    graph = c.build(result.spec, [result], lint=False)
    assert graph.legend == ()
    assert all(not (n.marks - {g.INITIAL, g.SUCCESS}) for n in graph.nodes)
    assert all(not e.marks for e in graph.edges)
    dot = render_text(graph, "dot")
    assert "dashed" not in dot and "SM10" not in dot


def test_output_is_deterministic():
    for path in POSTERS:
        first = draw(validate_path(str(path)))
        assert all(draw(validate_path(str(path))) == first for _ in range(3))


HOSTILE = ['"', "\\", "\\N", "a\\nb", "<b>", "{x}", "a|b", "line\nbreak", "ünïcødé ✓", "x;y", "%%", "#35;", "[*]", "-->", "tab\there",
           "ctl\x01", "end", "'", "]", "]]>", "&amp;", "&", "&#38;", "a]b<c>&d", "\x7f", "\u2028", "𝄞",
           "&#0;", "&#x1;", "&#xD800;", "&#1114112;", "&bogus;", "a--b", "-->"]
# Text that looks like an XML character or entity reference: Graphviz copies such text into its SVG as it is.
ENTITY = st.builds("{}&{}{};".format, st.text(max_size=2),
                   st.one_of(st.builds("#{}".format, st.integers(0, 0x110001)), st.builds("#x{:X}".format, st.integers(0, 0x110001)),
                             st.sampled_from(["amp", "lt", "nbsp", "x", "#", "#x"])),
                   st.sampled_from(["", ";", "&"]))
NAME = st.one_of(st.sampled_from(HOSTILE), ENTITY, st.text(st.characters(blacklist_categories=["Cs"]), min_size=1, max_size=12))


def hostile_spec(names, sm_id=None):
    states = list(dict.fromkeys(names))
    outcome = "DONE \"<|>\""
    if outcome in states:
        states.remove(outcome)
    if not states:
        states = ["only"]
    transitions = {}
    for i, state in enumerate(states):
        transitions[state] = {state + " again": state, "ok {" + state + "}": states[i + 1] if i + 1 < len(states) else outcome}
    return spec_toml(names[0] + "\n\"id\"" if sm_id is None else sm_id, states, [outcome], transitions)


def svg_of(dot_text: str):
    """The real `dot -Tsvg` output, parsed; Graphviz must accept the DOT without a warning."""
    import xml.etree.ElementTree as ET

    done = subprocess.run(["dot", "-Tsvg"], input=dot_text.encode(), capture_output=True, timeout=60, check=False)
    assert done.returncode == 0 and not done.stderr, done.stderr.decode()
    return ET.fromstring(done.stdout)


SVG_NS = "{http://www.w3.org/2000/svg}"


def svg_lines(group) -> list:
    """The lines of text drawn inside an SVG group (one <text> per line of a label)."""
    return [t.text or "" for t in group.iter(SVG_NS + "text")]


def svg_group(svg, element_id):
    found = [g for g in svg.iter(SVG_NS + "g") if g.get("id") == element_id]
    assert len(found) == 1, f"{element_id!r}: {len(found)} groups"
    return found[0]


def shown_lines(name: str) -> list:
    """The lines Graphviz must draw for a name: control characters as \\uXXXX, empty lines dropped."""
    return [line for line in g_visible(name).split("\n") if line.strip()]


@needs_dot
@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(NAME, min_size=1, max_size=5), st.one_of(st.none(), NAME))
def test_hostile_names_are_accepted_by_graphviz_and_shown_in_svg(names, sm_id):
    result = validate_text(hostile_spec(names, sm_id))
    assert result.spec is not None, result.diagnostics
    text = draw(result)
    assert drawn_counts(dot_json(text)) == expected_counts(result.spec)
    svg = svg_of(text)
    for state in result.spec.descriptions:
        lines = [line.strip() for line in svg_lines(svg_group(svg, g.stable_id(g.STATE, (state,))))]
        assert [line for line in lines if line] == [line.strip() for line in shown_lines(state)]
    title = [line.strip() for line in svg_lines(svg) if line.strip()]
    assert [line.strip() for line in shown_lines(result.spec.sm_id)] == title[: len(shown_lines(result.spec.sm_id))]


@needs_dot
@pytest.mark.parametrize("name", ["]", "]]>", "a]b", "&amp;", "&", "&#38;", "&lt;b&gt;", "a\\\\b", "\\\\\\", "\\N"])
def test_brackets_and_entities_are_drawn_literally(name):
    result = validate_text(spec_toml(name, [name], ["DONE"], {name: {"ok": "DONE"}}))
    svg = svg_of(draw(result))
    assert svg_lines(svg_group(svg, g.stable_id(g.STATE, (name,)))) == [name]
    assert svg_lines(svg)[0] == name  # the title (an HTML-like label)


@needs_dot
@pytest.mark.parametrize("sm_id", ["&#0;", "&#x1;", "&#65;", "&bogus;", "a--b", "&#0;<b>&amp;\"x"])
def test_an_sm_id_that_looks_like_an_entity_gives_well_formed_svg(sm_id):
    result = validate_text(spec_toml(sm_id, [sm_id], ["DONE"], {sm_id: {"ok": "DONE"}}))
    svg = svg_of(draw(result))  # parsing it is the check: `&#0;` made the <title> not XML
    assert [t.text for t in svg.iter(SVG_NS + "title")][0] == sm_id
    assert svg_lines(svg_group(svg, g.stable_id(g.STATE, (sm_id,)))) == [sm_id]


@needs_dot
def test_a_composed_diagram_with_an_entity_sm_id_gives_well_formed_svg(tmp_path):
    import shutil as _shutil

    from smdl.cli import cli

    folder = tmp_path / "composition"
    _shutil.copytree(ROOT / "examples" / "composition", folder)
    spec = folder / "pick_and_place.toml"
    spec.write_text(spec.read_text(encoding="utf-8").replace('sm_id = "pick_and_place"', 'sm_id = "&#0;"'), encoding="utf-8")
    result = CliRunner().invoke(cli, ["render", "diagram", str(spec)])
    assert result.exit_code == 0, result.output
    assert [t.text for t in svg_of(result.stdout).iter(SVG_NS + "title")][0] == "&#0;"


def g_visible(text):
    from smdl.generate.diagram.text import visible

    return visible(text)


_MERMAID_LINE = re.compile(
    r"^(%%.*|stateDiagram-v2|    direction (LR|TB)|    %% [^\n]*"
    r'|    state "[^"\n]*" as [smo]\d+'
    r"|    (\[\*\]|[smo]\d+) --> [smo]\d+( : [^\n]+)?"
    r"|    classDef \w+ [\w:#,\- ]+|    class [smo]\d+(,[smo]\d+)* \w+"
    r"|    note right of ([smo]\d+|legend)|        [\w ():,]+|    end note|    state \"legend\" as legend)$"
)


@settings(max_examples=examples(60), deadline=None)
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


def test_findings_are_read_from_their_subject_not_their_key_path():
    """A finding placed anywhere (no key path at all) marks what its subject names."""
    from smdl.rules.diagnostics import ERROR, WARNING, Diagnostic

    text = spec_toml("m", ["A", "B"], ["DONE", "FAILED"], {"A": {"ok": "B", "bad": "FAILED"}, "B": {"ok": "DONE"}})
    spec = validate_text(text).spec
    made = [
        Diagnostic.make("SM106", WARNING, "x", subject=("state", "B")),
        Diagnostic.make("SM107", WARNING, "x", subject=("outcome", "FAILED")),
        Diagnostic.make("SM101", ERROR, "x", subject=("transition", "A", "ok", "B")),
        Diagnostic.make("SM108", ERROR, "x", key=("state_descriptions", "A"), subject=()),  # no subject: no mark
    ]
    marks = {n.name: n.marks for n in c.build(spec, [FileResult("<string>", made)]).nodes}
    assert marks["B"] == {g.UNREACHABLE} and marks["FAILED"] == {g.UNREACHABLE}
    assert marks["A"] == {g.INITIAL}
    edges = {(e.source, e.target): e.marks for e in c.build(spec, [FileResult("<string>", made)]).edges}
    assert edges[("s0", "s1")] == {g.UNDEFINED} and edges[("s1", "o0")] == {g.UNREACHABLE}


def _initials(flags):
    text = spec_toml("m", ["A", "B", "C"], ["DONE"], {"A": {"ok": "B"}, "B": {"ok": "C"}, "C": {"ok": "DONE"}})
    for state, flag in zip("ABC", flags, strict=True):
        text = text.replace(f'state_class_name = "State{"ABC".index(state)}"\ninitial_state = true\n', f'state_class_name = "State{"ABC".index(state)}"\n')
        if flag:
            text = text.replace(f'state_class_name = "State{"ABC".index(state)}"\n', f'state_class_name = "State{"ABC".index(state)}"\ninitial_state = true\n')
    return validate_text(text)


@pytest.mark.parametrize(
    ("flags", "code", "red"),
    [((True, False, False), None, 0), ((True, True, False), "SM103", 2), ((True, True, True), "SM103", 3), ((False, False, False), "SM102", 0)],
)
def test_initial_state_findings_are_marked(flags, code, red):
    result = _initials(flags)
    assert [d.code for d in result.diagnostics if d.code in ("SM102", "SM103")] == ([code] * (max(red - 1, 1)) if code else [])
    graph = c.build(result.spec, [result])
    starts = [e for e in graph.edges if e.source == "start"]
    assert len(starts) == sum(flags)
    marked = [e for e in starts if g.SEVERAL_INITIAL in e.marks]
    assert len(marked) == red
    assert [e.note for e in marked] == [f"initial {i} of {red} (SM103)" for i in range(1, red + 1)]
    dot, mermaid = render_text(graph, "dot"), render_text(graph, "mermaid")
    legend = {"SM103": "several initial states (SM103)", "SM102": "no initial state (SM102)"}
    for other, text in legend.items():
        assert (text in dot) == (other == code) and (text in mermaid) == (other == code)
    if code == "SM103":
        assert dot.count('(SM103)", color="#c62828"') == red
        assert mermaid.count("[*] --> ") == red and mermaid.count("#40;SM103#41;") == red
    if code == "SM102":
        legend = re.sub(r"<[^>]+>", "", dot)  # the legend without its FONT tags
        assert "red start arrows" not in legend and "no start arrow: no initial state (SM102)" in legend
        assert "note right of s0\n        no initial state (SM102)\n    end note\n" in mermaid
    no_lint = c.build(result.spec, [result], lint=False)
    assert no_lint.legend == () and not any(e.marks for e in no_lint.edges)


def test_machine_without_states_still_has_a_legend():
    result = validate_text('sm_id = "empty"\nstates = []\noutcomes = ["DONE"]\n[state_descriptions]\n')
    graph = c.build(result.spec, [result])
    assert (g.NO_INITIAL, "no initial state (SM102)") in graph.legend
    mermaid = render_text(graph, "mermaid")
    assert "note right of " in mermaid and "no initial state (SM102)" in mermaid


@pytest.mark.parametrize(
    ("name", "expected"),
    [("PICK", "PICK"), ("pick_up", "pick_up"), ("PICK UP", "PICK-20-UP"), ("a-b", "a-2d-b"), ("ü", "-fc-"), ("a.b", "a-2e-b"), ("-", "-2d-")],
)
def test_stable_ids_are_escaped_names(name, expected):
    assert g.id_part(name) == expected
    assert g.stable_id(g.STATE, (name,)) == f"state-{expected}"


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(st.text(min_size=1, max_size=6), min_size=2, max_size=2, unique=True))
def test_stable_ids_never_collide_and_are_id_safe(pair):
    first, second = (g.id_part(name) for name in pair)
    assert first != second
    assert re.fullmatch(r"[A-Za-z0-9_\-]+", first)
    kinds = {g.stable_id(kind, (name,)) for kind in (g.STATE, g.OUTCOME, g.MISSING) for name in pair}
    assert len(kinds) == 6


@needs_dot
def test_svg_nodes_carry_stable_ids():
    text = spec_toml("ids", ["PICK", "PLACE IT", "ü"], ["DONE", "FAILED"], {"PICK": {"ok": "PLACE IT", "no": "GONE"}, "PLACE IT": {"ok": "ü"}, "ü": {"ok": "DONE", "no": "FAILED"}})
    result = validate_text(text)
    svg = svg_of(draw(result))
    ids = {group.get("id"): svg_lines(group) for group in svg.iter(SVG_NS + "g") if group.get("class") == "node"}
    assert ids == {
        "start": [],
        "state-PICK": ["PICK"],
        "state-PLACE-20-IT": ["PLACE IT"],
        "state--fc-": ["ü"],
        "outcome-DONE": ["DONE"],
        "outcome-FAILED": ["FAILED"],
        "missing-GONE": ["GONE", "(undefined)"],
    }


def _chain(n):
    from tests.testgen_support.specs import chain_spec

    result = validate_text(chain_spec(n))
    return c.build(result.spec, [result])


@pytest.mark.parametrize(("states", "engine"), [(5, "dot"), (37, "dot"), (38, "dot-fast"), (75, "dot-fast"), (76, "sfdp"), (400, "sfdp")])
def test_layout_is_chosen_by_size(states, engine):
    from smdl.generate.diagram import layout

    graph = _chain(states)  # 4 edges per state, plus the start arrow
    assert layout.choose(graph).name == engine
    dot = render_text(graph, "dot")
    assert ("layout=\"sfdp\"" in dot) == (engine == "sfdp") and ("mclimit" in dot) == (engine == "dot-fast")
    for forced in layout.ENGINES[1:]:
        assert layout.choose(graph, forced).name == forced
    with pytest.raises(ValueError, match="unknown layout engine"):
        layout.choose(graph, "neato")


def test_hub_outcomes_are_drawn_once_per_edge_in_big_layouts():
    from smdl.generate.diagram import layout

    graph = _chain(80)
    split = layout.split_hubs(graph)
    failed = [n for n in split.nodes if n.name == "FAILED"]
    assert len(failed) == 80 and [n.copy for n in failed] == list(range(1, 81))
    assert len({n.id for n in split.nodes}) == len(split.nodes)
    assert {n.css_class for n in failed} == {"outcome-FAILED"} and failed[2].stable_id == "outcome-FAILED-copy3"
    assert [n.name for n in split.nodes if n.name == "DONE"] == ["DONE"]  # one edge into it: not a hub
    assert len(split.edges) == len(graph.edges)
    assert layout.split_hubs(_chain(5)) != _chain(5) and layout.arrange(_chain(5))[0] == _chain(5)  # plain dot: one node


@needs_dot
@pytest.mark.parametrize(("states", "engine"), [(60, "dot-fast"), (120, "sfdp")])
def test_big_layouts_render_with_every_state_findable(states, engine):
    from smdl.generate.diagram import layout

    graph = _chain(states)
    assert layout.choose(graph).name == engine
    svg = svg_of(render_text(graph, "dot"))
    groups = {group.get("id"): group.get("class") for group in svg.iter(SVG_NS + "g") if "node" in (group.get("class") or "")}
    assert {f"state-S{i}" for i in range(states)} <= set(groups)
    copies = [cls for key, cls in groups.items() if key.startswith("outcome-FAILED-copy")]
    assert len(copies) == states and set(copies) == {"node outcome-FAILED"}


# What an SM101 cuts off is drawn as its message says ------------------------------------------

CUTS_OFF = ROOT / "examples" / "invalid" / "sm101_cuts_off_states.toml"
C069 = ROOT.parent / "shared" / "corpus" / "ropod_experiment_executor" / "config" / "experiment_definitions" / "hbrs" / "nav_dock_undock.toml.c069"


@pytest.mark.parametrize(("fmt", "suffix"), [("dot", "dot"), ("mermaid", "mmd")])
def test_a_typo_that_cuts_states_off_matches_golden_files(fmt, suffix):
    golden(f"sm101_cuts_off_states.{suffix}", draw(validate_path(str(CUTS_OFF)), fmt))


def cut_off_names(result):
    """The states and outcomes the SM101 message names as cannot be reached."""
    (typo,) = [d for d in result.diagnostics if d.code == "SM101" and d.silenced]
    named = typo.message.split("?", 1)[-1].split(" cannot be reached", 1)[0]
    return set(re.findall(r"`([^`]+)`", named))


def greyed(graph):
    return {n.name for n in graph.nodes if n.marks & g.GREYED}


def test_the_greyed_nodes_are_the_ones_the_sm101_names():
    result = validate_path(str(CUTS_OFF))
    graph = c.build(result.spec, [result])
    assert greyed(graph) == cut_off_names(result) != set()
    assert (g.CUT_OFF, g.LEGEND[g.CUT_OFF]) in graph.legend
    assert not any(n.marks & g.GREYED for n in graph.nodes if n.name not in cut_off_names(result))


@pytest.mark.skipif(not C069.is_file(), reason="the shared corpus (../shared/corpus) is not present")
def test_c069_draws_done_grey_not_green():
    result = validate_path(str(C069))
    assert cut_off_names(result) == {"GET_PATH_PLAN_TO_HOME", "GO_TO_HOME", "DONE"}
    graph = c.build(result.spec, [result])
    assert greyed(graph) == {"GET_PATH_PLAN_TO_HOME", "GO_TO_HOME", "DONE"}
    dot = render_text(graph, "dot")
    (done,) = [line for line in dot.splitlines() if 'id="outcome-DONE"' in line]
    assert 'fillcolor="#f3f3f3"' in done and "#e2f3df" not in done  # grey, not the success green
    for state in ("GET_PATH_PLAN_TO_HOME", "GO_TO_HOME"):
        (line,) = [line for line in dot.splitlines() if f'id="state-{state}"' in line]
        assert "dashed" in line and 'fontcolor="#9a9a9a"' in line
    mermaid = render_text(graph, "mermaid")
    (members,) = [line for line in mermaid.splitlines() if line.strip().startswith("class ") and line.strip().endswith(" unreachable")]
    ids = {n.id for n in graph.nodes if n.name in {"GET_PATH_PLAN_TO_HOME", "GO_TO_HOME", "DONE"}}
    assert set(members.split()[1].split(",")) == ids
    assert "class o0 success" not in mermaid


def test_no_lint_draws_nothing_grey():
    result = validate_path(str(CUTS_OFF))
    assert greyed(c.build(result.spec, [result], lint=False)) == set()


def test_a_typo_that_cuts_nothing_off_greys_nothing():
    result = validate_path(str(ROOT / "examples" / "invalid" / "sm101_undefined_target.toml"))
    assert greyed(c.build(result.spec, [result])) == set()


# The direction goes by the graph's shape; the legend is readable ------------------------------

STORE_GROCERIES = ROOT.parent / "shared" / "corpus" / "mas_domestic_robotics" / "mdr_planning" / "mdr_scenarios" / "mdr_robocup_tasks" / "mdr_store_groceries" / "config" / "store_groceries_sm.yaml"


def chain(length, extra=None):
    """A spec whose states form one chain of ``length`` (each may fail), like the ROPOD runs."""
    names = [f"S{i}" for i in range(length)]
    transitions = {name: {"done": names[i + 1] if i + 1 < length else "DONE", "failed": "FAILED"} for i, name in enumerate(names)}
    return spec_toml("chain", names, ["DONE", "FAILED"], transitions)


def test_direction_of_an_empty_or_small_graph_is_left_to_right():
    from smdl.generate.diagram.layout import direction

    assert direction([], []) == "LR"
    assert direction(["a"], []) == "LR"
    assert direction(["start", "a", "b"], [("start", "a"), ("a", "b")]) == "LR"


@pytest.mark.parametrize(("length", "expected"), [(3, "LR"), (7, "LR"), (8, "TB"), (20, "TB")])
def test_a_long_chain_is_drawn_top_to_bottom(length, expected):
    assert c.build(validate_text(chain(length)).spec, rankdir="auto").rankdir == expected


def test_a_wide_machine_stays_left_to_right():
    # 12 states, all one transition from the initial one: 3 ranks, 12 wide
    names = ["HUB", *[f"L{i}" for i in range(12)]]
    transitions = {"HUB": {f"to{i}": f"L{i}" for i in range(12)}, **{f"L{i}": {"done": "DONE"} for i in range(12)}}
    assert c.build(validate_text(spec_toml("wide", names, ["DONE"], transitions)).spec, rankdir="auto").rankdir == "LR"


def test_an_explicit_direction_is_kept():
    spec = validate_text(chain(20)).spec
    assert c.build(spec, rankdir="LR").rankdir == "LR"
    assert c.build(validate_text(chain(3)).spec, rankdir="TB").rankdir == "TB"


def test_the_posters_are_still_left_to_right_by_default(tmp_path):
    for path in POSTERS:
        run = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", str(path), "-f", "mermaid"],
                             capture_output=True, text=True, timeout=120)
        assert "    direction LR\n" in run.stdout
        assert run.stdout == (GOLDEN / f"{path.stem}.mmd").read_text(encoding="utf-8")


@pytest.mark.skipif(not STORE_GROCERIES.is_file(), reason="the shared corpus (../shared/corpus) is not present")
def test_store_groceries_is_drawn_top_to_bottom_by_the_command():
    run = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", str(STORE_GROCERIES), "-f", "dot"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0
    assert "graph [rankdir=TB," in run.stdout
    run = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", str(STORE_GROCERIES), "-f", "dot", "--rankdir", "LR"],
                         capture_output=True, text=True, timeout=120)
    assert "graph [rankdir=LR," in run.stdout


@needs_dot
@pytest.mark.skipif(not STORE_GROCERIES.is_file(), reason="the shared corpus (../shared/corpus) is not present")
def test_store_groceries_png_is_no_longer_a_strip():
    import struct

    from smdl.generate.diagram import render

    result = validate_path(str(STORE_GROCERIES))
    sizes = {}
    for rankdir in ("auto", "LR"):
        png = render(c.build(result.spec, [result], rankdir=rankdir), "png")
        sizes[rankdir] = struct.unpack(">II", png[16:24])
    width, height = sizes["auto"]
    assert width <= 1.5 * height
    assert sizes["LR"][0] > 3 * sizes["LR"][1]  # what it was: a strip


def contrast(foreground: str, background: str = "#ffffff") -> float:
    """WCAG 2 contrast ratio of two sRGB colours."""

    def luminance(color):
        channels = [int(color[i : i + 2], 16) / 255 for i in (1, 3, 5)]
        linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in channels]
        return 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]

    high, low = sorted((luminance(foreground), luminance(background)), reverse=True)
    return (high + 0.05) / (low + 0.05)


def test_every_legend_colour_is_readable_on_white():
    text = draw(validate_text(UNDEFINED)) + draw(validate_path(str(ROOT / "examples" / "invalid" / "sm106_unreachable_state.toml")))
    colors = set(re.findall(r'<FONT COLOR="(#[0-9a-f]{6})"', text))
    assert colors, text
    for color in colors:
        assert contrast(color) >= 4.5, color
