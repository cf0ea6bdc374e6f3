"""SM129: machines and concurrences nest at most 100 levels. Every command handles a spec at the
limit (real processes: their stack is what matters), and refuses one past it with a clear
message, never a traceback; validate reports it once, where the nesting passes the limit."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from smdl.checks.depth import MAX_DEPTH, depth
from smdl.validate.pipeline import validate_text

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)])}
LEAF = 'state_module_name = "runtime_support.faults", state_class_name = "Returns", transitions = { done = "DONE" }'


def machine(index, body):
    return f'm{index} = {{ states = ["S"], outcomes = ["DONE"], state_descriptions = {{ S = {{ initial_state = true, {body} }} }} }}'


def nested(levels, shape="machines"):
    """A spec whose state S nests ``levels`` levels: named machines each running the next
    (``machines``), or each machine's S a concurrence whose one branch runs the next machine
    (``concurrences``: two levels per machine, a machine state at the end when ``levels`` is even)."""
    lines = ['sm_id = "deep"', 'states = ["S"]', 'outcomes = ["DONE"]', "[state_descriptions.S]",
             "initial_state = true", 'machine = "#m1"', 'transitions = { DONE = "DONE" }', "[machines]"]
    index, left = 1, levels - 1  # S itself is the first level
    while left:
        if shape == "concurrences" and left >= 2:
            lines.append(machine(index, f'transitions = {{ ok = "DONE", no = "DONE" }}, concurrence = {{ default_outcome '
                                        f'= "no", outcome_map = {{ ok = {{ B = "DONE" }} }}, branches = {{ B = {{ machine '
                                        f'= "#m{index + 1}" }} }} }}'))
            left -= 2
        else:
            lines.append(machine(index, f'machine = "#m{index + 1}", transitions = {{ DONE = "DONE" }}'))
            left -= 1
        index += 1
    lines.append(machine(index, LEAF))
    return "\n".join(lines) + "\n"


def test_the_generated_specs_nest_as_many_levels_as_asked():
    for shape in ("machines", "concurrences"):
        for levels in (1, 2, 7, MAX_DEPTH):
            spec = validate_text(nested(levels, shape), "deep.toml").spec
            assert depth(spec.descriptions["S"]) == levels, (shape, levels)


def smdl(*args, cwd):
    return subprocess.run([sys.executable, "-m", "smdl", *map(str, args)], capture_output=True, text=True, env=ENV,
                          cwd=cwd, timeout=300)


def commands(spec, folder):
    """Every command that reads a spec, as (name, argv)."""
    return [
        ("run", ["run", spec, "--path", TESTS, "--events", folder / "e.jsonl"]),
        ("render dot", ["render", "diagram", spec, "-f", "dot", "-o", folder / "d.dot"]),
        ("render mermaid", ["render", "diagram", spec, "-f", "mermaid", "-o", folder / "d.mmd"]),
        ("generate executor", ["generate", "executor", spec, "-o", folder / "deep_executor.py"]),
        ("export scxml", ["export", "scxml", spec, "-o", folder / "d.scxml"]),
        ("generate tests", ["generate", "tests", spec, "-o", folder / "generated"]),
    ]


@pytest.mark.parametrize("shape", ["machines", pytest.param("concurrences", marks=pytest.mark.slow)])
def test_every_command_handles_the_limit(tmp_path, shape):
    spec = tmp_path / "deep.toml"
    spec.write_text(nested(MAX_DEPTH, shape), encoding="utf-8")
    checked = smdl("validate", spec, cwd=tmp_path)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    for what, argv in commands(spec, tmp_path):
        done = smdl(*argv, cwd=tmp_path)
        assert done.returncode == 0, (what, done.stderr[-2000:])
        assert "Traceback" not in done.stderr, what
    last = json.loads((tmp_path / "e.jsonl").read_text(encoding="utf-8").splitlines()[-1])
    assert last["result"] == "FINISHED"
    executor = subprocess.run([sys.executable, str(tmp_path / "deep_executor.py"), "--path", str(TESTS)],
                              capture_output=True, text=True, env=ENV, timeout=300)
    assert executor.returncode == 0, executor.stderr[-2000:]
    assert "FINISHED" in executor.stderr


@pytest.mark.parametrize(("shape", "levels"), [("machines", MAX_DEPTH + 1), ("concurrences", MAX_DEPTH + 1),
                                               pytest.param("machines", 1000, marks=pytest.mark.slow)])
def test_every_command_refuses_past_the_limit(tmp_path, shape, levels):
    spec = tmp_path / "deep.toml"
    spec.write_text(nested(levels, shape), encoding="utf-8")
    checked = smdl("validate", spec, "-f", "json", cwd=tmp_path)
    assert checked.returncode == 1
    findings = [d for f in json.loads(checked.stdout)["files"] for d in f["diagnostics"]]
    assert [d["code"] for d in findings] == ["SM129"], findings
    assert f"nests machines and concurrences {MAX_DEPTH + 1} levels deep" in findings[0]["message"]
    for what, argv in commands(spec, tmp_path):
        done = smdl(*argv, cwd=tmp_path)
        assert done.returncode == 2, (what, done.stderr[-2000:])
        assert "Traceback" not in done.stderr and "SM129" in done.stderr, what


def test_the_finding_is_where_the_nesting_passes_the_limit():
    text = nested(MAX_DEPTH + 5)
    found = validate_text(text, "deep.toml").diagnostics
    assert [(d.code, d.line) for d in found] == [("SM129", text.splitlines().index(machine(
        4, 'machine = "#m5", transitions = { DONE = "DONE" }')) + 1)]


def test_the_library_refuses_past_the_limit():
    import smdl

    with pytest.raises(smdl.SpecError, match="SM129"):
        smdl.loads(nested(MAX_DEPTH + 1))
