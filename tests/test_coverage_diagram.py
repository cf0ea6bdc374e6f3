"""``smdl runs coverage SPEC --diagram OUT.svg`` (issue 14): smdl's own diagram with each
transition's count, the ones no stored run took dashed."""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from store_support import CONCURRENT_GATE, SPEC

from smdl.generate.diagram import graph as g
from smdl.generate.diagram.compose import build
from smdl.generate.diagram.coverage import with_coverage
from smdl.validate import Session, Source

TESTS = Path(__file__).parent
SVG = "{http://www.w3.org/2000/svg}"
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz' dot is not installed")

# B's two outcomes lead to the same state: drawn as one edge, split when only one is taken
MERGED = '''sm_id = "merged"
states = ["A", "B"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
initial_state = true
transitions = { again = "B", next = "B" }

[state_descriptions.B]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
transitions = { again = "DONE", next = "DONE" }
'''


def smdl(*args):
    return subprocess.run([sys.executable, "-m", "smdl", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def stored(tmp_path, text, name="machine.toml", runs=1):
    spec, db = tmp_path / name, tmp_path / "runs.db"
    spec.write_text(text)
    for _ in range(runs):
        done = smdl("run", spec, "--path", TESTS, "--store", db, "-q")
        assert done.returncode == 0, done.stderr
    return spec, db


def edges(svg: Path) -> list[tuple[str, bool]]:
    """Each labelled edge's label text and whether it is drawn dashed, sorted."""
    found = []
    for group in ET.parse(svg).getroot().iter(f"{SVG}g"):
        if group.get("class") != "edge":
            continue
        label = " ".join(text.text or "" for text in group.iter(f"{SVG}text"))
        if label:
            found.append((label, any(path.get("stroke-dasharray") for path in group.iter(f"{SVG}path"))))
    return sorted(found)


@needs_dot
def test_untaken_transitions_are_dashed_and_taken_ones_counted(tmp_path):
    spec, db = stored(tmp_path, CONCURRENT_GATE, runs=2)
    out = tmp_path / "coverage.svg"
    done = smdl("runs", "coverage", spec, "--store", db, "--diagram", out)
    assert done.returncode == 0, done.stderr
    assert "4 of 5 transition(s) taken in 2 stored run(s)" in done.stdout  # the text report is unchanged
    drawn = edges(out)
    assert drawn == [("again (4x)", False), ("failed", True), ("next (2x)", False), ("next (2x)", False),
                     ("passed (2x)", False)]
    assert "never taken in 2 stored run(s)" in out.read_text()


@needs_dot
def test_an_edge_of_several_outcomes_is_split_into_taken_and_untaken(tmp_path):
    spec, db = stored(tmp_path, MERGED)
    out = tmp_path / "coverage.svg"
    assert smdl("runs", "coverage", spec, "--store", db, "--diagram", out).returncode == 0
    # A and B each: one solid edge `next (1x)`, one dashed `again`, where the plain diagram draws one edge
    assert edges(out) == [("again", True), ("again", True), ("next (1x)", False), ("next (1x)", False)]


@needs_dot
def test_transitions_inside_nested_machines_are_counted_on_the_diagram(tmp_path):
    from store_support import NESTED_GATE

    spec, db = stored(tmp_path, NESTED_GATE)
    out = tmp_path / "coverage.svg"
    assert smdl("runs", "coverage", spec, "--store", db, "--diagram", out).returncode == 0
    drawn = edges(out)
    assert not any(dashed for _, dashed in drawn)  # every transition ran
    assert ("FINISHED (1x)", False) in drawn and ("again (2x)", False) in drawn


def test_with_no_runs_every_transition_is_untaken():
    checked = Session().validate(Source("machine.toml", SPEC))
    graph = with_coverage(build(checked.spec, checked.results, lint=False), {}, 0)
    labelled = [edge for edge in graph.edges if edge.labels]
    assert labelled and all(g.UNTAKEN in edge.marks for edge in labelled)
    assert graph.legend[-1] == (g.UNTAKEN, "never taken in 0 stored run(s)")


def test_counts_split_a_merged_edge():
    checked = Session().validate(Source("machine.toml", MERGED))
    graph = with_coverage(build(checked.spec, checked.results, lint=False), {(("A",), "next"): 3}, 3)
    from_a = [(edge.labels, g.UNTAKEN in edge.marks) for edge in graph.edges if edge.labels and edge.source == "s0"]
    assert from_a == [(("next (3x)",), False), (("again",), True)]


@pytest.mark.parametrize("name", ["out.dot", "out.txt", "out"])
def test_a_diagram_that_is_not_svg_png_or_pdf_is_a_usage_error(tmp_path, name):
    spec, db = tmp_path / "machine.toml", tmp_path / "runs.db"
    spec.write_text(SPEC)
    done = smdl("runs", "coverage", spec, "--store", db, "--diagram", tmp_path / name)
    assert done.returncode == 2 and "name an .svg, .png or .pdf file" in done.stderr
    assert not (tmp_path / name).exists()
