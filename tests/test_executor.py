"""``smdl generate executor``: golden files, determinism, lint and type checks, no injection,
and the differential test (runtime and executor give the same events and result)."""

from __future__ import annotations

import ast
import datetime
import hashlib
import importlib
import os
import py_compile
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import examples, valid_examples
from golden_support import compare
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from runtime_support.executors import build_executor, comparable, import_file
from runtime_support.specs import Scripted, scripted_states, spec_text
from runtime_support.trees import leaf_fallbacks, tree_states, unordered

import smdl
from smdl.cli import cli
from smdl.generate.codegen.embed import defined_names
from smdl.generate.codegen.executor import executor_context, generate_executor
from smdl.generate.codegen.literal import needs_datetime, python_literal
from smdl.runtime import Machine
from smdl.validate.pipeline import validate_text

ROOT = Path(__file__).resolve().parent.parent
POSTER = [ROOT / "examples" / "pick_and_place.toml", ROOT / "examples" / "dock_and_enter_elevator.toml"]
BIN = Path(sys.executable).parent


def tool(name):
    found = BIN / name
    if not found.exists():
        pytest.skip(f"{name} is not installed beside the test interpreter")
    return str(found)


def spec_of(path):
    return smdl.load(path).spec


# -- golden files and determinism --------------------------------------------------------------------


def without_engine(text: str, engine: str) -> str:
    """The executor's text with its embedded runtime replaced by one marker line naming its hash.

    The golden file then pins what the generator writes around the runtime; the hash still pins
    the runtime's text (a runtime edit changes one line of the golden file, not thousands), and
    test_embedded_runtime_is_the_runtime_source checks that part against the runtime's modules.
    """
    assert text.count(engine) == 1, "the embedded runtime is not one block of the executor"
    digest = hashlib.sha256(engine.encode("utf-8")).hexdigest()
    marker = f"# [embedded runtime: {len(engine.splitlines())} lines, sha256 {digest}]" + "\n" * engine.endswith("\n")
    return text.replace(engine, marker)


@pytest.mark.parametrize("path", POSTER, ids=lambda p: p.stem)
def test_golden_executor(path):
    spec = spec_of(path)
    text = generate_executor(spec, path.name)
    compare(f"executor/{path.stem}.py", without_engine(text, executor_context(spec, path.name)["engine"]))


def test_golden_marker_hides_only_the_engine():
    masked = without_engine("head\nENGINE\nLINES\ntail\n", "ENGINE\nLINES\n")
    assert masked.startswith("head\n# [embedded runtime: 2 lines, sha256 ")
    assert masked.endswith("]\ntail\n") and masked.count("\n") == 3
    assert without_engine("ENGINE\nLINES\n", "ENGINE\nLINES\n") != without_engine("ENGINE\nLINE\n", "ENGINE\nLINE\n")
    with pytest.raises(AssertionError):
        without_engine("ENGINE\nENGINE\n", "ENGINE\n")


def source_segments(text: str, nodes) -> list:
    """The source text of each node (``ast.get_source_segment`` splits the whole text on every call)."""
    lines = text.splitlines(keepends=True)

    def segment(node):
        first, last = node.lineno - 1, node.end_lineno - 1
        if first == last:
            return lines[first].encode()[node.col_offset:node.end_col_offset].decode()
        head = lines[first].encode()[node.col_offset:].decode()
        return head + "".join(lines[first + 1:last]) + lines[last].encode()[:node.end_col_offset].decode()

    return [segment(node) for node in nodes]


