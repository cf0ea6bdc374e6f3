"""The runtime and the generated executor run random nested and concurrent machines the same way.

Specs come from :mod:`composed_strategies` (valid by construction; each is validated first);
the leaves are the scripted fakes of :mod:`runtime_support.release`, whose release order
makes every concurrence decide the same way in both engines. Compared: outcome, result,
message, trace, paths, userdata, and the events (without stamps, ids and durations): as a
multiset, and in exact order within each thread of the run (the root, or one branch).
Also checked against the model the spec was drawn from: the paths entered and the
transitions taken are declared ones, and each leaf receives its bound arguments.
"""

from __future__ import annotations

import json
import os
import threading
from collections import Counter

import pytest
from composed_strategies import Case, composed_cases
from conftest import examples
from hypothesis import HealthCheck, given, settings
from runtime_support.executors import build_executor, comparable
from runtime_support.release import Release

from smdl.runtime import Machine
from smdl.runtime.tree import TreeTable
from smdl.validate.pipeline import validate_text

_SPECS: dict[str, object] = {}
_EXECUTORS: dict[str, object] = {}
STATS: Counter = Counter()  # what the random test did: SMDL_DIFF_STATS=1 prints it (pytest -s)


def valid_spec(text: str):
    """The bound root spec of ``text``, or None when it has errors (warnings are fine)."""
    if text not in _SPECS:
        result = validate_text(text, "random.toml")
        _SPECS[text] = None if result.errors or result.spec is None else result.spec
        if _SPECS[text] is None:
            _SPECS[text] = [d for d in result.diagnostics if d.severity == "error"]
    return _SPECS[text]


def executor_of(text: str, spec, folder):
    if text not in _EXECUTORS:
        _EXECUTORS[text] = build_executor(spec, folder)
    return _EXECUTORS[text]


def context_of(path: tuple, case: Case) -> tuple:
    """The thread a path's events come from: its innermost enclosing branch, or the root ``()``."""
    best: tuple = ()
    for conc_path, conc in case.concurrences.items():
        for name in conc.branches:
            branch = (*conc_path, name)
            if path[:len(branch)] == branch and len(branch) > len(best):
                best = branch
    return best


def by_thread(items, case: Case, path_of) -> dict:
    found: dict = {}
    for item in items:
        found.setdefault(context_of(tuple(path_of(item) or ()), case), []).append(item)
    return found


def inside_branch(path: tuple, case: Case) -> bool:
    return context_of(path, case) != ()


def tally(case: Case, result, events: list[dict], release: Release) -> None:
    """Count what one run exercised (the numbers the random test is tuned by)."""
    entered: Counter = Counter()
    for event in events:
        kind, path = event.get("event"), tuple(event.get("path") or ())
        if kind == "state_entered" and event.get("kind") == "concurrence":
            entered[path] += 1
        elif kind == "concurrence_decided":
            STATS["decided by an entry" if event["entry"] is not None else "decided by the default"] += 1
            STATS["branches preempted by on_decision"] += len(event["preempted"])
        elif kind == "error" and inside_branch(path, case):
            STATS["branch faults"] += 1
    STATS["concurrences entered"] += sum(entered.values())
    STATS["concurrence re-entries"] += sum(count - 1 for count in entered.values())
    for name, count in release.counts.items():
        STATS[name] += count
    STATS[f"runs {result.result}"] += 1
    if release.run_requested:
        STATS["runs asked to stop: " + ("follow, " if case.follow else "end, ") + result.result] += 1
    if result.result == "ERROR" and any(e["event"] == "error" and inside_branch(tuple(e.get("path") or ()), case)
                                        for e in events):
        STATS["ERROR runs from a branch fault"] += 1


@pytest.fixture(scope="module", autouse=True)
def _report_stats():
    yield
    if os.environ.get("SMDL_DIFF_STATS"):
        print("\n" + "\n".join(f"{key}: {value}" for key, value in sorted(STATS.items())))


