"""The files of a generated suite, and writing them without losing a user's work.

The machine-test module is smdl's: fully generated, rewritten every time. A state-test
module is the user's from the moment it exists: it is created once and then left
alone, unless ``--force`` says otherwise (and then we say what was replaced).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
from pathlib import Path
from typing import NamedTuple

SMDL_OWNED = "smdl"  # rewritten on every run
USER_OWNED = "user"  # created once, never overwritten without --force

TARGETS = ("runtime", "executor")


class Planned(NamedTuple):
    path: Path
    text: str
    owner: str
    state: str = ""


def slug(name: str) -> str:
    """A file-name and identifier part for ``name``; odd names get a short hash to stay distinct."""
    base = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "x"
    if not re.fullmatch(r"[A-Za-z0-9_]+", name):
        base += "_" + hashlib.sha1(name.encode("utf-8")).hexdigest()[:6]
    return base


def _slugs(names) -> dict:
    """Slugs for several names, made distinct when two fold to the same one (``Pick``, ``PICK``)."""
    first = {name: slug(name) for name in names}
    counts: dict = {}
    for value in first.values():
        counts[value] = counts.get(value, 0) + 1
    return {
        name: value if counts[value] == 1 else f"{value}_{hashlib.sha1(name.encode('utf-8')).hexdigest()[:6]}"
        for name, value in first.items()
    }


def shown(name: str) -> str:
    """A name in a comment: bare when plain, else its Python repr (never a raw newline)."""
    return name if re.fullmatch(r"[A-Za-z0-9_.\-/]+", name) else repr(name)


def literal(value) -> str:
    """Python source for a TOML value (``repr``, except floats that have no literal)."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"float({str(value)!r})"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k!r}: {literal(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(literal(v) for v in value) + "]"
    return repr(value)


def _needs_datetime(value) -> bool:
    import datetime

    if isinstance(value, (datetime.date, datetime.time)):
        return True
    if isinstance(value, dict):
        return any(_needs_datetime(v) for v in value.values())
    if isinstance(value, list):
        return any(_needs_datetime(v) for v in value)
    return False


def machine_file(spec, outdir) -> Path:
    return Path(outdir) / f"test_{slug(spec.sm_id or 'machine')}_machine.py"


def plan(spec, spec_path, outdir, target: str = "runtime") -> list:
    """Every file of the suite for ``spec``, with its text: the machine tests, then one per state."""
    from smdl.templating import render
    from smdl.testgen.paths import cover, outcome_runs

    outdir = Path(outdir)
    spec_rel = Path(os.path.relpath(os.path.abspath(spec_path), os.path.abspath(outdir))).as_posix()
    runs = cover(spec)
    finals = outcome_runs(spec)
    context = _machine_context(spec, spec_rel, target, runs, finals)
    planned = [Planned(machine_file(spec, outdir), render("tests/machine_test.py.j2", **context), SMDL_OWNED)]
    machine_slug = slug(spec.sm_id or "machine")
    for state, state_slug in _slugs(list(spec.descriptions)).items():
        path = outdir / f"test_{machine_slug}_state_{state_slug}.py"
        text = render("tests/state_test.py.j2", **_state_context(spec, state, spec_rel))
        planned.append(Planned(path, text, USER_OWNED, state))
    return planned


def _step_text(step) -> str:
    return f"{shown(step.state)} --{shown(step.outcome)}--> {shown(step.target)}"


def _test(name, run, success) -> dict:
    covered = [_step_text(step) for step in run.steps]
    if run.stop is not None:
        covered.append(f"then preempted in {shown(run.stop)} (no outcome is reachable from it)")
    if run.stop is not None:
        result = "PREEMPTED"
    else:
        result = "FINISHED" if run.outcome in success else "FAILED"
    return {
        "name": name,
        "script": list(run.script().items()),
        "trace": run.trace,
        "outcome": run.outcome,
        "result": result,
        "covers": _wrapped(f"{name} covers:", covered),
    }


