"""Diagrams of a concurrence as a branch of a concurrence: a dashed cluster inside the outer one,
with its own fork bar and outcome map, whose rows feed the outer map; collapsed by ``--depth``."""

from __future__ import annotations

import os

import pytest

from tests.test_diagram_compose import clusters, dot_json, edges, example, needs_dot, nodes

OUTER, WATCH = "APPROACH_AND_WATCH", "APPROACH_AND_WATCH.WATCH"
NAME = "nested_concurrence"


@needs_dot
def test_the_inner_concurrence_is_a_dashed_cluster_inside_the_outer_one_with_its_own_fork_and_map():
    data = dot_json(example(NAME))
    inside = clusters(data)
    assert set(inside) == {f"cluster_{OUTER}", f"cluster_{WATCH}", f"cluster_{WATCH}.SCAN", "cluster_PICK"}
    assert inside[f"cluster_{WATCH}"] == {
        f"fork-{WATCH}", f"state-{WATCH}.OBSTACLES", f"outcome_map-{WATCH}",
        *inside[f"cluster_{WATCH}.SCAN"],
    }
    assert inside[f"cluster_{WATCH}"] < inside[f"cluster_{OUTER}"]
    assert f"state-{WATCH}.SCAN.DETECT" in inside[f"cluster_{WATCH}.SCAN"]
    labels = {o["name"]: (o["label"], o["style"]) for o in data["objects"] if o["name"].startswith("cluster_")}
    assert labels[f"cluster_{WATCH}"] == ("WATCH — concurrence, first decision preempts", "dashed,rounded,filled")
    assert f"state-{WATCH}" not in nodes(data)  # a composite is never also drawn as a node
    found = edges(data)
    assert (f"fork-{OUTER}", f"fork-{WATCH}", "", f"cluster_{WATCH}", "") in found  # the outer fork starts it
    assert (f"fork-{WATCH}", f"state-{WATCH}.SCAN.LOOK", "", f"cluster_{WATCH}.SCAN", "") in found
    # each row of the inner map (an outcome of the branch) feeds the outer map
    assert {e[4] for e in found if e[:2] == (f"outcome_map-{WATCH}", f"outcome_map-{OUTER}")} == {"p0", "p1", "p2"}
    assert (f"outcome-{WATCH}.SCAN.OBJECT_FOUND", f"outcome_map-{WATCH}", "", "", "") in found
    assert ("state-BACK_OFF", f"fork-{OUTER}", "succeeded", f"cluster_{OUTER}", "") in found


def test_the_outcome_maps_list_their_rows_in_document_order():
    text = example(NAME)
    inner = "obstacle ← OBSTACLES=obstacle", "cup_seen ← SCAN=OBJECT_FOUND", "else → nothing"
    outer = "arrived ← DRIVE=succeeded", "found ← WATCH=cup_seen", "blocked ← WATCH=obstacle"
    for rows in (inner, outer):
        positions = [text.index(row) for row in rows]
        assert positions == sorted(positions)


@needs_dot
@pytest.mark.parametrize(("depth", "expanded", "boxes"), [
    (1, {f"cluster_{OUTER}", "cluster_PICK"}, {f"state-{WATCH}"}),
    (2, {f"cluster_{OUTER}", f"cluster_{WATCH}", "cluster_PICK"}, {f"state-{WATCH}.SCAN"}),
])
def test_depth_collapses_the_inner_concurrence_into_a_double_box(depth, expanded, boxes):
    data = dot_json(example(NAME, depth=depth))
    assert set(clusters(data)) == expanded
    drawn = nodes(data)
    assert {i for i, n in drawn.items() if n.get("peripheries") == "2" and n.get("shape") != "ellipse"} == boxes


def test_mermaid_nests_the_inner_concurrence_as_a_region_with_its_own_regions_and_note():
    lines = [line.strip() for line in example(NAME, "mermaid").splitlines()]
    outer = lines.index("state c0 {")
    inner = lines.index("state c1 {")
    assert lines[outer - 1] == f'state "{OUTER} — concurrence, first decision preempts" as c0'
    assert lines[inner - 1] == 'state "WATCH — concurrence, first decision preempts" as c1'
    assert outer < lines.index("--") < inner  # WATCH is the second region of the outer concurrence
    assert "--" in lines[inner + 1:lines.index("state c2 {")]  # OBSTACLES | SCAN inside WATCH
    notes = [i for i, line in enumerate(lines) if line.startswith("note right of")]
    assert [lines[i] for i in notes] == ["note right of c1", "note right of c0"]
    assert lines[notes[0] + 1] == "obstacle ← OBSTACLES#61;obstacle"


def test_the_picture_of_the_example_is_written_by_the_command(tmp_path):
    from click.testing import CliRunner

    from smdl.cli import cli

    folder = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples", "composition")
    out = tmp_path / "n.mmd"
    done = CliRunner().invoke(cli, ["render", "diagram", os.path.join(folder, f"{NAME}.toml"), "-o", str(out)],
                              catch_exceptions=False)
    assert done.exit_code == 0, done.output
    assert out.read_text(encoding="utf-8") == example(NAME, "mermaid")
