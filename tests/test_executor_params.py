"""A generated executor binds its root's ``[parameters]`` when it runs, as ``smdl run --param`` does.

The specs of tests/runtime_support/params use each root parameter at several depths (root
leaves and global arguments, a machine of another file, the inline machine inside it, both
branches of a concurrence); their leaves (``runtime_support.recorder.Records``) write the
arguments they were built with into userdata, so the ``finished`` event shows what arrived.
"""

from __future__ import annotations

import datetime
import json
import os
import shutil
import subprocess
import sys

import pytest
from click.testing import CliRunner
from conftest import ROOT, examples, valid_examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from runtime_support.executors import build_executor, comparable
from runtime_support.trees import unordered

import smdl
from smdl.cli import cli
from smdl.compose.tree import instantiate
from smdl.generate.codegen.executor import executor_context, generate_executor
from smdl.generate.codegen.executor_params import check_only_values_differ, parameterised
from smdl.generate.codegen.rootparams import RootParameter, bind_value
from smdl.runtime import Machine

TESTS = ROOT / "tests"
PARAMS = TESTS / "runtime_support" / "params"
DELIVER = PARAMS / "deliver.toml"
FLAT = PARAMS / "flat.toml"
LEAVES = ("GO", "FETCH/LOOK", "FETCH/GRAB/CLOSE", "BOTH/LEFT", "BOTH/RIGHT/MOVE")
UNKNOWN = ("smdl: --param `speed`: machine `deliver` declares no parameter `speed` "
           "(its parameters: `target`, `tries`, `pose`)\n")


def spec_of(path):
    return smdl.load(path).spec


@pytest.fixture(scope="module")
def deliver(tmp_path_factory):
    """The executor of deliver.toml, imported once (its runs share nothing)."""
    return build_executor(spec_of(DELIVER), tmp_path_factory.mktemp("deliver"), "deliver.toml")


def arrived(result):
    """What each leaf was built with, by its key."""
    return {key: result.userdata[key] for key in LEAVES if key in result.userdata}


def runtime_run(spec, values, events=None):
    """What ``smdl run --param`` runs: the unbound root bound again with ``values``."""
    return Machine(instantiate(spec.unbound, values)).run(on_event=events.append if events is not None else None)


# -- generation --------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", valid_examples(), ids=lambda p: str(p.relative_to(ROOT / "examples")))
def test_only_specs_whose_root_declares_parameters_get_them(path):
    spec = spec_of(path)
    text = generate_executor(spec, path.name)
    assert ("PARAMETERS: dict[str, Any]" in text) == (spec.parameters is not None)
    assert ("def add_parameter_option" in text) == (spec.parameters is not None)
    if spec.parameters is None:
        spec.unbound = None  # the executor of the values bound at validation: today's for these specs
        assert generate_executor(spec, path.name) == text


def test_placeholders_stand_exactly_where_the_values_went(deliver):
    plan = deliver.PLAN
    assert repr(plan["GO"][2]) == ("{'where': RootParameter('target'), 'key': 'GO', 'goal': RootParameter('target'), "
                                   "'pose': RootParameter('pose'), "
                                   "'both': [RootParameter('tries'), {'inner': RootParameter('target')}]}")
    assert repr(plan["FETCH/GRAB/CLOSE"][2]) == "{'key': 'FETCH/GRAB/CLOSE', 'on': RootParameter('target'), " \
                                                "'times': [RootParameter('tries')]}"
    assert repr(plan["BOTH/RIGHT/MOVE"][2]["speed"]) == "RootParameter('tries')"
    assert deliver.PARAMETERS == {"target": "kitchen", "tries": 2, "pose": {"x": 1.5, "y": [0, float("inf")]}}
    for key, (_, _, arguments) in deliver.TABLE.plan.items():
        assert "RootParameter" not in repr(arguments), key


def test_a_parameterised_executor_imports_only_the_standard_library():
    import ast

    tree = ast.parse(generate_executor(spec_of(DELIVER), "deliver.toml"))
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imported <= set(sys.stdlib_module_names)