def _wrapped(head: str, items, width: int = 96) -> list:
    """Comment lines listing ``items`` after ``head``, none much longer than ``width``."""
    lines, line = [], head
    for i, item in enumerate(items):
        piece = item + ("," if i + 1 < len(items) else "")
        if len(line) + 1 + len(piece) > width and line.strip():
            lines.append(line)
            line = "    " + piece
        else:
            line += " " + piece
    lines.append(line)
    return lines


def _machine_context(spec, spec_rel, target, runs, finals) -> dict:
    success = set(spec.default_success_outcomes())
    width = len(str(len(runs.runs)))
    tests = [_test(f"test_covering_run_{i + 1:0{width}d}", run, success) for i, run in enumerate(runs.runs)]
    outcome_slugs = _slugs(list(finals))
    outcome_tests = [_test(f"test_reaches_outcome_{outcome_slugs[o]}", run, success) for o, run in finals.items()]
    total = len(runs.transitions)
    taken = total - len(runs.uncoverable)
    percent = 100.0 if total == 0 else 100.0 * taken / total
    return {
        "sm_id": spec.sm_id,
        "sm_shown": shown(spec.sm_id),
        "spec_rel": spec_rel,
        "spec_shown": shown(spec_rel),
        "target": target,
        "states": list(spec.descriptions),
        "tests": tests,
        "outcome_tests": outcome_tests,
        "taken": taken,
        "total": total,
        "percent": f"{percent:.0f}" if percent in (0.0, 100.0) else f"{percent:.1f}",
        "steps": runs.length,
        "uncoverable": [_step_text(step) for step in runs.uncoverable],
        "unreached": [shown(o) for o in dict.fromkeys(spec.outcomes) if o not in finals],
    }


def _hint(spec, target: str) -> str:
    if target in spec.descriptions:
        return f"the machine then goes on to state {shown(target)}"
    return f"the machine then ends with outcome {shown(target)}"


def _state_context(spec, state, spec_rel) -> dict:
    description = spec.descriptions[state]
    arguments = spec.state_arguments(state)
    return {
        "sm_id": spec.sm_id,
        "sm_shown": shown(spec.sm_id),
        "state": state,
        "state_shown": shown(state),
        "module": description.module,
        "class_name": description.class_name,
        "where": shown(f"{description.module}.{description.class_name}"),
        "arguments": literal(arguments),
        "needs_datetime": _needs_datetime(arguments),
        "spec_shown": shown(spec_rel),
        "outcomes": [
            {"outcome": outcome, "name": f"test_returns_{value}", "hint": _hint(spec, description.transitions[outcome])}
            for outcome, value in _slugs(list(description.transitions)).items()
        ],
    }


class Action(NamedTuple):
    path: Path
    action: str  # wrote, unchanged, created, kept, replaced


def write(planned, force: bool = False) -> list:
    """Write the planned files (atomically); a user's existing state test is kept unless ``force``."""
    from smdl.fileio import write_atomic

    actions = []
    for item in planned:
        item.path.parent.mkdir(parents=True, exist_ok=True)
        current = _read(item.path)
        if current == item.text:
            actions.append(Action(item.path, "unchanged"))
            continue
        if item.owner == USER_OWNED and current is not None and not force:
            actions.append(Action(item.path, "kept"))
            continue
        write_atomic(item.path, item.text)
        if current is None:
            actions.append(Action(item.path, "created"))
        else:
            actions.append(Action(item.path, "replaced" if item.owner == USER_OWNED else "wrote"))
    return actions


def check(planned) -> list:
    """``(path, problem)`` for each file that is not what would be generated now; nothing is written."""
    problems = []
    for item in planned:
        current = _read(item.path)
        if current is None:
            problems.append((item.path, "missing: it would be created"))
        elif item.owner == SMDL_OWNED and current != item.text:
            problems.append((item.path, "out of date with its spec: it would be rewritten"))
    return problems


def _read(path: Path):
    try:
        with open(path, encoding="utf-8", newline="") as handle:
            return handle.read()
    except FileNotFoundError:
        return None
