"""Composed diagrams of odd input: hostile names, every bad example, Hypothesis names, Mermaid's parser."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from xml.etree import ElementTree

import pytest
from conftest import examples
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram import render_text
from smdl.rules.diagnostics import quote
from smdl.validate.pipeline import validate_path, validate_text
from tests.test_diagram_compose import (
    COMPOSED,
    COMPOSITION,
    NESTED,
    ROOT,
    SVG,
    dot_json,
    example,
    graph_of,
    needs_dot,
    nodes,
)

HOSTILE_NAMES = ['A "quoted" }', "back\\slash\\N", "new\nline", "end note", "x --> y", "<b>&amp;</b>", "ü.dot", "PICK.GRASP"]


def _hostile_spec(tmp_path):
    inner = HOSTILE_NAMES
    rows = [
        'sm_id = "hostile"',
        'states = ["PICK", "PICK.GRASP"]',
        'outcomes = ["DONE"]',
        '[state_descriptions."PICK.GRASP"]',
        'state_module_name = "m"',
        'state_class_name = "C"',
        'transitions = { succeeded = "DONE" }',
        "[state_descriptions.PICK]",
        "initial_state = true",
        f'transitions = {{ {quote(inner[0])} = "PICK.GRASP", {quote(inner[1])} = "DONE" }}',
        "[state_descriptions.PICK.machine]",
        f"states = [{', '.join(quote(n) for n in inner[2:])}]",
        f"outcomes = [{', '.join(quote(n) for n in inner[:2])}]",
    ]
    for number, name in enumerate(inner[2:]):
        rows += [
            f"[state_descriptions.PICK.machine.state_descriptions.{quote(name)}]",
            'state_module_name = "m"',
            'state_class_name = "C"',
            *(["initial_state = true"] if number == 0 else []),
            f'transitions = {{ succeeded = {quote(inner[number + 3] if number + 3 < len(inner) else inner[0])}, failed = {quote(inner[1])} }}',
        ]
    path = tmp_path / "hostile.toml"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


@needs_dot
def test_hostile_names_inside_composites_are_escaped(tmp_path):
    path = _hostile_spec(tmp_path)
    result = validate_path(str(path))
    assert result.spec is not None and result.spec.is_composite, [d.message for d in result.diagnostics]
    graph = c.build(result.spec, [result])
    data = dot_json(render_text(graph, "dot"))
    drawn = nodes(data)
    ids = [o["id"] for o in data["objects"] if "id" in o]
    assert len(ids) == len(set(ids))
    # a state `PICK.GRASP` of the root and `GRASP` inside `PICK` would both be `PICK.GRASP` if `.` were kept
    assert "state-PICK-2e-GRASP" in drawn
    svg = ElementTree.fromstring(subprocess.run(["dot", "-Tsvg"], input=render_text(graph, "dot").encode(), capture_output=True, check=True).stdout)
    for name in HOSTILE_NAMES[2:]:  # each inner state shows its name literally, line by line
        group = [e for e in svg.iter(SVG + "g") if e.get("id") == g.stable_id(g.STATE, ("PICK", name))]
        assert len(group) == 1, name
        assert [t.text for t in group[0].iter(SVG + "text")] == name.split("\n")
    for name in HOSTILE_NAMES[:2]:
        group = [e for e in svg.iter(SVG + "g") if e.get("id") == g.stable_id(g.OUTCOME, ("PICK", name))]
        assert [t.text for t in group[0].iter(SVG + "text")] == [name]
    assert next(o for o in data["objects"] if o["name"] == "cluster_PICK")["label"] == "PICK — inline"
    mermaid = render_text(graph, "mermaid")
    assert "end note" not in [line.strip() for line in mermaid.splitlines()] and "x --> y" not in mermaid and '"quoted"' not in mermaid
    for line in mermaid.splitlines():
        if line.strip().startswith("state \""):
            assert line.count('"') == 2, line


def _drawable():
    """Every composed example and bad example whose root machine could be built."""
    folders = [COMPOSITION, os.path.join(ROOT, "examples", "invalid"), os.path.join(ROOT, "examples", "invalid", "parts")]
    found = []
    for folder in folders:
        for name in sorted(os.listdir(folder)):
            if name.endswith(".toml"):
                found.append(os.path.join(folder, name))
    return found


@needs_dot
def test_every_composed_and_bad_example_is_drawn_and_parsed():
    drawn = 0
    for path in _drawable():
        result = validate_path(path)
        if result.spec is None or not result.spec.is_composite:
            continue
        drawn += 1
        for depth in (None, 0):
            graph = c.build(result.spec, [result, *result.others], depth=depth)
            dot_json(render_text(graph, "dot"))
            assert render_text(graph, "mermaid").startswith("%% State diagram")
    assert drawn >= 10


HOSTILE_TEXT = st.one_of(st.sampled_from(HOSTILE_NAMES), st.text(st.characters(blacklist_categories=["Cs"]), min_size=1, max_size=10))


def _random_composite(names) -> str:
    """A root with an inline machine whose states are ``names`` and a concurrence whose branches are too."""
    states = list(dict.fromkeys(names))
    rows = ['sm_id = "random"', 'states = ["PICK", "BOTH"]', 'outcomes = ["DONE"]',
            "[state_descriptions.PICK]", "initial_state = true", 'transitions = { OK = "BOTH" }',
            "[state_descriptions.PICK.machine]", f"states = [{', '.join(quote(s) for s in states)}]", 'outcomes = ["OK"]']
    for number, state in enumerate(states):
        target = states[number + 1] if number + 1 < len(states) else "OK"
        rows += [f"[state_descriptions.PICK.machine.state_descriptions.{quote(state)}]", 'state_module_name = "m"',
                 'state_class_name = "C"', *(["initial_state = true"] if number == 0 else []), f"transitions = {{ succeeded = {quote(target)} }}"]
    rows += ["[state_descriptions.BOTH]", f"transitions = {{ {quote(states[0])} = \"DONE\", other = \"DONE\" }}",
             "[state_descriptions.BOTH.concurrence]", 'default_outcome = "other"']
    for state in states:
        rows += [f"[state_descriptions.BOTH.concurrence.branches.{quote(state)}]", 'state_module_name = "m"', 'state_class_name = "C"']
    rows += ["[state_descriptions.BOTH.concurrence.outcome_map]", f"{quote(states[0])} = {{ {quote(states[0])} = {quote(states[-1])} }}"]
    return "\n".join(rows) + "\n"


@needs_dot
@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(HOSTILE_TEXT, min_size=1, max_size=4))
def test_any_names_inside_composites_are_drawn_by_graphviz_and_mermaid(names):
    result = validate_text(_random_composite(names))
    assume(result.spec is not None and result.spec.is_composite)
    graph = c.build(result.spec, [result])
    data = dot_json(render_text(graph, "dot"))
    drawn = nodes(data)
    for state in dict.fromkeys(names):
        if state in result.spec.descriptions["PICK"].machine.descriptions:
            assert g.stable_id(g.STATE, ("PICK", state)) in drawn
        assert g.stable_id(g.STATE, ("BOTH", state)) in drawn
    ids = [o["id"] for o in data["objects"] if "id" in o]
    assert len(ids) == len(set(ids))
    mermaid = render_text(graph, "mermaid").splitlines()
    assert sum(1 for line in mermaid if line.strip() == "end note") == 1  # only the outcome map's own
    for line in mermaid:
        if line.lstrip().startswith('state "'):
            assert line.count('"') == 2, line


MERMAID_DIR = os.environ.get("SMDL_MERMAID_DIR", "")  # a folder with node_modules/mermaid and node_modules/jsdom


@pytest.mark.skipif(not (shutil.which("node") and os.path.isdir(os.path.join(MERMAID_DIR, "node_modules", "mermaid"))),
                    reason="set SMDL_MERMAID_DIR to a folder where `npm install mermaid jsdom` was run, to parse Mermaid output")
def test_mermaid_parses_every_composed_picture(tmp_path):
    (tmp_path / "n.toml").write_text(NESTED, encoding="utf-8")
    pictures = {f"{name}-{depth}": example(name, "mermaid", depth=depth) for name in COMPOSED for depth in (None, 0, 1)}
    pictures["nested"] = render_text(graph_of(tmp_path / "n.toml"), "mermaid")
    hostile = validate_path(str(_hostile_spec(tmp_path)))
    pictures["hostile"] = render_text(c.build(hostile.spec, [hostile]), "mermaid")
    files = []
    for name, text in pictures.items():
        (tmp_path / f"{name}.mmd").write_text(text, encoding="utf-8")
        files.append(str(tmp_path / f"{name}.mmd"))
    (tmp_path / "broken.mmd").write_text("stateDiagram-v2\n    state c0 {\n    s1 -->\n", encoding="utf-8")
    script = open(os.path.join(ROOT, "tests", "mermaid_parse.mjs"), encoding="utf-8").read()
    run = [shutil.which("node") or "node", "--input-type=module", "-"]
    broken = subprocess.run([*run, str(tmp_path / "broken.mmd")], input=script, cwd=MERMAID_DIR, capture_output=True, text=True, timeout=120, check=False)
    assert broken.returncode == 1 and "FAIL" in broken.stdout  # the parser does reject bad text
    done = subprocess.run([*run, *files], input=script, cwd=MERMAID_DIR, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_library_is_refused_with_a_message_that_says_so(tmp_path):
    library = tmp_path / "lib.toml"
    library.write_text('[machines.a]\nstates = ["S"]\noutcomes = ["OK"]\n[machines.a.state_descriptions.S]\nstate_module_name = "m"\n'
                       'state_class_name = "S"\ninitial_state = true\ntransitions = { succeeded = "OK" }\n', encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "smdl", "render", "diagram", str(library)], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == f"smdl: {library} is a library of machines (only `[machines]`): it has no root machine to draw\n"