def plain(events) -> list[dict]:
    return [{k: v for k, v in e.items() if k != "seq"} for e in comparable(events)]


def run_one(case: Case, spec, run, engine: str):
    """One run on fresh fakes: (result, events)."""
    release = Release(case)
    events: list[dict] = []
    result = run(release, release.recorder(events.append))
    if release.known_bug:
        return None, events
    assert release.broken is None, release.broken
    if engine == "runtime":
        tally(case, result, events, release)
    return result, events


def on_runtime(case: Case, spec):
    def run(release: Release, sink):
        machine = Machine(spec, states=release.fakes, preempt="follow" if case.follow else "end")
        release.request_run_preempt = machine.request_preempt
        return machine.run(userdata={"seed": 1}, on_event=sink, success=case.success)
    return run


def on_executor(case: Case, module):
    def run(release: Release, sink):
        release.request_run_preempt = module.request_preempt
        settings = module.Settings(preempt="follow" if case.follow else "end")
        return module.execute({"seed": 1}, on_event=sink, success=case.success, states=release.fakes,
                              settings=settings)
    return run


def run_both(case: Case, spec, module):
    runtime, runtime_events = run_one(case, spec, on_runtime(case, spec), "runtime")
    executor, executor_events = run_one(case, spec, on_executor(case, module), "executor")
    STATS["runs"] += 1
    if runtime is None or executor is None:  # the known re-entry bug (see runtime_support.release)
        assert runtime is executor is None, "only one engine re-entered a concurrence that had preempted"
        STATS["known bug"] = STATS.get("known bug", 0) + 1
        return None, runtime_events
    assert (executor.outcome, executor.result, executor.message, executor.trace) == (
        runtime.outcome, runtime.result, runtime.message, runtime.trace)
    assert executor.userdata.as_dict() == runtime.userdata.as_dict()
    assert sorted(executor.path_trace) == sorted(runtime.path_trace)
    assert by_thread(executor.path_trace, case, lambda p: p) == by_thread(runtime.path_trace, case, lambda p: p)
    ours, theirs = plain(runtime_events), plain(executor_events)
    key = lambda e: json.dumps(e, sort_keys=True, default=str)  # noqa: E731
    assert sorted(map(key, theirs)) == sorted(map(key, ours))
    path = lambda e: e.get("path")  # noqa: E731
    assert by_thread(theirs, case, path) == by_thread(ours, case, path)
    return runtime, runtime_events


# -- what the run must agree with: the model the spec was drawn from -----------------------------------


def machine_at(case: Case, path: tuple):
    """The model machine whose states are addressed as ``path + (name,)``; None if ``path`` is a concurrence."""
    if path in case.concurrences:
        return None
    machine = case.root
    rest = path
    while rest:
        body = machine.states[rest[0]].body
        rest = rest[1:]
        while hasattr(body, "order"):  # a concurrence: the next name is a branch
            body, rest = body.branches[rest[0]], rest[1:]
        machine = body.machine
    return machine


def check_paths(case: Case, path_trace) -> None:
    """Each entered path is a state (or branch) of its level; within one machine, each next state
    is a declared transition target of the previous one, or its initial state (a new entry)."""
    last: dict[tuple, str] = {}
    for path in path_trace:
        level, name = tuple(path[:-1]), path[-1]
        machine = machine_at(case, level)
        if machine is None:
            assert name in case.concurrences[level].branches
            continue
        assert name in machine.states, path
        initial = next(iter(machine.states))
        previous = last.get(level)
        if previous is None:
            assert name == initial, path
        else:
            assert name == initial or name in machine.states[previous].transitions.values(), (previous, path)
        last[level] = name


