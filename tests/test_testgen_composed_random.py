"""`smdl generate tests` on random composed specs: the suites pass on both targets, their
headers claim only transitions their tests take, and they fail for one-transition mutants.

Specs come from :mod:`composed_strategies` (valid by construction). Generation runs under
hypothesis (a crash or a file that does not compile is shrunk); the generated suites of one
batch of specs run in a single pytest subprocess, one folder per spec and target.
"""

from __future__ import annotations

import copy
import py_compile
import random
import re
import subprocess
import sys
import zlib
from pathlib import Path

import pytest
from composed_strategies import Case, Conc, Use, composed_cases, spec_text
from conftest import examples
from hypothesis import HealthCheck, given, settings

from smdl.generate.testgen import composed, files
from smdl.generate.testgen.files import shown
from smdl.generate.testgen.paths import cover
from smdl.generate.testgen.tree import definitions
from smdl.validate.pipeline import validate_path, validate_text
from tests.testgen_support.run import counts, import_module, pytest_in

SPEC = "random.toml"
SKELETON_REASON = "cannot import composed_fakes.Leaf on this machine"  # state skeletons skip by design
STATS: dict = {}  # what the random tests did (printed with -s, read when tuning them)


def quiet(full: int):
    return settings(max_examples=examples(full), deadline=None, suppress_health_check=list(HealthCheck))