@pytest.mark.parametrize("composite, extra, more", [
    (False, (), ()),
    (True, ("datetime",), ()),
    (True, (), ("smdl.generate.codegen.rootparams",)),
])
def test_embedded_runtime_is_the_runtime_source(composite, extra, more):
    """Every statement the executor embeds is the runtime's own source text, in the runtime's order,
    and nothing else is embedded but the merged imports."""
    from smdl.generate.codegen.embed import RUNTIME, runtime_parts
    from smdl.generate.codegen.executor import engine_source
    from smdl.generate.codegen.executor_tree import COMPOSITE

    engine = engine_source(extra, composite, more)
    modules = (*(COMPOSITE if composite else ()), *more)
    parts = runtime_parts(modules)
    assert [part.module for part in parts] == [name for name, _ in RUNTIME] + list(modules)
    embedded = [node for node in ast.parse(engine).body if not isinstance(node, (ast.Import, ast.ImportFrom))]
    expected = []
    for part in parts:
        assert part.text == Path(importlib.import_module(part.module).__file__).read_text(encoding="utf-8")
        taken = []
        for index, node in enumerate(ast.parse(part.text).body):
            if isinstance(node, (ast.Import, ast.ImportFrom)) or (index == 0 and isinstance(node, ast.Expr)):
                continue  # imports are merged; a module docstring is not embedded
            if part.names is not None and not set(defined_names(node)) & set(part.names):
                continue
            taken.append(node)
        expected += source_segments(part.text, taken)
    assert source_segments(engine, embedded) == expected

    def imported(tree):
        return {(type(node).__name__, getattr(node, "module", None), alias.name, alias.asname)
                for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom)) for alias in node.names}

    own = set().union(*(imported(ast.parse(part.text)) for part in parts))
    own = {item for item in own if item[1] != "__future__" and not (item[1] or item[2]).startswith("smdl")}
    assert imported(ast.parse(engine)) <= own | {("Import", None, name, None) for name in extra}


@pytest.mark.parametrize("path", valid_examples(), ids=lambda p: p.stem)
def test_output_is_deterministic_and_headed(path):
    first = generate_executor(spec_of(path), str(path))
    second = generate_executor(smdl.load(path).spec, str(path))
    assert first == second
    assert first.startswith(f"# Generated by smdl {smdl.__version__} from the spec {path.name!r}")


def test_executor_does_not_depend_on_paths_of_the_machine(tmp_path):
    copy = tmp_path / "pick_and_place.toml"
    copy.write_text(POSTER[0].read_text(encoding="utf-8"), encoding="utf-8")
    assert generate_executor(spec_of(copy), str(copy)) == generate_executor(spec_of(POSTER[0]), str(POSTER[0]))


COMPOSED = [ROOT / "examples" / "composition" / name
            for name in ("pick_and_place.toml", "move_while_scanning.toml", "inline_nested.toml", "nested_concurrence.toml")]
# roots with [parameters], bound when the executor runs: flat, and composed with a concurrence
PARAMETERISED = [ROOT / "examples" / "composition" / "pick.toml",
                 *(ROOT / "tests" / "runtime_support" / "params" / name for name in ("flat.toml", "deliver.toml"))]


# ruff and mypy take about 2 s a file: a flat, a composed and a parameterised one by default, the rest slow
LINTED_BY_DEFAULT = {POSTER[0], COMPOSED[0], PARAMETERISED[-1]}


@pytest.mark.parametrize("path", [p if p in LINTED_BY_DEFAULT else pytest.param(p, marks=pytest.mark.slow)
                                  for p in POSTER + COMPOSED + PARAMETERISED], ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_generated_file_passes_py_compile_ruff_and_mypy(path, tmp_path):
    target = tmp_path / f"{path.stem}_executor.py"
    target.write_text(generate_executor(spec_of(path), path.name), encoding="utf-8")
    py_compile.compile(str(target), doraise=True)
    check(target)


def check(target):
    ruff = subprocess.run(  # noqa: PLW1510 -- the return code is the assertion
        [tool("ruff"), "check", "--isolated", "--no-cache", str(target)], capture_output=True, text=True
    )
    assert ruff.returncode == 0, ruff.stdout + ruff.stderr
    mypy = subprocess.run(  # noqa: PLW1510 -- the return code is the assertion
        [tool("mypy"), "--no-incremental", "--cache-dir", os.devnull, str(target)],
        capture_output=True, text=True, cwd=target.parent,
    )
    assert mypy.returncode == 0, mypy.stdout + mypy.stderr


def test_executor_imports_only_stdlib_and_names_state_modules_as_data(tmp_path):
    text = generate_executor(spec_of(POSTER[0]), "pick_and_place.toml")
    tree = ast.parse(text)
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module.split(".")[0])
    assert imported <= set(sys.stdlib_module_names)
    assert "smdl" not in imported
    assert "'mdr_navigation_behaviours.move_base'" in text


