"""The files of a generated suite, and writing them without losing a user's work.

The machine-test module is smdl's: fully generated, rewritten every time. A state-test
module is the user's from the moment it exists: it is created once and then left
alone, unless ``--force`` says otherwise (and then we say what was replaced).
"""

from __future__ import annotations

import hashlib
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


# File names: `test_<machine>__machine.py` and `test_<machine>__state__<state>.py`. A name
# part is the name itself (lowercased) when it is plain, else a readable part, `__` and a
# hash of the whole name. A plain part never holds `__`, and what follows a `__` is a hash
# (hex digits), `machine` or `state`, so each file name can be read back in one way only:
# distinct (machine, state) pairs never share a file, in one spec or across specs.
_PLAIN_LOWER = re.compile(r"[a-z0-9]+(?:_[a-z0-9]+)*")
_PLAIN_UPPER = re.compile(r"[A-Z0-9]+(?:_[A-Z0-9]+)*")
_PART_LIMIT = 40  # characters of a name kept in a file name (a file name stays far below 255 bytes)


def _digest(name: str) -> str:
    return hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:16]


def _hashed(name: str) -> str:
    readable = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")[:_PART_LIMIT].strip("_") or "x"
    return f"{readable}__{_digest(name)}"


def slug(name: str, upper_too: bool = False) -> str:
    """The file-name part of ``name``: itself when plain lowercase (``upper_too``: or plain uppercase), else hashed.

    Only lowercase letters reach a file name, so names never collide on a file system
    that ignores case; with ``upper_too`` the caller makes ``PICK`` and ``pick`` distinct
    (:func:`_slugs`).
    """
    plain = _PLAIN_LOWER.fullmatch(name) or (upper_too and _PLAIN_UPPER.fullmatch(name))
    return name.lower() if plain and len(name) <= _PART_LIMIT else _hashed(name)


def _slugs(names) -> dict:
    """Distinct slugs for the names of one namespace (the states of a machine): ``PICK`` and ``pick`` are both hashed."""
    first = {name: slug(name, upper_too=True) for name in names}
    counts: dict = {}
    for value in first.values():
        counts[value] = counts.get(value, 0) + 1
    return {name: value if counts[value] == 1 else _hashed(name) for name, value in first.items()}


def shown(name: str) -> str:
    """A name in a comment: bare when plain, else its Python repr (never a raw newline)."""
    return name if re.fullmatch(r"[A-Za-z0-9_.\-/]+", name) else repr(name)


def machine_file(spec, outdir) -> Path:
    return Path(outdir) / f"test_{slug(spec.sm_id)}__machine.py"


def state_file(spec, outdir, state_slug: str) -> Path:
    return Path(outdir) / f"test_{slug(spec.sm_id)}__state__{state_slug}.py"


def flat_machine_module(spec, spec_path, spec_rel: str, target: str) -> str:
    """The machine-test module of a tree of one machine of leaves: the whole machine, run as a whole.

    It keeps its own template: without composites to script whole, it needs no threads,
    no gates and no tree executor, and suites generated from flat specs stay as they are.
    """
    from smdl.generate.templating import render
    from smdl.generate.testgen.paths import cover, outcome_runs

    runs = cover(spec)
    finals = outcome_runs(spec)
    context = _machine_context(spec, spec_rel, target, runs, finals)
    context["chain"] = [shown(ref) for ref in _chain(spec, spec_path)]
    return render("tests/machine_test.py.j2", **context)


def _chain(spec, spec_path) -> list:
    """The ``extends`` chain of a spec given as a file (none for text or a legacy child)."""
    from smdl.generate.testgen.tree import extends_chain

    if getattr(spec, "source_path", None) is None:
        return []
    return extends_chain(spec, os.path.basename(str(spec_path)))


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


class Action(NamedTuple):
    path: Path
    action: str  # wrote, unchanged, created, kept, replaced; blocked (nothing is written then)
    why: str = ""  # for blocked: what is in the way


BLOCKED = "blocked"


def decide(planned, force: bool = False, inputs=()) -> list:
    """What writing ``planned`` would do to each file; reads only.

    Existing files are compared as bytes (a user's file need not be UTF-8). A file is
    blocked when a folder is at its path, when it is one of ``inputs`` (the spec), or
    when it is the machine-test file of another spec (its first line names that spec):
    two specs sharing a folder must never rewrite each other's files.
    """
    from smdl.fileio import same_file

    actions = []
    for item in planned:
        data = item.text.encode("utf-8")
        try:
            current = _read(item.path)
        except OSError as error:
            actions.append(Action(item.path, BLOCKED, _reason(item.path, error)))
            continue
        if same_file(item.path, inputs):
            actions.append(Action(item.path, BLOCKED, "it is the spec the tests are generated from"))
        elif current == data:
            actions.append(Action(item.path, "unchanged"))
        elif current is None:
            actions.append(Action(item.path, "created"))
        elif item.owner == USER_OWNED:
            actions.append(Action(item.path, "replaced" if force else "kept"))
        elif current.split(b"\n", 1)[0] != data.split(b"\n", 1)[0]:
            why = "it was not generated from this spec (its first line says otherwise); delete it or choose another folder"
            actions.append(Action(item.path, BLOCKED, why))
        else:
            actions.append(Action(item.path, "wrote"))
    return actions


def _reason(path: Path, error: OSError) -> str:
    if isinstance(error, IsADirectoryError) or path.is_dir():
        return "a folder is in the way"
    return f"cannot be read ({(error.strerror or str(error)).lower()})"


def write(planned, force: bool = False, inputs=()) -> list:
    """Write the planned files (atomically); a user's existing state test is kept unless ``force``.

    When any file is blocked (see :func:`decide`), nothing at all is written.
    """
    from smdl.fileio import write_atomic_all

    actions = decide(planned, force, inputs)
    if any(action.action == BLOCKED for action in actions):
        return actions
    changed = [item for item, action in zip(planned, actions, strict=True) if action.action in ("created", "wrote", "replaced")]
    for folder in dict.fromkeys(item.path.parent for item in changed):
        folder.mkdir(parents=True, exist_ok=True)
    write_atomic_all((item.path, item.text) for item in changed)  # one sync per folder, not one per file
    return actions


def check(planned, inputs=()) -> list:
    """``(path, problem)`` for each file that is not what would be generated now; nothing is written."""
    problems = []
    for item, action in zip(planned, decide(planned, inputs=inputs), strict=True):
        if action.action == BLOCKED:
            problems.append((item.path, action.why))
        elif action.action == "created":
            problems.append((item.path, "missing: it would be created"))
        elif action.action == "wrote":
            problems.append((item.path, "out of date with its spec: it would be rewritten"))
    return problems


def _read(path: Path) -> bytes | None:
    """The file's bytes, or None when there is none; OSError (a folder, a FIFO, no permission) for the caller."""
    from smdl.language.read import read_regular

    try:
        return read_regular(path)
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        return None  # a file where a parent folder should be: mkdir reports it when writing