def generate(case_text: str, folder: Path, target: str = "runtime") -> list:
    """Write the spec into ``folder`` and its suite into ``folder/tests``; the planned files."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / SPEC).write_text(case_text, encoding="utf-8")
    result = validate_path(str(folder / SPEC))
    assert result.errors == 0 and result.spec is not None, case_text
    planned = composed.plan(result.spec, str(folder / SPEC), folder / "tests", target)
    actions = files.write(planned)
    assert not [a for a in actions if a.action == files.BLOCKED], actions
    for item in planned:
        py_compile.compile(str(item.path), doraise=True)
    return planned


def machine_tests(planned) -> int:
    return sum(len(re.findall(r"^def test_", item.text, re.M)) for item in planned if item.owner == files.SMDL_OWNED)


# -- 1. the generated suites pass on both targets ----------------------------------------------------


@pytest.mark.slow
def test_generated_suites_of_random_composed_specs_pass(tmp_path):
    batch: list = []

    @quiet(20)
    @given(composed_cases())
    def draw(case):
        index = len(batch)
        for target in ("runtime", "executor"):
            planned = generate(case.text, tmp_path / f"e{index}" / target, target)
            batch.append((index, target, case.text, planned))

    draw()
    expected = sum(machine_tests(planned) for _, _, _, planned in batch)
    skeletons = sum(1 for *_, planned in batch for item in planned if item.owner == files.USER_OWNED)
    code, output = pytest_in(tmp_path, "-rs")
    failed = sorted(set(re.findall(r"FAILED (e\d+)[/\\]", output)))
    shown_specs = "\n".join(text for index, _, text, _ in batch if f"e{index}" in failed)
    assert code == 0, output + "\n" + shown_specs
    found = counts(output)
    assert found.get("passed") == expected and found.get("skipped") == skeletons, output
    reasons = re.findall(r"^SKIPPED \[\d+\] \S+: (.*)$", output, re.M)
    assert len(reasons) == skeletons and all(r.startswith(SKELETON_REASON) for r in reasons), output
    STATS["suites"] = {"specs": len(batch) // 2, "machine tests": expected, "skeletons": skeletons}


def test_the_cli_writes_what_the_python_entry_plans(tmp_path):
    """One random spec through `smdl generate tests` itself: the same files, byte for byte."""
    texts: list = []

    @quiet(3)
    @given(composed_cases())
    def draw(case):
        texts.append(case.text)

    draw()
    planned = generate(texts[-1], tmp_path / "python")
    folder = tmp_path / "cli"
    folder.mkdir()
    (folder / SPEC).write_text(texts[-1], encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "smdl", "generate", "tests", SPEC, "-o", "tests"],
                          capture_output=True, text=True, cwd=folder, check=False)
    assert done.returncode == 0, done.stderr
    written = {p.name: p.read_bytes() for p in (folder / "tests").iterdir()}
    assert written == {item.path.name: item.text.encode("utf-8") for item in planned}


# -- 2. coverage claims: every transition a header says a test covers, that test takes ---------------


def run_each(module_path, folder) -> dict:
    """Each test of a generated module, run here: test name -> (transitions taken, the module's result)."""
    module = import_module(module_path)
    machine = module._runtime(folder)
    taken: dict = {}

    def recording(states, on_event):
        def both(event):
            if event["event"] == "transition" and event.get("target") is not None:
                where = "/".join(event.get("path") or [event["state"]])
                taken.setdefault(current[0], set()).add((where, event["outcome"], event["target"]))
            on_event(event)

        return machine(states, both)

    recording.preempt = machine.preempt
    current = [""]
    for name in [n for n in dir(module) if n.startswith("test_")]:
        current[0] = name
        getattr(module, name)(recording)
    return taken


def claims(header: str) -> dict:
    """Test name -> the transitions its ``covers:`` lines name (as shown in the header)."""
    found: dict = {}
    name = None
    for line in header.splitlines():
        if line.startswith("from "):
            break
        match = re.match(r"# (test_\w+) covers:(.*)$", line)
        if match:
            name = match[1]
            found[name] = match[2]
        elif name is not None and line.startswith("#     "):
            found[name] += " " + line[2:].strip()
        else:
            name = None
    items = {}
    for test, text in found.items():
        # names hold no comma and no parenthesis: split at commas outside a parenthesis
        parts = [p.strip() for p in re.split(r",(?![^(]*\))", text) if p.strip()]
        items[test] = [re.sub(r" \((entry |the default \().*$", "", p) for p in parts
                       if not p.startswith("then preempted in ")]
    return items


@pytest.mark.slow
@quiet(60)
@given(composed_cases())
def test_coverage_claims_of_random_specs_hold(tmp_path_factory, case):
    folder = tmp_path_factory.mktemp("claims", numbered=True)
    planned = generate(case.text, folder)
    spec = validate_path(str(folder / SPEC)).spec
    for definition in definitions(spec, SPEC):
        module = next(item for item in planned if item.owner == files.SMDL_OWNED
                      and f"MACHINE_PATH = {list(definition.path)!r}" in item.text)
        taken = run_each(module.path, folder)
        said = claims(module.text)
        assert said, module.text
        for test, items in said.items():
            own = {f"{shown(s)} --{shown(o)}--> {shown(t)}" for s, o, t in taken.get(test, ()) if "/" not in s}
            assert set(items) <= own, (test, items, own)
        everything = cover(definition.spec)
        coverable = {tuple(s) for s in everything.transitions} - set(everything.uncoverable)
        assert {step for ran in taken.values() for step in ran if "/" not in step[0]} == coverable
        STATS["claims"] = STATS.get("claims", 0) + sum(map(len, said.values()))


# -- 3. mutants: one transition's target changed, at any depth ---------------------------------------


def machines_in_tree(root) -> list:
    """Every model machine the root uses (a named one once), depth first."""
    seen: set = set()
    order: list = []

    def visit(machine):
        if id(machine) in seen:
            return
        seen.add(id(machine))
        order.append(machine)
        for state in machine.states.values():
            bodies = state.body.branches.values() if isinstance(state.body, Conc) else [state.body]
            for body in bodies:
                if isinstance(body, Use):
                    visit(body.machine)

    visit(root)
    return order


def reachable(machine) -> set:
    first = next(iter(machine.states))
    seen, todo = {first}, [first]
    while todo:
        for target in machine.states[todo.pop()].transitions.values():
            if target in machine.states and target not in seen:
                seen.add(target)
                todo.append(target)
    return seen


def mutants(case: Case, count: int) -> list:
    """Up to ``count`` valid specs, each with one transition's target changed: ``(site, text, equivalent)``.

    ``equivalent``: the changed transition leaves a state its machine can never enter, so no
    run can tell (such transitions are listed as not coverable in the header).
    """
    rng = random.Random(zlib.crc32(case.text.encode("utf-8")))
    machines = machines_in_tree(case.root)
    sites = [(i, s, o) for i, m in enumerate(machines) for s, state in m.states.items() for o in state.transitions]
    rng.shuffle(sites)
    found = []
    for index, state, outcome in sites:
        machine = machines[index]
        before = machine.states[state].transitions[outcome]
        others = [n for n in [*machine.states, *machine.outcomes] if n != before]
        rng.shuffle(others)
        for other in others:
            root, named = copy.deepcopy((case.root, case.named))
            machines_in_tree(root)[index].states[state].transitions[outcome] = other
            text = spec_text(root, named, case.success)
            if validate_text(text, SPEC).errors == 0:
                found.append(((machine.sm_id, state, outcome, before, other), text, state not in reachable(machine)))
                break
        if len(found) == count:
            break
    return found


def first_failure(tests: Path, folder: Path) -> str | None:
    """Run the suite's machine tests here against the spec now in ``folder``; the first that fails."""
    for path in sorted(tests.glob("*__machine.py")):
        module = import_module(path)
        module.WAIT_S = 2.0  # a mutant may leave a held fake waiting: fail sooner
        machine = module._runtime(folder)
        for name in [n for n in dir(module) if n.startswith("test_")]:
            try:
                getattr(module, name)(machine)
            except Exception as error:  # noqa: BLE001 -- any failure of a generated test kills the mutant
                return f"{path.name}::{name}: {type(error).__name__}"
    return None


@pytest.mark.slow
def test_random_one_transition_mutants_fail_the_generated_suite(tmp_path):
    cases: list = []

    @quiet(30)
    @given(composed_cases())
    def draw(case):
        cases.append(case)

    draw()
    killed, survived, equivalent = 0, [], 0
    for i, case in enumerate(cases):
        for j, (site, text, same) in enumerate(mutants(case, 4)):
            folder = tmp_path / f"c{i}m{j}"
            generate(case.text, folder)
            (folder / SPEC).write_text(text, encoding="utf-8")  # the spec changes after its tests were generated
            failure = first_failure(folder / "tests", folder)
            if failure is not None:
                killed += 1
            elif same:
                equivalent += 1
            else:
                survived.append((site, case.text, text))
    STATS["mutants"] = {"specs": len(cases), "killed": killed, "equivalent survivors": equivalent,
                        "survived": len(survived)}
    print(STATS)  # shown with -s
    assert killed >= examples(20), STATS  # 20 of the 30 specs the full profile draws
    assert survived == [], survived


# -- plain regression examples -----------------------------------------------------------------------

TWICE = """
sm_id = "twice"
states = ["A", "B"]
outcomes = ["DONE"]

[state_descriptions.A]
initial_state = true
transitions = { OK = "B", NO = "B" }

[state_descriptions.A.machine]
sm_id = "inner"
states = ["X", "Y"]
outcomes = ["OK", "NO"]

[state_descriptions.A.machine.state_descriptions.X]
state_module_name = "fakes"
state_class_name = "Leaf"
initial_state = true
transitions = { go = "Y", done = "OK" }

[state_descriptions.A.machine.state_descriptions.Y]
state_module_name = "fakes"
state_class_name = "Leaf"
transitions = { go = "OK", back = "NO" }

[state_descriptions.B]
transitions = { OK = "DONE", NO = "DONE" }

[state_descriptions.B.machine]
sm_id = "inner"
states = ["X", "Y"]
outcomes = ["OK", "NO"]

[state_descriptions.B.machine.state_descriptions.X]
state_module_name = "fakes"
state_class_name = "Leaf"
initial_state = true
transitions = { go = "Y", done = "OK" }

[state_descriptions.B.machine.state_descriptions.Y]
state_module_name = "fakes"
state_class_name = "Leaf"
transitions = { go = "OK", back = "NO" }
"""


@pytest.mark.slow  # generates and runs two suites
def test_a_changed_second_copy_of_a_machine_fails_the_suite(tmp_path):
    """Two inline machines written alike (one `sm_id`) are one definition, run at its first use only;
    a mutant of the second copy, off every path the parent's tests take, survived until the
    module checked that each use is still the same machine."""
    planned = generate(TWICE, tmp_path)
    assert [item.path.name for item in planned if item.owner == files.SMDL_OWNED] == [
        "test_twice__machine.py", "test_inner__machine.py"]
    code, output = pytest_in(tmp_path / "tests")
    assert code == 0, output
    last = TWICE.rindex('go = "OK", back = "NO"')
    mutated = TWICE[:last] + 'go = "NO", back = "NO"' + TWICE[last + len('go = "OK", back = "NO"'):]
    assert validate_text(mutated, SPEC).errors == 0
    (tmp_path / SPEC).write_text(mutated, encoding="utf-8")
    code, output = pytest_in(tmp_path / "tests")
    assert code == 1, output
    assert re.findall(r"^FAILED (\S+)", output, re.M) == ["test_inner__machine.py::test_every_use_is_this_machine"], output