def test_the_placeholder_tree_differs_from_the_validated_one_in_argument_values_only():
    spec = spec_of(DELIVER)
    context = executor_context(spec, "deliver.toml")
    spec.unbound = None
    plain = executor_context(spec, "deliver.toml")
    for key in ("sm_id", "initial", "outcomes", "success", "transitions"):
        assert context[key] == plain[key]
    for key in ("sources", "machines", "concurrences"):
        assert context["tree"][key] == plain["tree"][key]
    assert "RootParameter" not in repr({k: v for k, v in context["tree"].items() if k not in ("plan", "arguments")})


def test_a_placeholder_tree_of_another_shape_is_refused():
    from smdl.generate.codegen.executor import _tree_context

    spec = spec_of(DELIVER)
    placeholders = parameterised(spec)
    bound, marked = _tree_context(spec, "d.toml"), _tree_context(placeholders.spec, "d.toml")
    check_only_values_differ(bound, marked, placeholders.defaults)
    for change in ({"sm_id": "'other'"}, {"outcomes": ["'DONE'"]}):
        with pytest.raises(ValueError, match="changes the executor"):
            check_only_values_differ(bound, {**marked, **change}, placeholders.defaults)
    with pytest.raises(ValueError, match="does not give the validated arguments"):
        check_only_values_differ(bound, marked, {**placeholders.defaults, "target": "elsewhere"})


def test_bind_value_replaces_placeholders_at_any_depth_without_recursion():
    value = RootParameter("p")
    for index in range(5000):
        value = [value, index] if index % 2 else {"k": value}
    bound = bind_value(value, {"p": "here"})
    for index in reversed(range(5000)):
        bound = bound[0] if index % 2 else bound["k"]
    assert bound == "here"


def test_check_reports_drift_in_a_default_and_in_a_used_file(tmp_path):
    for name in ("deliver.toml", "fetch.toml"):
        shutil.copy(PARAMS / name, tmp_path / name)
    target = tmp_path / "ex.py"

    def invoke(*more):
        return CliRunner().invoke(cli, ["generate", "executor", str(tmp_path / "deliver.toml"), "-o", str(target),
                                        *more], catch_exceptions=False)

    assert invoke().exit_code == 0 and invoke("--check").exit_code == 0
    for name, old, new in (("deliver.toml", 'target = "kitchen"', 'target = "hall"'),
                           ("fetch.toml", 'key = "FETCH/LOOK"', 'key = "FETCH/LOOK2"')):
        path = tmp_path / name
        path.write_text(path.read_text().replace(old, new, 1))
        assert invoke("--check").exit_code == 1, name
        assert invoke().exit_code == 0 and invoke("--check").exit_code == 0


# -- running: the executor and the runtime agree ---------------------------------------------------


CASES = [
    {},
    {"target": "shelf"},
    {"tries": 7, "pose": {"a": [1, {"b": None}]}},
    {"target": ["a", "list"], "tries": datetime.date(1979, 5, 27), "pose": float("-inf")},
]


@pytest.mark.parametrize("values", CASES, ids=range(len(CASES)))
def test_executor_and_runtime_give_the_same_run_for_the_same_parameters(deliver, values):
    spec = spec_of(DELIVER)
    runtime_events, executor_events = [], []
    runtime = runtime_run(spec, values, runtime_events)
    executor = deliver.execute(on_event=executor_events.append, params=values)
    assert unordered(comparable(runtime_events)) == unordered(comparable(executor_events))
    assert (executor.outcome, executor.result) == (runtime.outcome, runtime.result) == ("DONE", "FINISHED")
    assert repr(arrived(executor)) == repr(arrived(runtime))
    binding = {**deliver.PARAMETERS, **values}
    assert arrived(executor)["FETCH/GRAB/CLOSE"] == {"on": binding["target"], "times": [binding["tries"]]}
    assert "RootParameter" not in repr(executor_events) + repr(executor)


def test_a_flat_root_with_parameters_runs_like_the_runtime(tmp_path):
    spec = spec_of(FLAT)
    assert not spec.is_composite
    module = build_executor(spec, tmp_path, "flat.toml")
    for values in ({}, {"outcome": "failed"}, {"outcome": "bogus"}, {"note": [1, {"two": 2}]}):
        runtime_events, executor_events = [], []
        runtime = runtime_run(spec, values, runtime_events)
        executor = module.execute(on_event=executor_events.append, params=values)
        assert comparable(runtime_events) == comparable(executor_events)
        assert (executor.outcome, executor.result, executor.trace) == (runtime.outcome, runtime.result, runtime.trace)
    assert module.run(params={"outcome": "failed"}) == "FAILED" and module.run() == "DONE"
    assert module.execute(params={"outcome": "bogus"}).result == "ERROR"


