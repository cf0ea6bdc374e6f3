"""Generated suites of composed specs: they run and pass on both targets, their coverage claims
hold, every one-transition mutant (at any depth) makes them fail, and the output is golden."""

from __future__ import annotations

import py_compile
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tomli
from golden_support import compare_folder

from smdl.generate.testgen import composed, files
from smdl.generate.testgen.paths import cover
from smdl.generate.testgen.tree import definitions
from smdl.validate.pipeline import validate_path
from tests.testgen_support.run import counts, import_module, pytest_in

ROOT = Path(__file__).resolve().parent.parent
COMPOSITION = ROOT / "examples" / "composition"
GOLDEN = ROOT / "tests" / "golden" / "testgen"
BIN = Path(sys.executable).parent


def roots():
    """The composition examples that are specs (not libraries) and nest something."""
    found = []
    for path in sorted(COMPOSITION.glob("*.toml")):
        result = validate_path(str(path))
        assert result.errors == 0, path
        if result.spec is not None and result.spec.is_composite:
            found.append(path)
    return found


COMPOSED = roots()


def copy_examples(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for path in COMPOSITION.glob("*.toml"):
        shutil.copy(path, folder / path.name)
    return folder


def generate(spec_path: Path, outdir: Path, target="runtime"):
    spec = validate_path(str(spec_path)).spec
    planned = composed.plan(spec, str(spec_path), outdir, target)
    actions = files.write(planned)
    assert not [a for a in actions if a.action == files.BLOCKED], actions
    return spec, planned


def machine_tests(planned) -> int:
    """How many tests the machine modules of a suite define."""
    return sum(len(re.findall(r"^def test_", item.text, re.M)) for item in planned if item.owner == files.SMDL_OWNED)


def test_every_composite_example_is_covered():
    assert {p.name for p in COMPOSED} == {"pick_and_place.toml", "move_while_scanning.toml", "inline_nested.toml",
                                          "in_file_extends.toml", "nested_concurrence.toml"}


@pytest.mark.parametrize("target", ["runtime", pytest.param("executor", marks=pytest.mark.slow)])
def test_generated_suites_of_composed_examples_pass(tmp_path, target):
    expected = 0
    for path in COMPOSED:
        folder = copy_examples(tmp_path / path.stem)
        _, planned = generate(folder / path.name, folder / "tests", target)
        expected += machine_tests(planned)
    code, output = pytest_in(tmp_path)
    assert code == 0, output
    assert counts(output)["passed"] == expected and "failed" not in counts(output), output


def test_one_module_per_definition_whatever_the_number_of_uses(tmp_path):
    folder = copy_examples(tmp_path)
    spec, planned = generate(folder / "move_while_scanning.toml", folder / "tests")
    machines = sorted(item.path.name for item in planned if item.owner == files.SMDL_OWNED)
    # scan.toml is used twice (a branch and SEARCH_AT_GOAL): one module
    assert machines == ["test_fetch_cup_on_the_way__machine.py", "test_pick__machine.py",
                        "test_scan_for_object__machine.py"]
    found = {d.spec.sm_id: d for d in definitions(spec, "move_while_scanning.toml")}
    assert found["scan_for_object"].uses == (("MOVE_WHILE_SCANNING", "SCAN"), ("SEARCH_AT_GOAL",))
    scan = (folder / "tests" / "test_scan_for_object__machine.py").read_text()
    assert "MACHINE_PATH = ['MOVE_WHILE_SCANNING', 'SCAN']" in scan
    assert "# Used at: MOVE_WHILE_SCANNING/SCAN, SEARCH_AT_GOAL" in scan
    # state skeletons: one per leaf use, with the arguments bound there
    states = {item.state: item.text for item in planned if item.owner == files.USER_OWNED}
    assert "ARGUMENTS = {'object_class': 'cup'}" in states["MOVE_WHILE_SCANNING/SCAN/DETECT"]
    assert "'plane_prefix': 'kitchen_counter'" in states["PICK/FIND_OBJECTS"]
    assert "# Its path in the composed machine: MOVE_WHILE_SCANNING/SCAN/DETECT" in states["MOVE_WHILE_SCANNING/SCAN/DETECT"]
    assert "def test_returns_succeeded(state):" in states["MOVE_WHILE_SCANNING/MOVE"]


def record(module_path, folder):
    """Call every test of a generated module here, recording the transitions and decisions its runs took."""
    module = import_module(module_path)
    machine = module._runtime(folder)
    taken, decided = set(), set()

    def recording(states, on_event):
        def both(event):
            if event["event"] == "transition" and event.get("target") is not None:
                taken.add(("/".join(event.get("path") or [event["state"]]), event["outcome"], event["target"]))
            if event["event"] == "concurrence_decided":
                decided.add((event["state"], event["entry"]))
            on_event(event)

        return machine(states, both)

    recording.preempt = machine.preempt
    for name in [n for n in dir(module) if n.startswith("test_")]:
        getattr(module, name)(recording)
    return taken, decided


@pytest.mark.parametrize("path", COMPOSED, ids=lambda p: p.stem)
def test_coverage_claims_match_what_the_runs_take(tmp_path, path):
    folder = copy_examples(tmp_path)
    spec, planned = generate(folder / path.name, folder / "tests")
    by_name = {item.path.name: item for item in planned}
    for definition in definitions(spec, path.name):
        module = next(item.path for item in planned if item.owner == files.SMDL_OWNED
                      and f"MACHINE_PATH = {list(definition.path)!r}" in item.text)
        taken, decided = record(module, folder)
        own = {step for step in taken if "/" not in step[0]}
        coverable = {tuple(s) for s in cover(definition.spec).transitions} - set(cover(definition.spec).uncoverable)
        assert own == coverable
        header = by_name[module.name].text
        match = re.search(r"# Coverage: (\d+) of (\d+) transitions", header)
        assert match and int(match[1]) == len(coverable)
        for name, state in definition.spec.descriptions.items():
            if state.kind == "machine":  # every outcome of a nested machine is reached from inside it
                inner = {(p.split("/")[-1], o, t) for p, o, t in taken if p.startswith(name + "/") and p.count("/") == 1}
                reached = {t for _, _, t in inner if t in state.machine.outcomes}
                assert reached == set(state.machine.outcomes) - _unreachable(header, name)
            if state.kind == "concurrence":
                entries = {e for s, e in decided if s == name}
                assert entries == {*state.concurrence.outcome_map, None}, header


def _unreachable(header, name):
    return set(re.findall(rf"# Not coverable: {name} returning (\S+)", header))


def test_uncoverable_entries_are_listed_in_the_header(tmp_path):
    folder = copy_examples(tmp_path)
    text = (folder / "move_while_scanning.toml").read_text()
    # `stuck` can never decide: `found` is satisfied whenever it is (SM127)
    text = text.replace('found   = { SCAN = "OBJECT_FOUND" }', 'found   = { SCAN = "OBJECT_FOUND" }\nstuck = { SCAN = "OBJECT_FOUND" }')
    text = text.replace('transitions = { found = "PICK",', 'transitions = { stuck = "FAILED", found = "PICK",')
    (folder / "move_while_scanning.toml").write_text(text)
    result = validate_path(str(folder / "move_while_scanning.toml"))
    assert result.errors == 0 and "SM127" in {d.code for d in result.diagnostics}
    _, planned = generate(folder / "move_while_scanning.toml", folder / "tests")
    root = next(item.text for item in planned if item.path.name == "test_fetch_cup_on_the_way__machine.py")
    assert "# Not coverable: MOVE_WHILE_SCANNING entry stuck: no outcomes of its branches let it decide (SM127)" in root
    assert "def test_concurrence_move_while_scanning__entry_stuck" not in root
    code, output = pytest_in(folder / "tests")
    assert code == 0, output


def test_generated_modules_pass_ruff_and_py_compile(tmp_path):
    ruff = BIN / "ruff"
    if not ruff.exists():
        pytest.skip("ruff is not installed beside the test interpreter")
    folder = copy_examples(tmp_path)
    written = []
    for path in COMPOSED:
        for target in ("runtime", "executor"):
            _, planned = generate(folder / path.name, folder / f"{path.stem}_{target}", target)
            written += [item.path for item in planned]
    for path in written:
        py_compile.compile(str(path), doraise=True)
    machines = [str(p) for p in written if p.name.endswith("__machine.py")]
    skeletons = [str(p) for p in written if not p.name.endswith("__machine.py")]
    done = subprocess.run([str(ruff), "check", "--isolated", "--no-cache", *machines],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    # the skeletons share the flat specs' template, whose import guard catches any Exception on purpose
    done = subprocess.run([str(ruff), "check", "--isolated", "--no-cache", "--ignore", "BLE001", *skeletons],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr


# --- mutants: every one-transition change, in any file the spec reads, makes the suite fail ---

def _transition_lines(text):
    """``(line index, outcome, target)`` of every pair in a ``transitions = { ... }`` line."""
    for index, line in enumerate(text.splitlines()):
        if re.match(r"\s*transitions\s*=\s*\{", line):
            for match in re.finditer(r'(\w+)\s*=\s*"(\w+)"', line):
                yield index, match[1], match[2]


def _names(text):
    document = tomli.loads(text)
    bodies = [document, *document.get("machines", {}).values()]
    names = set()
    for body in bodies:
        names.update(body.get("states", []), body.get("outcomes", []))
    return sorted(names)


def mutants(root: Path):
    """``(file name, mutated text)``: one transition's target changed, in every file ``root`` reads."""
    spec = validate_path(str(root)).spec
    read = sorted({Path(m.source_path).name for m in spec.walk()})
    for name in read:
        text = (COMPOSITION / name).read_text()
        lines = text.splitlines(keepends=True)
        for index, outcome, target in _transition_lines(text):
            for other in _names(text):
                if other == target:
                    continue
                changed = re.sub(rf'\b{outcome}\s*=\s*"{target}"', f'{outcome} = "{other}"', lines[index], count=1)
                mutated = "".join([*lines[:index], changed, *lines[index + 1:]])
                if _valid_with(root, name, mutated):
                    yield name, mutated
                    break


def _valid_with(root, name, mutated):
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        copy_examples(Path(folder))
        (Path(folder) / name).write_text(mutated)
        return validate_path(str(Path(folder) / root.name)).errors == 0


# One outcome-map change (a held branch then waits for its deadline: one is enough to show it).
MAP_MUTANT = ("move_while_scanning.toml", 'arrived = { MOVE = "succeeded" }', 'arrived = { MOVE = "failed_after_retrying" }')


@pytest.mark.slow
def test_generated_suites_fail_for_every_changed_transition(tmp_path):
    made = []
    for root in COMPOSED:
        seen = set()
        for name, mutated in mutants(root):
            if (name, mutated) in seen or any(name == n and mutated == m for _, n, m in made):
                continue  # pick.toml is read by two examples: its mutants are run once
            seen.add((name, mutated))
            made.append((root, name, mutated))
    name, before, after = MAP_MUTANT
    made.append((COMPOSITION / name, name, (COMPOSITION / name).read_text().replace(before, after)))
    assert len(made) >= 40
    for i, (root, name, mutated) in enumerate(made):
        folder = copy_examples(tmp_path / f"m{i}")
        generate(folder / root.name, folder / "tests")
        (folder / name).write_text(mutated)  # the machine changes after its tests were generated
    code, output = pytest_in(tmp_path)
    assert code == 1, output
    failed = set(re.findall(r"FAILED (m\d+)[/\\]", output))
    assert failed == {f"m{i}" for i in range(len(made))}, output


# --- golden files ---

@pytest.mark.parametrize("name", ["pick_and_place.toml", "move_while_scanning.toml"])
def test_golden_suites(name):
    spec_path = COMPOSITION / name
    spec = validate_path(str(spec_path)).spec
    planned = composed.plan(spec, str(spec_path), GOLDEN / spec_path.stem)
    compare_folder(f"testgen/{spec_path.stem}", {item.path.name + ".txt": item.text for item in planned})