# -- the command ----------------------------------------------------------------------------------


def test_cli_writes_file_atomically_and_to_stdout(tmp_path):
    runner = CliRunner()
    out = tmp_path / "ex.py"
    out.write_text("old", encoding="utf-8")
    result = runner.invoke(cli, ["generate", "executor", str(POSTER[0]), "-o", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert result.stdout == "" and "wrote" in result.stderr
    assert out.read_text(encoding="utf-8") == generate_executor(spec_of(POSTER[0]), str(POSTER[0]))
    assert [p.name for p in tmp_path.iterdir()] == ["ex.py"]  # no temporary file left behind
    result = runner.invoke(cli, ["generate", "executor", str(POSTER[0]), "-o", "-"], catch_exceptions=False)
    assert result.exit_code == 0 and result.stdout == out.read_text(encoding="utf-8")


def test_cli_refuses_a_spec_with_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(POSTER[1].read_text(encoding="utf-8").replace('done = "DONE"', 'done = "DOEN"'), encoding="utf-8")
    out = tmp_path / "ex.py"
    result = CliRunner().invoke(cli, ["generate", "executor", str(bad), "-o", str(out)], catch_exceptions=False)
    assert result.exit_code == 2
    assert "SM101" in result.stderr and result.stdout == ""
    assert not out.exists()


def test_cli_reports_unwritable_output(tmp_path):
    result = CliRunner().invoke(
        cli, ["generate", "executor", str(POSTER[0]), "-o", str(tmp_path / "no" / "ex.py")], catch_exceptions=False
    )
    assert result.exit_code == 2 and "cannot write" in result.stderr


def test_python_file_runs_the_demo(tmp_path):
    demo = ROOT / "examples" / "demo"
    target = tmp_path / "demo_executor.py"
    target.write_text(generate_executor(spec_of(demo / "pick_and_place.toml"), "pick_and_place.toml"))
    events = tmp_path / "events.jsonl"
    proc = subprocess.run(  # noqa: PLW1510 -- the return code is the assertion
        [sys.executable, str(target), "--path", str(demo), "--events", str(events),
         "--set", "PICK.failures=0", "--set", "SCAN_TABLE.failures=0"],
        capture_output=True, text=True, timeout=60, env={**os.environ, "PYTHONPATH": ""},
    )
    assert proc.returncode == 0, proc.stderr
    assert "FINISHED with outcome `DONE` after 4 state(s)" in proc.stderr
    assert len(events.read_text().splitlines()) == 1 + 4 + 1  # started, one transition per step, finished
    unlucky = subprocess.run(  # noqa: PLW1510 -- the return code is the assertion
        [sys.executable, str(target), "--path", str(demo), "--quiet", "--set", "PICK.failures=9",
         "--set", "SCAN_TABLE.failures=0"],
        capture_output=True, text=True, timeout=60,
    )
    assert unlucky.returncode == 1 and unlucky.stderr == "" and unlucky.stdout == ""
    usage = subprocess.run([sys.executable, str(target), "--set", "NOPE.x=1"], capture_output=True, text=True, check=False)
    assert usage.returncode == 2 and "no state `NOPE`" in usage.stderr


# -- no injection ---------------------------------------------------------------------------------

HOSTILE = [
    "%(prog)s %", "'", '"', "\\", "\\'", "a\nb", '"""', "'''", "{{ sm_id }}", "{% if x %}", "# comment",
    "x'); import os; os.system('echo pwned'); ('", '"""\nimport os\nos._exit(7)\n"""',
    "\r", "\u2028", "\x00", "__import__('os')._exit(9)", "}}{{", "\\N{BULLET}",
]


def hostile_spec(token, index):
    name = f"S{index}{token}"
    outcome = f"END{token}"
    text = spec_text(
        f"id{token}",
        [
            (name, "runtime_support.faults", "Returns", {f"done{token}": outcome, "done": outcome},
             {f"k{token}": token, "nested": {token: [token, 1.5]}, "inf": float("inf"), "nan": float("nan")}),
        ],
        [outcome],
        arguments={f"g{token}": token},
    )
    result = validate_text(text, "hostile.toml")
    assert result.errors == 0 and result.spec is not None, result.diagnostics
    return result.spec


def expected_top_level(tree):
    return [type(node).__name__ + ":" + _label(node) for node in tree.body]


def _label(node):
    if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
        return node.name
    if isinstance(node, ast.Assign):
        return ",".join(t.id for t in node.targets if isinstance(t, ast.Name))
    if isinstance(node, ast.AnnAssign):
        return node.target.id
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return ",".join(a.name for a in node.names)
    return ""


@pytest.fixture(scope="module")
def benign_shape():
    spec = hostile_spec("plain", 0)
    return expected_top_level(ast.parse(generate_executor(spec, "hostile.toml")))


@pytest.mark.parametrize("index", range(len(HOSTILE)))
def test_hostile_names_and_values_stay_data(index, benign_shape, tmp_path, monkeypatch):
    token = HOSTILE[index]
    spec = hostile_spec(token, index)
    text = generate_executor(spec, f"spec{token}.toml")
    tree = ast.parse(text)
    assert expected_top_level(tree) == benign_shape
    assert "pwned" not in "".join(ast.unparse(n) for n in tree.body if not isinstance(n, ast.Assign | ast.AnnAssign))
    module = build_executor(spec, tmp_path, f"spec{token}.toml")
    assert module.SM_ID == f"id{token}"
    name = f"S{index}{token}"
    assert module.PLAN[name][2][f"k{token}"] == token
    assert module.PLAN[name][2]["nested"] == {token: [token, 1.5]}
    events = []
    assert module.run(on_event=events.append) == f"END{token}"
    assert events[1]["state"] == name
    with pytest.raises(SystemExit) as stopped:
        module.main(["--help"])
    assert stopped.value.code == 0


def test_hostile_executor_passes_ruff_and_mypy(tmp_path):
    spec = hostile_spec('"""\'\'\'\\{{ x }}# \n', 99)
    target = tmp_path / "hostile_executor.py"
    target.write_text(generate_executor(spec, "h'\"\n.toml"), encoding="utf-8")
    py_compile.compile(str(target), doraise=True)
    check(target)


MOMENTS = (  # TOML has no fold: a time is never the second of two equal wall-clock times
    st.datetimes() | st.dates() | st.times()
    | st.datetimes(timezones=st.just(datetime.timezone(datetime.timedelta(hours=-8))))
).map(lambda moment: moment.replace(fold=0) if hasattr(moment, "fold") else moment)
LEAVES = st.booleans() | st.integers() | st.floats() | st.text() | MOMENTS


def nest(leaf, kinds):
    """``leaf`` wrapped in one array or table per entry of ``kinds`` (a TOML value that deep)."""
    value = leaf
    for index, kind in enumerate(kinds):
        value = [value, index] if kind else {f"k{index}": value, "'\"": index}
    return value


@st.composite
def deep_values(draw):
    """Values nested from 0 to 400 levels (tomli's limit), with odd leaves at the bottom."""
    depth = draw(st.sampled_from([0, 1, 49, 50, 51, 99, 100, 101, 199, 200, 201, 399, 400]))
    kinds = draw(st.lists(st.booleans(), min_size=depth, max_size=depth))
    return nest(draw(st.lists(LEAVES, max_size=3)), kinds)


def evaluate(source):
    return eval(source, {"__builtins__": {"float": float, "next": next}, "datetime": datetime})


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.recursive(
    LEAVES,
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(), children, max_size=3),
    max_leaves=8,
))
def test_python_literal_round_trips(value):
    assert repr(evaluate(python_literal(value))) == repr(value)