def test_run_refuses_a_parameter_the_root_does_not_declare(deliver):
    with pytest.raises(ValueError, match=r"machine `deliver` declares no parameter `speed` \(its parameters: "
                                         r"`target`, `tries`, `pose`\)"):
        deliver.run(params={"speed": 1})
    assert deliver.run(params=None) == deliver.run(params={}) == "DONE"


def toml_moments():
    fixed = datetime.timezone(datetime.timedelta(hours=5, minutes=30))
    return (st.datetimes() | st.datetimes(timezones=st.just(fixed)) | st.dates() | st.times()).map(
        lambda moment: moment.replace(fold=0) if hasattr(moment, "fold") else moment)


TOML_VALUES = st.recursive(
    st.booleans() | st.integers(-2**63, 2**63 - 1) | st.floats() | st.text() | toml_moments(),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(), children, max_size=3),
    max_leaves=10,
)


@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(target=TOML_VALUES, pose=TOML_VALUES)
@pytest.mark.slow  # a property run of whole executors
def test_any_toml_value_arrives_whole_at_every_leaf_that_uses_it(deliver, target, pose):
    result = deliver.execute(params={"target": target, "pose": pose})
    assert result.result == "FINISHED", result.message
    leaves = arrived(result)
    for where in (leaves["GO"]["goal"], leaves["GO"]["where"], leaves["GO"]["both"][1]["inner"],
                  leaves["FETCH/LOOK"]["surface"], leaves["FETCH/GRAB/CLOSE"]["on"], leaves["BOTH/LEFT"]["side"]):
        assert where is target
    assert leaves["GO"]["pose"] is pose and leaves["FETCH/LOOK"]["nested"]["deep"][0] is pose


# -- the generated module's command line -----------------------------------------------------------


def run_file(target, *args):
    return subprocess.run(  # noqa: PLW1510 -- the return code is the assertion
        [*target, "--path", str(TESTS), "--quiet", *args], capture_output=True, text=True, timeout=120,
        cwd=TESTS, env={**os.environ, "PYTHONPATH": ""},
    )


def finished(proc):
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def deliver_file(tmp_path_factory):
    target = tmp_path_factory.mktemp("cli") / "deliver_executor.py"
    target.write_text(generate_executor(spec_of(DELIVER), "deliver.toml"), encoding="utf-8")
    return [sys.executable, str(target)]


SMDL_RUN = [sys.executable, "-m", "smdl", "run", str(DELIVER)]


@pytest.mark.parametrize("args", [
    (),
    ("--param", "target=shelf", "--param", 'pose={"x": [1, 2.5, null]}', "--param", "tries=Infinity"),
    ("--param", "target=a=b", "--set", "GO.goal=overridden"),
], ids=["defaults", "three", "set-wins"])
def test_python_file_with_param_matches_smdl_run(deliver_file, args):
    executor = run_file(deliver_file, "--events", "-", *args)
    runtime = run_file(SMDL_RUN, "--events", "-", *args)
    assert executor.returncode == runtime.returncode == 0, executor.stderr + runtime.stderr
    events = [[json.loads(line) for line in proc.stdout.splitlines()] for proc in (executor, runtime)]
    assert unordered(comparable(events[0])) == unordered(comparable(events[1]))
    if args:
        shown = finished(executor)["userdata"]
        assert shown["FETCH/GRAB/CLOSE"]["on"] == shown["BOTH/LEFT"]["side"] == args[1].partition("=")[2]


@pytest.mark.parametrize(("args", "message"), [
    (("--param", "speed=1"), UNKNOWN),
    (("--param", "target"), "smdl: --param 'target': expected NAME=VALUE (no `=`), for example `--param surface=shelf`\n"),
    (("--param", "speed-1=1"), UNKNOWN.replace("`speed`", "`speed-1`")),
    (("--param", "target=" + "[" * 100_000), "smdl: --param target: the JSON is nested too deeply\n"),
    (("--param", "target=" + "9" * 5000), "smdl: --param target: an integer of more than 4300 digits cannot be read; "
                                          "to pass the digits as text, quote them as a JSON string\n"),
], ids=["unknown", "no-equals", "not-an-identifier", "too-deep", "too-many-digits"])
def test_python_file_refuses_bad_param_like_smdl_run(deliver_file, args, message):
    executor = run_file(deliver_file, *args)
    runtime = run_file(SMDL_RUN, *args)
    assert (executor.returncode, executor.stderr, executor.stdout) == (2, message, "")
    assert (runtime.returncode, runtime.stderr) == (2, message)