def check_transitions(case: Case, events) -> None:
    """Every ``transition`` event with a target follows the declared transition of its state."""
    for event in events:
        if event["event"] != "transition" or event.get("target") is None or "path" not in event:
            continue
        machine = machine_at(case, tuple(event["path"][:-1]))
        assert machine is not None
        assert machine.states[event["state"]].transitions[event["outcome"]] == event["target"]


def check_arguments(case: Case, spec, module) -> None:
    """Each leaf's bound arguments are what the parameters say, in the runtime and the executor."""
    plan = TreeTable(spec).plan
    assert sorted(plan) == sorted(case.key(path) for path in case.leaves)
    bound = module.TABLE.plan  # PLAN itself holds placeholders where the root's parameters go
    for path, leaf in case.leaves.items():
        assert plan[case.key(path)][2] == leaf["arguments"], path
        assert bound[case.key(path)][2] == leaf["arguments"], path


def differential(case: Case, folder) -> str:
    spec = valid_spec(case.text)
    assert not isinstance(spec, list), (spec, case.text)
    module = executor_of(case.text, spec, folder)
    check_arguments(case, spec, module)
    runtime, events = run_both(case, spec, module)
    if runtime is None:
        return "known bug"
    check_paths(case, runtime.path_trace)
    check_transitions(case, events)
    return runtime.result


@pytest.mark.slow
@settings(max_examples=examples(250), deadline=None, suppress_health_check=list(HealthCheck))
@given(composed_cases(preemption=True))
def test_random_composed_machines_run_the_same(tmp_path_factory, case):
    STATS["drawn"] += 1
    STATS["drawn with a concurrence inside a branch"] += any(inside_branch(path, case) for path in case.concurrences)
    STATS["drawn with a concurrence as a branch"] += any(path[:-1] in case.concurrences for path in case.concurrences)
    STATS["drawn with a run-level request"] += case.preempt_at is not None
    STATS["drawn with follow"] += case.follow
    differential(case, tmp_path_factory.mktemp("executors", numbered=True))


# -- plain regression examples ---------------------------------------------------------------------

REENTERED = """
sm_id = "again"
states = ["BOTH", "COUNT"]
outcomes = ["DONE"]

[state_descriptions.BOTH]
initial_state = true
transitions = { fast_won = "COUNT", neither = "COUNT" }

[state_descriptions.BOTH.concurrence]
preempt = "on_decision"
default_outcome = "neither"
outcome_map = { fast_won = { FAST = "ok" } }

[state_descriptions.BOTH.concurrence.branches.FAST]
state_module_name = "fakes"
state_class_name = "Fast"

[state_descriptions.BOTH.concurrence.branches.SLOW]
state_module_name = "fakes"
state_class_name = "Slow"

[state_descriptions.COUNT]
state_module_name = "fakes"
state_class_name = "Count"
transitions = { again = "BOTH", stop = "DONE" }
"""


class Slow:
    """Runs until preempted; counts its entries."""

    def __init__(self) -> None:
        self.entered = threading.Event()
        self.stop = threading.Event()
        self.calls = 0

    def execute(self, userdata):
        self.calls += 1
        self.entered.set()
        self.stop.wait(5)
        self.stop.clear()
        return "late"

    def request_preempt(self) -> None:
        self.stop.set()


class Fast:
    """Returns once the slow branch is running (or after a deadline, so a bug does not hang)."""

    def __init__(self, slow: Slow) -> None:
        self.slow = slow

    def execute(self, userdata):
        self.slow.entered.wait(2)
        self.slow.entered.clear()
        return "ok"


class Count:
    def __init__(self, outcomes) -> None:
        self.outcomes = list(outcomes)

    def execute(self, userdata):
        return self.outcomes.pop(0)


