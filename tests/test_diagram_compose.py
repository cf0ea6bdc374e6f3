"""Diagrams of composed machines: clusters, exit nodes, concurrences, --depth, lint, escaping."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest
from golden_support import compare

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram import render_text
from smdl.validate.pipeline import validate_path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMPOSITION = os.path.join(ROOT, "examples", "composition")
COMPOSED = ["pick_and_place", "inline_nested", "in_file_extends", "move_while_scanning", "nested_concurrence"]
SVG = "{http://www.w3.org/2000/svg}"
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz `dot` is not installed (apt-get install graphviz)")


def graph_of(path, **options):
    result = validate_path(str(path))
    assert result.spec is not None and result.spec.is_composite
    return c.build(result.spec, [result, *result.others], **options)


def example(name, fmt="dot", **options):
    return render_text(graph_of(os.path.join(COMPOSITION, f"{name}.toml"), **options), fmt)


def golden(name: str, text: str) -> None:
    compare(f"diagrams/composition/{name}", text)


def dot_json(text: str) -> dict:
    done = subprocess.run(["dot", "-Tjson"], input=text.encode(), capture_output=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr.decode()
    assert not done.stderr, done.stderr.decode()  # no warnings (an lhead that is not a cluster warns)
    return json.loads(done.stdout)


def clusters(data) -> dict:
    """Cluster name -> set of the stable ids of the nodes inside it (nested ones included)."""
    objects = data.get("objects", [])
    return {o["name"]: {objects[i]["id"] for i in o.get("nodes", [])} for o in objects if o["name"].startswith("cluster_")}


def nodes(data) -> dict:
    return {o["id"]: o for o in data.get("objects", []) if not o["name"].startswith("cluster_") and "nodes" not in o}


def edges(data) -> list:
    objects = data.get("objects", [])
    return [(objects[e["tail"]]["id"], objects[e["head"]]["id"], e.get("label", ""), e.get("lhead", ""), e.get("tailport", "")) for e in data.get("edges", [])]


@pytest.mark.parametrize("name", COMPOSED)
@pytest.mark.parametrize("fmt,suffix", [("dot", "dot"), ("mermaid", "mmd")])
def test_composed_examples_match_golden_files(name, fmt, suffix):
    golden(f"{name}.{suffix}", example(name, fmt))


@pytest.mark.parametrize("name", ["pick_and_place", "move_while_scanning"])
def test_depth_pictures_match_golden_files(name):
    golden(f"{name}.depth1.dot", example(name, depth=1))
    golden(f"{name}.depth0.mmd", example(name, "mermaid", depth=0))


@needs_dot
@pytest.mark.parametrize("name", COMPOSED)
@pytest.mark.parametrize("depth", [None, 0, 1])
def test_graphviz_parses_every_composed_picture(name, depth):
    data = dot_json(example(name, depth=depth))
    drawn = [o for o in data["objects"] if "nodes" not in o or o["name"].startswith("cluster_")]
    ids = [o["id"] for o in drawn]  # every node and cluster has a stable id, and none is shared
    assert len(ids) == len(set(ids))


@needs_dot
def test_a_machine_state_is_a_cluster_with_its_states_and_exits_and_never_a_node():
    data = dot_json(example("pick_and_place"))
    inside = clusters(data)
    assert set(inside) == {"cluster_PICK", "cluster_PLACE"}
    assert inside["cluster_PICK"] == {
        "state-PICK.LOOK_AT_SURFACE", "state-PICK.FIND_OBJECTS", "state-PICK.GRASP",
        "outcome-PICK.PICKED", "outcome-PICK.NOTHING_TO_PICK", "outcome-PICK.FAILED",
    }
    assert inside["cluster_PLACE"] == {"state-PLACE.PLACE_OBJECT", "state-PLACE.RETREAT", "outcome-PLACE.PLACED", "outcome-PLACE.FAILED"}
    drawn = nodes(data)
    assert "state-PICK" not in drawn and "state-PLACE" not in drawn
    assert not [n for n in drawn.values() if n.get("label") in ("PICK", "PLACE")]
    labels = {o["name"]: o["label"] for o in data["objects"] if o["name"].startswith("cluster_")}
    assert labels == {"cluster_PICK": "PICK — pick.toml", "cluster_PLACE": "PLACE — #place"}


@needs_dot
def test_edges_enter_the_inner_initial_state_and_leave_from_exit_nodes():
    found = edges(dot_json(example("pick_and_place")))
    assert ("state-GO_TO_TABLE", "state-PICK.LOOK_AT_SURFACE", "succeeded", "cluster_PICK", "") in found
    assert ("outcome-PICK.PICKED", "state-PLACE.PLACE_OBJECT", "PICKED", "cluster_PLACE", "") in found
    assert ("outcome-PICK.NOTHING_TO_PICK", "outcome-DONE", "NOTHING_TO_PICK", "", "") in found
    assert ("outcome-PLACE.FAILED", "outcome-FAILED", "FAILED", "", "") in found
    assert ("state-PICK.GRASP", "outcome-PICK.PICKED", "succeeded", "", "") in found


def test_exit_nodes_have_the_outcome_colours():
    graph = graph_of(os.path.join(COMPOSITION, "pick_and_place.toml"))
    exits = {n.stable_id: n for n in graph.nodes if n.kind == g.OUTCOME and n.path}
    assert g.SUCCESS in exits["outcome-PICK.PICKED"].marks  # pick.toml declares success_outcomes
    assert g.SUCCESS not in exits["outcome-PICK.FAILED"].marks
    text = example("pick_and_place")
    assert 'x0 [label="PICKED", shape=ellipse, peripheries=1, style=filled, fillcolor="#e2f3df"' in text
    assert "compound=" in text.splitlines()[2]


@needs_dot
def test_a_concurrence_is_a_dashed_cluster_with_fork_branches_and_outcome_map_ports():
    text = example("move_while_scanning")
    data = dot_json(text)
    inside = clusters(data)
    assert {"fork-MOVE_WHILE_SCANNING", "state-MOVE_WHILE_SCANNING.MOVE", "outcome_map-MOVE_WHILE_SCANNING"} <= inside["cluster_MOVE_WHILE_SCANNING"]
    assert inside["cluster_MOVE_WHILE_SCANNING.SCAN"] == {
        "state-MOVE_WHILE_SCANNING.SCAN.LOOK", "state-MOVE_WHILE_SCANNING.SCAN.DETECT",
        "outcome-MOVE_WHILE_SCANNING.SCAN.OBJECT_FOUND", "outcome-MOVE_WHILE_SCANNING.SCAN.FAILED",
    }
    cluster = next(o for o in data["objects"] if o["name"] == "cluster_MOVE_WHILE_SCANNING")
    assert "dashed" in cluster["style"] and "first decision preempts" in cluster["label"]
    found = edges(data)
    assert ("start", "fork-MOVE_WHILE_SCANNING", "", "cluster_MOVE_WHILE_SCANNING", "") in found
    assert ("fork-MOVE_WHILE_SCANNING", "state-MOVE_WHILE_SCANNING.SCAN.LOOK", "", "cluster_MOVE_WHILE_SCANNING.SCAN", "") in found
    record = "outcome_map-MOVE_WHILE_SCANNING"
    assert ("outcome_map-MOVE_WHILE_SCANNING", "state-PICK.LOOK_AT_SURFACE", "found", "cluster_PICK", "p0") in found
    assert (record, "state-SEARCH_AT_GOAL.LOOK", "arrived", "cluster_SEARCH_AT_GOAL", "p1") in found
    assert (record, "outcome-FAILED", "failed", "", "p2") in found  # the first entry for `failed`, not the default's row
    rows = "found ← SCAN=OBJECT_FOUND", "arrived ← MOVE=succeeded", "failed ← MOVE∈{failed, failed_after_retrying}", "else → failed"
    node = next(n for n in graph_of(os.path.join(COMPOSITION, "move_while_scanning.toml")).nodes if n.kind == c.OUTCOME_MAP)
    assert [text for _, text in node.rows] == list(rows)


def test_without_preemption_the_concurrence_says_nothing_of_it(tmp_path):
    source = open(os.path.join(COMPOSITION, "move_while_scanning.toml"), encoding="utf-8").read()
    for name in ("scan.toml", "pick.toml"):
        shutil.copy(os.path.join(COMPOSITION, name), tmp_path / name)
    (tmp_path / "m.toml").write_text(source.replace('preempt = "on_decision"', 'preempt = "never"'), encoding="utf-8")
    assert "preempts" not in render_text(graph_of(tmp_path / "m.toml"), "dot")


@needs_dot
@pytest.mark.parametrize("depth,expanded,collapsed", [
    (0, set(), {"state-MOVE_WHILE_SCANNING", "state-PICK", "state-SEARCH_AT_GOAL"}),
    (1, {"cluster_MOVE_WHILE_SCANNING", "cluster_PICK", "cluster_SEARCH_AT_GOAL"}, {"state-MOVE_WHILE_SCANNING.SCAN"}),
    (2, {"cluster_MOVE_WHILE_SCANNING", "cluster_MOVE_WHILE_SCANNING.SCAN", "cluster_PICK", "cluster_SEARCH_AT_GOAL"}, set()),
])
def test_depth_collapses_deeper_composites_into_double_boxes(depth, expanded, collapsed):
    data = dot_json(example("move_while_scanning", depth=depth))
    assert set(clusters(data)) == expanded
    drawn = nodes(data)
    boxes = {i for i, n in drawn.items() if n.get("peripheries") == "2" and n.get("shape") != "ellipse"}
    assert boxes == collapsed
    if depth == 0:
        found = edges(data)
        assert ("state-PICK", "state-SEARCH_AT_GOAL", "NOTHING_TO_PICK", "", "") in found
        assert ("state-MOVE_WHILE_SCANNING", "state-PICK", "found", "", "") in found


def test_depth_is_an_option_of_the_command(tmp_path):
    out = tmp_path / "d.dot"
    done = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", "move_while_scanning.toml", "--depth", "0", "-o", str(out)],
                          cwd=COMPOSITION, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "cluster_" not in out.read_text(encoding="utf-8")
    bad = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", "move_while_scanning.toml", "--depth", "-1"],
                         cwd=COMPOSITION, capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "--depth" in bad.stderr


SUB = """sm_id = "sub"
states = ["A", "B", "C"]
outcomes = ["OK", "BAD"]
[state_descriptions.A]
state_module_name = "m"
state_class_name = "A"
initial_state = true
transitions = { succeeded = "OK", failed = "B" }
[state_descriptions.B]
state_module_name = "m"
state_class_name = "B"
transitions = { again = "B" }
[state_descriptions.C]
state_module_name = "m"
state_class_name = "C"
transitions = { succeeded = "OK", x = "NOPE" }
"""

ROOT_SPEC = """sm_id = "root"
states = ["S", "T", "IN"]
outcomes = ["DONE", "FAILED"]
[state_descriptions.S]
machine = "sub.toml"
initial_state = true
transitions = { OK = "T", BAD = "FAILED" }
[state_descriptions.T]
machine = "sub.toml"
transitions = { OK = "IN", BAD = "FAILED" }
[state_descriptions.IN]
transitions = { X = "DONE", Y = "FAILED" }
[state_descriptions.IN.machine]
states = ["Q", "R"]
outcomes = ["X", "Y"]
[state_descriptions.IN.machine.state_descriptions.Q]
state_module_name = "m"
state_class_name = "Q"
initial_state = true
transitions = { a = "X", b = "Y" }
[state_descriptions.IN.machine.state_descriptions.R]
state_module_name = "m"
state_class_name = "R"
transitions = { a = "X" }
"""


def test_lint_marks_findings_inside_clusters_including_referenced_files(tmp_path):
    (tmp_path / "sub.toml").write_text(SUB, encoding="utf-8")
    (tmp_path / "root.toml").write_text(ROOT_SPEC, encoding="utf-8")
    graph = graph_of(tmp_path / "root.toml")
    marks = {n.stable_id: n.marks for n in graph.nodes}
    for use in ("S", "T"):  # sub.toml's findings, reported once, marked in both uses
        assert g.TRAP in marks[f"state-{use}.B"]
        assert g.UNREACHABLE in marks[f"state-{use}.C"]
        assert g.UNDEFINED in marks[f"missing-{use}.NOPE"]
        assert g.UNREACHABLE in marks[f"outcome-{use}.BAD"]
    assert g.UNREACHABLE in marks["state-IN.R"]  # an inline machine's finding, in the root file
    assert not marks["state-IN.Q"] - {g.INITIAL}
    legend = dict(graph.legend)
    assert {g.TRAP, g.UNREACHABLE, g.UNDEFINED} <= set(legend)
    plain = c.build(validate_path(str(tmp_path / "root.toml")).spec, lint=False)
    assert not any(n.marks - {g.INITIAL, g.SUCCESS} for n in plain.nodes) and not plain.legend


def test_an_unreachable_composite_is_a_grey_cluster(tmp_path):
    (tmp_path / "sub.toml").write_text(SUB, encoding="utf-8")
    text = ROOT_SPEC.replace('transitions = { OK = "T", BAD = "FAILED" }', 'transitions = { OK = "IN", BAD = "FAILED" }')
    (tmp_path / "root.toml").write_text(text, encoding="utf-8")
    graph = graph_of(tmp_path / "root.toml")
    cluster = next(k for k in c.walk_clusters(graph.items) if k.path == ("T",))
    assert g.UNREACHABLE in cluster.marks
    assert 'graph [id="state-T", label="T — sub.toml", style="dashed,rounded,filled"' in render_text(graph, "dot")


def test_mermaid_composites_hold_their_states_and_parent_edges_leave_the_composite():
    text = example("pick_and_place", "mermaid")
    assert 'state "PICK — pick.toml" as c0' in text and "    state c0 {" in text
    assert "        [*] --> s1" in text  # the inner initial state, inside the composite
    assert "    s0 --> c0 : succeeded" in text  # into the composite itself
    assert "    c0 --> c1 : PICKED" in text and "    c0 --> o0 : NOTHING_TO_PICK" in text
    assert "        s3 --> x0 : succeeded" in text  # an inner edge, to the exit state
    assert "class x0,o0 success" in text


def test_mermaid_concurrence_has_one_region_per_branch_and_the_map_as_a_note():
    text = example("move_while_scanning", "mermaid")
    block = text[text.index("    state c0 {"): text.index('    state "PICK')]
    assert block.count("\n        --\n") == 1
    assert "note right of c0" in text and "else → failed" in text
    assert "    c0 --> c2 : found" in text
    assert "fork" not in text and " --> r" not in text


def test_flat_trees_are_drawn_without_clusters():
    result = validate_path(os.path.join(COMPOSITION, "pick_bottle_lucy.toml"))  # extends only: a flat tree
    assert result.spec is not None and not result.spec.is_composite
    text = render_text(c.build(result.spec, [result]), "dot")
    assert "compound" not in text and "cluster_" not in text


NESTED = """sm_id = "nested_conc"
states = ["BOTH", "NOINIT"]
outcomes = ["DONE", "FAILED"]
[state_descriptions.BOTH]
initial_state = true
transitions = { ok = "NOINIT", bad = "FAILED" }
[state_descriptions.BOTH.concurrence]
default_outcome = "bad"
[state_descriptions.BOTH.concurrence.branches.INNER.concurrence]
default_outcome = "no"
[state_descriptions.BOTH.concurrence.branches.INNER.concurrence.branches.B]
state_module_name = "m"
state_class_name = "B"
[state_descriptions.BOTH.concurrence.branches.INNER.concurrence.branches.C]
machine = "#small"
[state_descriptions.BOTH.concurrence.branches.INNER.concurrence.outcome_map]
yes = { B = "succeeded", C = "OK" }
[state_descriptions.BOTH.concurrence.branches.A]
state_module_name = "m"
state_class_name = "A"
[state_descriptions.BOTH.concurrence.outcome_map]
ok = { A = "succeeded", INNER = "yes" }
[state_descriptions.NOINIT]
machine = "#noinit"
transitions = { OK = "DONE" }
[machines.small]
states = ["S"]
outcomes = ["OK"]
[machines.small.state_descriptions.S]
state_module_name = "m"
state_class_name = "S"
initial_state = true
transitions = { succeeded = "OK" }
[machines.noinit]
states = ["S"]
outcomes = ["OK"]
[machines.noinit.state_descriptions.S]
state_module_name = "m"
state_class_name = "S"
transitions = { succeeded = "OK" }
"""


@needs_dot
def test_nested_concurrences_and_a_machine_without_initial_state(tmp_path):
    (tmp_path / "n.toml").write_text(NESTED, encoding="utf-8")
    graph = graph_of(tmp_path / "n.toml")
    data = dot_json(render_text(graph, "dot"))
    found = edges(data)
    # the inner concurrence's outcome map feeds the outer one's; an ∧ joins the branches of one entry
    assert {("outcome_map-BOTH.INNER", "outcome_map-BOTH", "", "", port) for port in ("p0", "p1")} <= set(found)
    assert ("fork-BOTH", "fork-BOTH.INNER", "", "cluster_BOTH.INNER", "") in found
    rows = next(n.rows for n in graph.nodes if n.stable_id == "outcome_map-BOTH")
    assert rows == (("p0", "ok ← A=succeeded ∧ INNER=yes"), ("p1", "else → bad"))
    # no initial state inside NOINIT (SM102): edges still enter its cluster, at its first state
    assert ("outcome_map-BOTH", "state-NOINIT.S", "ok", "cluster_NOINIT", "p0") in found
    mermaid = render_text(graph, "mermaid").splitlines()
    # the inner note sits in the region of the inner concurrence (the first one), not after the last region
    note, separator = mermaid.index("        note right of c1"), mermaid.index("        --")
    assert note < separator


def test_every_machine_draws_its_states_then_its_outcomes_then_its_undefined_targets(tmp_path):
    """One order for the root and for nested machines: the flat picture's, states, outcomes, missing."""
    (tmp_path / "sub.toml").write_text(SUB, encoding="utf-8")
    (tmp_path / "root.toml").write_text(ROOT_SPEC.replace('transitions = { X = "DONE", Y = "FAILED" }', 'transitions = { X = "DONE", Y = "GONE" }'), encoding="utf-8")
    graph = graph_of(tmp_path / "root.toml")
    root = [item.kind for item in graph.items if isinstance(item, g.Node)]
    assert root == [g.START, g.OUTCOME, g.OUTCOME, g.MISSING]
    sub = next(k for k in c.walk_clusters(graph.items) if k.path == ("S",))
    kinds = [item.kind for item in sub.items]
    assert kinds == [g.STATE] * 3 + [g.OUTCOME] * len([k for k in kinds if k == g.OUTCOME]) + [g.MISSING]
    assert [item.name for item in sub.items if item.kind == g.MISSING] == ["NOPE"]