def test_python_file_of_a_spec_without_parameters_has_no_param_option(tmp_path):
    target = tmp_path / "plain.py"
    target.write_text(generate_executor(spec_of(ROOT / "examples" / "pick_and_place.toml"), "p.toml"))
    proc = run_file([sys.executable, str(target)], "--param", "x=1")
    assert proc.returncode == 2 and "unrecognized arguments: --param x=1" in proc.stderr


def test_flat_python_file_binds_param(tmp_path):
    target = tmp_path / "flat_executor.py"
    target.write_text(generate_executor(spec_of(FLAT), "flat.toml"), encoding="utf-8")
    command = [sys.executable, str(target)]
    assert run_file(command).returncode == 0
    assert run_file(command, "--param", "outcome=failed").returncode == 1
    assert run_file(command, "--param", "outcome=bogus").returncode == 3
    shown = finished(run_file(command, "--events", "-", "--param", 'note=[1, "x"]'))["userdata"]
    assert shown == {"TRY": {"note": [1, "x"]}, "REPORT": {"note": [1, "x"], "seen": ["done"]}}


def test_cli_reports_a_failed_placeholder_check_in_one_line(tmp_path, monkeypatch):
    import smdl.generate.codegen.executor_params as executor_params

    def refuse(bound, marked, defaults):
        raise ValueError("binding the root's parameters changes the executor's `sm_id`")

    monkeypatch.setattr(executor_params, "check_only_values_differ", refuse)
    target = tmp_path / "ex.py"
    result = CliRunner().invoke(cli, ["generate", "executor", str(DELIVER), "-o", str(target)], catch_exceptions=False)
    assert (result.exit_code, result.stdout) == (2, "")
    assert result.stderr == ("smdl generate executor: internal error: binding the root's parameters changes the "
                             "executor's `sm_id`\n")
    assert not target.exists()


def toml_text(value) -> str:
    """``value`` written as TOML (TOML's dates and times are ISO 8601, its floats Python's repr)."""
    from runtime_support.specs import toml_string

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (datetime.datetime, datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_text(item) for item in value) + "]"
    return "{" + ", ".join(f"{toml_string(k)} = {toml_text(v)}" for k, v in value.items()) + "}"


def not_a_reference(value) -> bool:
    """A one-key table `{ param = "..." }` inside a parameterised machine is a reference (rule R4)."""
    if isinstance(value, dict):
        return not (len(value) == 1 and isinstance(value.get("param"), str)) and all(map(not_a_reference, value.values()))
    return all(map(not_a_reference, value)) if isinstance(value, list) else True


@settings(max_examples=examples(15), deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(default=TOML_VALUES.filter(not_a_reference), given_value=TOML_VALUES)
def test_any_toml_default_is_compiled_and_rebound_exactly(tmp_path, default, given_value):
    from smdl.validate.pipeline import validate_text

    text = (f'sm_id = "one"\nstates = ["A"]\noutcomes = ["DONE"]\n[parameters]\nvalue = {toml_text(default)}\n'
            '[state_descriptions.A]\nstate_module_name = "runtime_support.recorder"\nstate_class_name = "Records"\n'
            'initial_state = true\ntransitions = { done = "DONE" }\n'
            'arguments = { key = "A", whole = { param = "value" }, inside = [{ x = { param = "value" } }] }\n')
    result = validate_text(text, "one.toml")
    assert result.errors == 0, result.diagnostics
    module = build_executor(result.spec, tmp_path, "one.toml")  # the generator checks the defaults bind back
    shown = module.execute().userdata["A"]
    assert repr(shown) == repr({"whole": default, "inside": [{"x": default}]})
    rebound = module.execute(params={"value": given_value}).userdata["A"]
    assert rebound["whole"] is given_value and rebound["inside"][0]["x"] is given_value