@settings(deadline=None, max_examples=examples(60), suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(deep_values())
def test_python_literal_of_deep_values_compiles_and_round_trips(value):
    source = python_literal(value)
    compile(f"VALUE = {{'a': ({source}, 1)}}", "<executor>", "exec")  # as placed in PLAN: a few levels more
    assert repr(evaluate(source)) == repr(value)
    assert needs_datetime(value) == ("datetime." in source)


@pytest.mark.slow  # 300 levels generated, compiled and run
def test_executor_with_arguments_nested_300_deep_compiles_and_runs(tmp_path):
    text = spec_text("deep", [("ONLY", "runtime_support.faults", "Returns", {"done": "DONE"}, {})], ["DONE"])
    text += "[state_descriptions.ONLY.arguments]\n"
    text += "deep = " + "[" * 300 + "1979-05-27, inf" + "]" * 300 + "\n"
    text += "table = " + "{ a = " * 300 + "nan" + " }" * 300 + "\n"
    spec = validate_text(text, "deep.toml").spec
    assert spec is not None
    target = tmp_path / "deep_executor.py"
    target.write_text(generate_executor(spec, "deep.toml"), encoding="utf-8")
    py_compile.compile(str(target), doraise=True)
    check(target)
    module = import_file(target)
    assert repr(module.PLAN["ONLY"][2]["deep"]) == repr(spec.state_arguments("ONLY")["deep"])
    assert module.run() == "DONE"


def test_datetime_arguments_become_datetime_literals(tmp_path):
    text = spec_text("dt", [("ONLY", "runtime_support.faults", "Returns", {"done": "DONE"}, {"x": 1})], ["DONE"])
    text += "when = 1979-05-27T07:32:00-08:00\nday = 1979-05-27\nclock = 07:32:00.5\n"
    spec = validate_text(text, "dt.toml").spec
    module = build_executor(spec, tmp_path)
    arguments = module.PLAN["ONLY"][2]
    import tomllib

    expected = tomllib.loads("when = 1979-05-27T07:32:00-08:00\nday = 1979-05-27\nclock = 07:32:00.5\n")
    assert arguments == {"x": 1, **expected}
    target = tmp_path / "dt_executor.py"
    target.write_text(generate_executor(spec, "dt.toml"), encoding="utf-8")
    check(target)


# -- differential: runtime and executor behave the same ---------------------------------------------


def run_both(spec, tmp_path, scripts=None, userdata=None, success=None, module=None):
    module = module or build_executor(spec, tmp_path)
    runtime_events, executor_events = [], []
    runtime = Machine(spec, states=scripted_states(spec, scripts or {})).run(
        userdata=dict(userdata or {}), on_event=runtime_events.append, success=success
    )
    outcome = module.run(
        dict(userdata or {}), on_event=executor_events.append, success=success,
        states=scripted_states(spec, scripts or {}),
    )
    assert comparable(runtime_events) == comparable(executor_events)
    assert outcome == (runtime.outcome if runtime.outcome is not None else runtime.result)
    assert executor_events[-1]["result"] == runtime.result
    return runtime, runtime_events


@pytest.mark.parametrize("path", valid_examples(), ids=lambda p: str(p.relative_to(ROOT / "examples")))
def test_differential_every_example_with_scripted_states(path, tmp_path):
    spec = spec_of(path)
    if spec.is_composite:
        return composed_differential(spec, build_executor(spec, tmp_path))
    module = build_executor(spec, tmp_path)
    first = spec.initial_state
    outcomes_of_first = list(spec.descriptions[first].transitions)
    scripts = [
        {},
        {first: [outcomes_of_first[-1]] * 3},
        {first: ["not_an_outcome"]},
        {first: [None]},
    ]
    results = set()
    for script in scripts:
        runtime, _ = run_both(spec, tmp_path, script, {"seed": 1}, module=module)
        results.add(runtime.result)
    assert "ERROR" in results and results & {"FINISHED", "FAILED"}


@pytest.mark.parametrize("path", sorted((ROOT / "examples" / "demo").glob("*.toml")), ids=lambda p: p.stem)
def test_differential_demo_with_real_states(path, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "demo"))
    spec = spec_of(path)
    module = build_executor(spec, tmp_path)
    quick = {name: {"duration_s": 0} for name in spec.descriptions}
    runtime_events, executor_events = [], []
    runtime = Machine(spec, arguments=quick).run(on_event=runtime_events.append)
    executor = module.run_machine(module.TABLE.with_arguments(quick), None, executor_events.append)
    assert comparable(runtime_events) == comparable(executor_events)
    assert (executor.outcome, executor.result, executor.trace) == (runtime.outcome, runtime.result, runtime.trace)
    assert runtime.result == ("FAILED" if "unlucky" in path.stem else "FINISHED")