@pytest.mark.parametrize("depth", [0, None])
def test_a_composed_picture_keeps_the_dot_layout_of_composites_even_with_every_composite_a_box(depth):
    """The layout follows whether composite states are drawn (as clusters or boxes), not whether clusters are."""
    from smdl.generate.diagram import layout

    graph = graph_of(os.path.join(COMPOSITION, "pick_and_place.toml"), depth=depth)
    assert graph.composed and layout.choose(graph, "sfdp").name == "dot-fast" and not layout.choose(graph).split_hubs
    assert 'compound="true", newrank="true"' in render_text(graph, "dot")
    flat = c.build(validate_path(os.path.join(COMPOSITION, "pick.toml")).spec)
    assert not flat.composed and layout.choose(flat, "sfdp").name == "sfdp"


# What an SM101 cuts off inside a nested machine is drawn grey, as its message says ------------

NESTED_TYPO = """sm_id = "typo_inside"
states = ["PICK"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.PICK]
initial_state = true
transitions = { PICKED = "DONE", FAILED = "FAILED" }

[state_descriptions.PICK.machine]
states = ["GRASP", "LIFT"]
outcomes = ["PICKED", "FAILED"]

[state_descriptions.PICK.machine.state_descriptions.GRASP]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = { succeeded = "LIFTT", failed_after_retrying = "FAILED" }

[state_descriptions.PICK.machine.state_descriptions.LIFT]
state_module_name = "m"
state_class_name = "C"
transitions = { succeeded = "PICKED", failed = "FAILED" }
"""


def test_a_typo_in_a_nested_machine_greys_what_it_cuts_off(tmp_path):
    import subprocess
    import sys

    spec = tmp_path / "typo.toml"
    spec.write_text(NESTED_TYPO)
    dot = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", str(spec), "-f", "dot"], capture_output=True, text=True, timeout=120)
    assert "`LIFT` and the outcome `PICKED` cannot be reached" in dot.stderr
    lines = {line.split(' id="')[1].split('"')[0]: line for line in dot.stdout.splitlines() if ' id="' in line and "[" in line}
    for grey in ("state-PICK.LIFT", "outcome-PICK.PICKED"):
        assert 'color="#9a9a9a"' in lines[grey] and "dashed" in lines[grey], lines[grey]
    for plain in ("state-PICK.GRASP", "outcome-PICK.FAILED", "outcome-FAILED"):
        assert "#9a9a9a" not in lines[plain], lines[plain]
    assert "cannot be reached because of an undefined target (SM101)" in dot.stdout