@pytest.mark.parametrize("engine", ["runtime", "executor"])
def test_reentered_concurrence_runs_its_preempted_branch(engine, tmp_path):
    """Found by the random test: BOTH decides on FAST and preempts SLOW; entered again, SLOW must run again."""
    spec = validate_text(REENTERED, "again.toml").spec
    slow = Slow()
    states = {"BOTH/FAST": Fast(slow), "BOTH/SLOW": slow, "COUNT": Count(["again", "stop"])}
    events: list[dict] = []
    if engine == "runtime":
        result = Machine(spec, states=states).run(on_event=events.append)
    else:
        result = build_executor(spec, tmp_path).execute(on_event=events.append, states=states)
    decided = [e for e in events if e["event"] == "concurrence_decided"]
    assert [e["branch_outcomes"] for e in decided] == [{"FAST": "ok", "SLOW": "late"}] * 2
    assert slow.calls == 2 and result.result == "FINISHED"


SLASHED = """
sm_id = "slashed"
states = ["A", "A/B"]
outcomes = ["DONE"]

[state_descriptions.A]
initial_state = true
transitions = { OUT = "A/B" }

[state_descriptions.A.machine]
states = ["B"]
outcomes = ["OUT"]

[state_descriptions.A.machine.state_descriptions.B]
state_module_name = "fakes"
state_class_name = "Inner"
initial_state = true
transitions = { go = "OUT" }

[state_descriptions."A/B"]
state_module_name = "fakes"
state_class_name = "Outer"
transitions = { go = "DONE" }
"""


def test_two_leaves_never_share_a_path_text():
    """Found while choosing the strategy's names (which leave `/` out): a root state `A/B` beside
    the machine state `A` with its state `B` would give two leaves one plan entry, so it is refused."""
    result = validate_text(SLASHED, "slashed.toml")
    assert [d.code for d in result.diagnostics] == ["SM128"]
    assert result.errors == 1


def woken_together_case() -> Case:
    """Found by the random test (it raised hypothesis's FlakyFailure): branch FIRST decides BOTH; LATE and
    ASKS wait for that decision and are both asked to stop by it; ASKS then asks the whole run to stop
    during its call. Which of the two woken leaves takes the harness's lock first is up to the threads."""
    from composed_strategies import Conc, Leaf, Machine, State, _expand, spec_text

    both = Conc(branches={"LATE": Leaf(escape="ok"), "FIRST": Leaf(escape="no"), "ASKS": Leaf(escape="out")},
                outcome_map={"first": {"FIRST": "ok"}}, default="other", preempt="on_decision",
                order=["FIRST", "LATE", "ASKS"])
    root = Machine("race", {"BOTH": State(both, {"first": "DONE", "other": "DONE"})}, ["DONE"], escape_outcome="DONE")
    case = Case(spec_text(root, {}, None), root, {}, {}, {})
    _expand(root, None, (), [], case)
    case.scripts = {("BOTH", "FIRST"): ["ok"], ("BOTH", "LATE"): ["scripted"], ("BOTH", "ASKS"): ["scripted"]}
    case.preempt_at = (("BOTH", "ASKS"), 1)
    return case


def test_leaves_woken_by_one_request_return_the_same_whatever_order_they_wake_in(tmp_path):
    """The harness, not the engines: a leaf asked to stop while it waited returns its escape outcome, so
    LATE's outcome does not depend on whether ASKS (woken with it) asked the run to stop before LATE
    returned. Before, LATE returned `scripted` or `ok` by the threads' luck and the engines "disagreed"."""
    case = woken_together_case()
    spec = valid_spec(case.text)
    assert not isinstance(spec, list), spec
    module = executor_of(case.text, spec, tmp_path)
    seen = set()
    for _ in range(20):
        for engine, run in (("runtime", on_runtime(case, spec)), ("executor", on_executor(case, module))):
            result, events = run_one(case, spec, run, engine)
            assert (result.result, result.message) == ("PREEMPTED", "preempted in state `BOTH`")
            seen.add(tuple(e["outcome"] for e in events if e["event"] == "transition" and e.get("path") == ["BOTH", "LATE"]))
    assert seen == {("ok",)}
    run_both(case, spec, module)