def test_differential_import_problems(tmp_path):
    spec = spec_of(POSTER[0])
    module = build_executor(spec, tmp_path)
    runtime_events, executor_events = [], []
    runtime = Machine(spec).run(on_event=runtime_events.append)
    assert module.run(on_event=executor_events.append) == "ERROR" == runtime.result
    assert comparable(runtime_events) == comparable(executor_events)


def run_both_trees(spec, module, scripts, order=(), hold=()):
    """The runtime and the executor on fresh gated fakes with the same script and release order."""
    runtime_events, executor_events = [], []
    runtime = Machine(spec, states=tree_states(spec, scripts, order, hold)).run(
        userdata={"seed": 1}, on_event=runtime_events.append)
    executor = module.execute({"seed": 1}, on_event=executor_events.append,
                              states=tree_states(spec, scripts, order, hold))
    threads = any(node.concurrences for node in module.TABLE.root.walk())
    if threads:
        assert unordered(comparable(runtime_events)) == unordered(comparable(executor_events))
    else:
        assert comparable(runtime_events) == comparable(executor_events)
    assert (executor.outcome, executor.result, executor.path_trace if not threads else sorted(executor.path_trace)) == (
        runtime.outcome, runtime.result, runtime.path_trace if not threads else sorted(runtime.path_trace))
    assert any("path" in e for e in executor_events)
    return runtime


