"""The files of a generated suite for a composed spec (design section 9).

One machine-test module per distinct machine definition (:mod:`smdl.generate.testgen.tree`),
run alone as bound at its first use: covering runs and shortest runs per outcome of its
own transitions with every composite state scripted whole; integration tests of its
``machine`` states (:mod:`smdl.generate.testgen.composite`); tests of its concurrences
(:mod:`smdl.generate.testgen.concurrence`). One state-test skeleton per leaf use (path), with the
arguments bound there. A flat spec is a tree of one machine of leaves: its one module is
:func:`smdl.generate.testgen.files.flat_machine_module`, its skeletons are made here.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from smdl.generate.codegen.literal import needs_datetime, python_literal
from smdl.generate.testgen.composite import machine_state_plans
from smdl.generate.testgen.concurrence import HELD, concurrence_plans
from smdl.generate.testgen.files import (
    SMDL_OWNED,
    USER_OWNED,
    Planned,
    _hashed,
    _slugs,
    _wrapped,
    flat_machine_module,
    shown,
    slug,
    state_file,
)
from smdl.generate.testgen.paths import PREEMPT, cover, outcome_runs
from smdl.generate.testgen.script import Script
from smdl.generate.testgen.tree import definitions, extends_chain, path_text


def plan(spec, spec_path, outdir, target: str = "runtime") -> list:
    """Every file of the suite for ``spec``, with its text: one machine-test module per
    definition (the whole machine for a tree of one machine of leaves), then one per leaf.

    :mod:`smdl.generate.testgen.files` writes or checks them.
    """
    from smdl.generate.codegen.executor_tree import source_files
    from smdl.generate.templating import render

    outdir = Path(outdir)
    spec_rel = Path(os.path.relpath(os.path.abspath(spec_path), os.path.abspath(outdir))).as_posix()
    found = definitions(spec, os.path.basename(str(spec_path)))
    names = _machine_names(found)
    planned = []
    if not spec.is_composite:
        planned.append(Planned(outdir / names[0], flat_machine_module(spec, spec_path, spec_rel, target), SMDL_OWNED))
    else:
        sources = source_files(spec, str(spec_path))
        for definition, name in zip(found, names, strict=True):
            context = _context(definition, spec_rel, target, sources)
            planned.append(Planned(outdir / name, render("tests/composed_test.py.j2", **context), SMDL_OWNED))
    leaves = _leaves(spec)
    for (where, leaf), state_slug in zip(leaves.items(), _slugs(list(leaves)).values(), strict=True):
        path = state_file(spec, outdir, state_slug)
        text = render("tests/state_test.py.j2", **_leaf_context(leaf, where, spec_rel))
        planned.append(Planned(path, text, USER_OWNED, where))
    return planned


def _machine_names(found) -> list:
    """``test_<sm_id>__machine.py`` per definition; two definitions with one ``sm_id`` are told apart by a hash."""
    counts: dict = {}
    for definition in found:
        counts[slug(definition.spec.sm_id)] = counts.get(slug(definition.spec.sm_id), 0) + 1
    names = []
    for i, definition in enumerate(found):
        part = slug(definition.spec.sm_id)
        if counts[part] > 1 and i > 0:
            part = _hashed(f"{definition.spec.sm_id}\0{path_text(definition.path)}")
        names.append(f"test_{part}__machine.py")
    return names


def _from_run(definition, run) -> Script:
    """A covering (or per-outcome) run of :mod:`smdl.generate.testgen.paths` as a script: every state faked."""
    script = Script(definition)
    script.scripted(set())
    script.walk(run.steps)
    if run.stop is not None:
        script.visit(run.stop, PREEMPT, None)
        script.result = "PREEMPTED"
    else:
        script._end(run.outcome)
    return script


def _test(name, script, covers) -> dict:
    context = script.context(name)
    context["covers"] = _wrapped(f"{name} covers:", covers)
    context["held_map"] = dict(script.held)
    context["asked"] = {name: True for name in script.held}
    context["parent_steps"] = [step for step in script.steps if "/" not in step[0]]
    return context


def _step_text(step) -> str:
    return f"{shown(step.state)} --{shown(step.outcome)}--> {shown(step.target)}"


def _context(definition, spec_rel, target, sources) -> dict:
    spec = definition.spec
    runs = cover(spec)
    finals = outcome_runs(spec)
    width = len(str(len(runs.runs)))
    tests = []
    for i, run in enumerate(runs.runs):
        covered = [_step_text(s) for s in run.steps]
        if run.stop is not None:
            covered.append(f"then preempted in {shown(run.stop)} (no outcome is reachable from it)")
        tests.append(_test(f"test_covering_run_{i + 1:0{width}d}", _from_run(spec, run), covered))
    outcome_slugs = _slugs(list(finals))
    for outcome, run in finals.items():
        tests.append(_test(f"test_reaches_outcome_{outcome_slugs[outcome]}", _from_run(spec, run),
                           [_step_text(s) for s in run.steps]))
    uncoverable = [f"Not coverable (its state cannot be reached from the initial state): {_step_text(s)}"
                   for s in runs.uncoverable]
    state_slugs = _slugs(list(spec.descriptions))
    composite_tests = []
    for name, state in spec.descriptions.items():
        if state.kind == "machine":
            slugs = _slugs(list(state.machine.outcomes))
            found = machine_state_plans(spec, name, lambda o, s=state_slugs[name], m=slugs: f"test_uses_{s}__{m[o]}")
        elif state.kind == "concurrence":
            slugs = _slugs(list(state.concurrence.outcome_map))
            found = concurrence_plans(spec, name, lambda e, s=state_slugs[name], m=slugs:
                                      f"test_concurrence_{s}__" + (f"entry_{m[e]}" if e is not None else "default"))
        else:
            continue
        uncoverable += [f"Not coverable: {line}" for line in found.uncoverable]
        composite_tests += [_test(test_name, script, script.covers) for test_name, script in found.tests]
    total = len(runs.transitions)
    taken = total - len(runs.uncoverable)
    percent = 100.0 if total == 0 else 100.0 * taken / total
    where = path_text(definition.path)
    return {
        "spec_rel": spec_rel,
        "spec_shown": shown(spec_rel),
        "target": target,
        "sm_shown": shown(spec.sm_id),
        "label": reference_shown(definition.label),
        "path": list(definition.path),
        "where": shown(where) if where else "the root",
        "uses": _wrapped("Used at:", [shown(path_text(p)) if p else "the root" for p in definition.uses]),
        "other_uses": [list(p) for p in definition.uses[1:]],
        "chain": [reference_shown(ref) for ref in extends_chain(spec, definition.label)],
        "sources": [shown(name) for name in sources],
        "states": list(spec.descriptions),
        "tests": _unique(tests + composite_tests),
        "taken": taken,
        "total": total,
        "percent": f"{percent:.0f}" if percent in (0.0, 100.0) else f"{percent:.1f}",
        "runs": len(runs.runs),
        "steps": runs.length,
        "uncoverable": uncoverable,
        "unreached": [shown(o) for o in dict.fromkeys(spec.outcomes) if o not in finals],
        "held_outcome": HELD,
    }


def reference_shown(reference: str) -> str:
    """A reference in a comment: bare when plain (``pick.toml#place``), else its repr."""
    return reference if re.fullmatch(r"[A-Za-z0-9_.\-/#]+", reference) else repr(reference)


def _unique(tests) -> list:
    seen: set = set()
    for test in tests:
        name, n = test["name"], 2
        while test["name"] in seen:
            test["name"] = f"{name}_{n}"
            n += 1
        seen.add(test["name"])
    return tests


def _leaves(root) -> dict:
    """Every leaf use, by path text: ``(machine, state or branch, arguments, outcomes, hint)``."""
    found: dict = {}

    def visit(machine, prefix):
        for name, state in machine.descriptions.items():
            where = (*prefix, name)
            if state.kind == "leaf":
                hints = {o: (f"the machine then goes on to state {shown(t)}" if t in machine.descriptions
                             else f"the machine then ends with outcome {shown(t)}")
                         for o, t in state.transitions.items()}
                found[path_text(where)] = (machine, state, machine.state_arguments(name), hints)
            elif state.kind == "machine":
                visit(state.machine, where)
            else:
                branches(machine, state, where)

    def branches(machine, state, where):
        concurrence = state.concurrence
        for name, branch in concurrence.branches.items():
            at = (*where, name)
            if branch.kind == "leaf":
                arguments = dict(machine.arguments)
                arguments.update(branch.arguments)
                named = [o for wanted in concurrence.outcome_map.values() for o in wanted.get(name, ())]
                hints = {o: f"as a branch of concurrence {shown(path_text(where))}" for o in dict.fromkeys(named)}
                found[path_text(at)] = (machine, branch, arguments, hints)
            elif branch.kind == "machine":
                visit(branch.machine, at)
            else:
                branches(machine, branch, at)

    visit(root, ())
    return found


def _leaf_context(leaf, where, spec_rel) -> dict:
    machine, state, arguments, hints = leaf
    return {
        "sm_id": machine.sm_id,
        "sm_shown": shown(machine.sm_id),
        "state": state.name,
        "state_shown": shown(state.name),
        "path_shown": shown(where) if "/" in where else "",
        "module": state.module,
        "class_name": state.class_name,
        "where": shown(f"{state.module}.{state.class_name}"),
        "arguments": python_literal(arguments),
        "needs_datetime": needs_datetime(arguments),
        "spec_shown": shown(spec_rel),
        "outcomes": [
            {"outcome": outcome, "name": f"test_returns_{value}", "hint": hints[outcome]}
            for outcome, value in _slugs(list(hints)).items()
        ],
    }