# Each concurrent example (by sm_id): the release order of its concurrent leaves and a script the order
# holds for (every gated leaf runs in it); a new concurrent example needs one.
ORDERS = {
    "fetch_cup_on_the_way": (
        ["MOVE_WHILE_SCANNING/SCAN/LOOK", "MOVE_WHILE_SCANNING/SCAN/DETECT"], ["MOVE_WHILE_SCANNING/MOVE"],
        {"MOVE_WHILE_SCANNING/SCAN/LOOK": ["succeeded"]},
    ),
    "guarded_approach": (  # the scan inside the inner concurrence decides both: DRIVE and OBSTACLES are preempted
        ["APPROACH_AND_WATCH/WATCH/SCAN/LOOK", "APPROACH_AND_WATCH/WATCH/SCAN/DETECT"],
        ["APPROACH_AND_WATCH/DRIVE", "APPROACH_AND_WATCH/WATCH/OBSTACLES"],
        {"APPROACH_AND_WATCH/WATCH/SCAN/LOOK": ["succeeded"]},
    ),
}


def composed_differential(spec, module):
    leaves = list(leaf_fallbacks(spec))
    if any(node.concurrences for node in module.TABLE.root.walk()):
        assert spec.sm_id in ORDERS, "add a release order for this concurrent example"
        order, hold, script = ORDERS[spec.sm_id]
        scripts = [script, {**script, order[0]: ["not_an_outcome"]}]
    else:
        order, hold, first = (), (), next((key for key in leaves if "/" not in key), leaves[0])
        scripts = [{}, {first: ["not_an_outcome"]}, *({key: [None]} for key in leaves)]  # each leaf fails once
    results = [run_both_trees(spec, module, script, order, hold).result for script in scripts]
    assert results[0] in {"FINISHED", "FAILED"} and "ERROR" in results[1:]


@pytest.mark.parametrize(("order", "hold", "outcome", "decided"), [
    (["MOVE_WHILE_SCANNING/SCAN/LOOK", "MOVE_WHILE_SCANNING/SCAN/DETECT"], ["MOVE_WHILE_SCANNING/MOVE"],
     "found", "PICK"),
    (["MOVE_WHILE_SCANNING/MOVE"], ["MOVE_WHILE_SCANNING/SCAN/LOOK"], "arrived", "SEARCH_AT_GOAL"),
])
def test_differential_concurrence_follows_the_release_order(tmp_path, order, hold, outcome, decided):
    spec = spec_of(ROOT / "examples" / "composition" / "move_while_scanning.toml")
    module = build_executor(spec, tmp_path)
    events = []
    script = {"MOVE_WHILE_SCANNING/SCAN/LOOK": ["succeeded"]}
    run_both_trees(spec, module, script, order, hold)
    module.execute(on_event=events.append, states=tree_states(spec, script, order, hold))
    decision = next(e for e in events if e["event"] == "concurrence_decided")
    assert decision["outcome"] == outcome
    assert [e["target"] for e in events if e["event"] == "transition" and e.get("state") == "MOVE_WHILE_SCANNING"
            and "path" in e and len(e["path"]) == 1][:1] == [decided]


NAMES = st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ_'\"\\ {}#é", min_size=1, max_size=6)


@st.composite
def machines(draw):
    """Random valid machines: every state has a way towards an outcome, plus random edges."""
    count = draw(st.integers(1, 6))
    names = draw(st.lists(NAMES, min_size=count + 3, max_size=count + 3, unique=True))
    states, outcomes = names[:count], names[count:count + draw(st.integers(1, 3))]
    rows = []
    for index, name in enumerate(states):
        forward = states[index + 1:] + outcomes
        transitions = {"go": draw(st.sampled_from(forward))}
        for label in draw(st.lists(st.sampled_from(["a", "b", "retry", "x'y", "{{z}}"]), max_size=3, unique=True)):
            transitions[label] = draw(st.sampled_from(states + outcomes))
        rows.append((name, "runtime_support.faults", "Returns", transitions, {}))
    text = spec_text(draw(NAMES), rows, outcomes)
    result = validate_text(text, "random.toml")
    assert result.errors == 0, result.diagnostics
    spec = result.spec
    scripts = {
        name: draw(st.lists(st.sampled_from([*spec.descriptions[name].transitions, "bogus", 7]), max_size=4))
        for name in states
    }
    success = draw(st.none() | st.lists(st.sampled_from(outcomes), max_size=2))
    return spec, scripts, success


@pytest.mark.slow
@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(machines())
def test_differential_random_machines(tmp_path, case):
    spec, scripts, success = case
    runtime, events = run_both(spec, tmp_path, scripts, {"n": 0}, success)
    assert events[0]["event"] == "started" and events[-1]["event"] == "finished"
    assert runtime.result in {"FINISHED", "FAILED", "ERROR"}


def test_scripted_fake_follows_its_script():
    fake = Scripted(["a", "b"], "c")
    board = smdl.runtime.Userdata()
    assert [fake.execute(board) for _ in range(4)] == ["a", "b", "c", "c"]
    assert board["calls"] == 4


def test_executor_preempts_like_the_runtime(tmp_path):
    import threading

    from runtime_support.faults import SleepsUntilPreempted

    text = spec_text("p", [("A", "runtime_support.faults", "SleepsUntilPreempted", {"done": "DONE"}, {})], ["DONE"])
    spec = validate_text(text, "p.toml").spec
    module = build_executor(spec, tmp_path)
    events = []
    out = {}
    sleeper = SleepsUntilPreempted(limit_s=10)
    thread = threading.Thread(
        target=lambda: out.setdefault("o", module.run(on_event=events.append, states={"A": sleeper})), daemon=True
    )
    thread.start()
    assert sleeper.started.wait(10), "the state never started"  # a deadline, never a busy-wait
    module.request_preempt()
    thread.join(10)
    assert not thread.is_alive()
    assert out["o"] == "PREEMPTED" and events[-1]["result"] == "PREEMPTED"
    assert [e["event"] for e in events] == ["started", "transition", "finished"] and events[1]["target"] is None
    assert import_file  # the helper is shared with other tests


def test_differential_valid_corpus_specs(corpus_dir, tmp_path):
    """The real ROPOD specs that validate run the same through both (scripted states)."""
    compared = 0
    for path in sorted((corpus_dir / "ropod_experiment_executor").rglob("*.toml*")):
        result = validate_text(path.read_text(encoding="utf-8"), path.name)
        if result.errors or result.spec is None:
            continue
        run_both(result.spec, tmp_path, {}, {"seed": 1})
        compared += 1
    assert compared >= 10


def test_cli_refuses_to_overwrite_the_spec(tmp_path):
    spec = tmp_path / "s.toml"
    original = POSTER[0].read_text(encoding="utf-8")
    spec.write_text(original, encoding="utf-8")
    (tmp_path / "link.toml").symlink_to(spec)
    for output in (spec, tmp_path / "link.toml", tmp_path / "." / "s.toml"):
        result = CliRunner().invoke(cli, ["generate", "executor", str(spec), "-o", str(output)], catch_exceptions=False)
        assert result.exit_code == 2
        assert "is the spec itself: refusing to overwrite it" in result.stderr
        assert spec.read_text(encoding="utf-8") == original


COMPOSED_SPEC = '''
sm_id = "outer"
states = ["PICK"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.PICK]
initial_state = true
transitions = { PICKED = "DONE", FAILED = "FAILED" }

[state_descriptions.PICK.machine]
states = ["GRASP"]
outcomes = ["PICKED", "FAILED"]

[state_descriptions.PICK.machine.state_descriptions.GRASP]
state_module_name = "said_fake"
state_class_name = "Says"
initial_state = true
arguments = { word = "succeeded" }
transitions = { succeeded = "PICKED", failed = "FAILED" }
'''


def test_composed_executor_runs_standalone_with_set_by_path(tmp_path):
    (tmp_path / "said_fake.py").write_text(
        "class Says:\n    def __init__(self, word):\n        self.word = word\n\n"
        "    def execute(self, userdata):\n        return self.word\n", encoding="utf-8")
    spec = validate_text(COMPOSED_SPEC, "outer.toml").spec
    text = generate_executor(spec, "outer.toml")
    tree = ast.parse(text)
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imported <= set(sys.stdlib_module_names)
    target = tmp_path / "outer_executor.py"
    target.write_text(text, encoding="utf-8")
    events = tmp_path / "events.jsonl"

    def run(*args):
        return subprocess.run([sys.executable, str(target), "--path", str(tmp_path), "--quiet", *args],  # noqa: PLW1510
                              capture_output=True, text=True, cwd=tmp_path, timeout=60)

    assert run("--events", str(events)).returncode == 0
    assert '"path": ["PICK", "GRASP"]' in events.read_text(encoding="utf-8")
    assert run("--set", "PICK/GRASP.word=failed").returncode == 1
    unknown = run("--set", "GRASP.word=failed")
    assert unknown.returncode == 2 and "PICK/GRASP" in unknown.stderr
