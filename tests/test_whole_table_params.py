"""A parameter used as a whole arguments table (`arguments = { param = "args" }`): its value
must be a table wherever it comes from (default, using state, --param), and no command
crashes on one that is not."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from smdl.validate.pipeline import validate_text

LEAF_MODULE = '''
class S:
    def __init__(self, **kw):
        self.kw = kw

    def execute(self, userdata):
        userdata["kw"] = self.kw
        return "go"
'''

ROOT = '''sm_id = "root"
states = ["A"]
outcomes = ["DONE"]

[parameters]
args = {default}

[state_descriptions.A]
state_module_name = "wholetable_leaf"
state_class_name = "S"
initial_state = true
transitions = {{ go = "DONE" }}
arguments = {{ param = "args" }}
'''

NESTED = '''sm_id = "nest"
states = ["A"]
outcomes = ["DONE"]

[state_descriptions.A]
initial_state = true
transitions = { OUT = "DONE" }
arguments = { args = 5 }

[state_descriptions.A.machine]
states = ["B"]
outcomes = ["OUT"]
[state_descriptions.A.machine.parameters]
args = { speed = 1 }
[state_descriptions.A.machine.state_descriptions.B]
state_module_name = "wholetable_leaf"
state_class_name = "S"
initial_state = true
transitions = { go = "OUT" }
arguments = { param = "args" }
'''


def smdl(*args, cwd):
    return subprocess.run([sys.executable, "-m", "smdl", *args], cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "wholetable_leaf.py").write_text(LEAF_MODULE, encoding="utf-8")
    (tmp_path / "root.toml").write_text(ROOT.format(default="{ speed = 1 }"), encoding="utf-8")
    return tmp_path


@pytest.mark.parametrize("default, kind", [("5", "an integer"), ('"fast"', "a string"), ("[1]", "an array"),
                                           ("true", "a boolean")])
def test_a_default_that_is_not_a_table_is_one_sm004(default, kind):
    result = validate_text(ROOT.format(default=default), "root.toml")
    assert [(d.code, d.line) for d in result.diagnostics] == [("SM004", 6)]
    assert kind in result.diagnostics[0].message


def test_a_using_state_binding_a_non_table_is_sm004_not_a_crash():
    result = validate_text(NESTED, "nest.toml")
    assert [d.code for d in result.diagnostics] == ["SM004"]
    message = result.diagnostics[0].message
    assert "`args`" in message and "state `B`" in message and "not an integer" in message


def test_run_binds_a_whole_table_parameter(folder):
    done = smdl("run", "root.toml", "--param", 'args={"speed": 3}', "--events", "-", cwd=folder)
    assert done.returncode == 0, done.stderr
    finished = json.loads(done.stdout.splitlines()[-1])
    assert finished["userdata"]["kw"]["speed"] == 3


@pytest.mark.parametrize("value, kind", [("5", "an integer"), ("[1]", "an array"), ("fast", "a string")])
def test_run_refuses_a_non_table_for_a_whole_table_parameter(folder, value, kind):
    done = smdl("run", "root.toml", "--param", f"args={value}", cwd=folder)
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr == (f"smdl: --param args: parameter `args` is the whole arguments table of state `A`, "
                           f"so its value must be a table of arguments, not {kind}\n")


def test_an_executor_of_a_whole_table_parameter_runs_with_the_default_and_takes_no_param(folder):
    made = smdl("generate", "executor", "root.toml", "-o", "root_exec.py", cwd=folder)
    assert made.returncode == 0, made.stderr
    ran = subprocess.run([sys.executable, "root_exec.py", "--events", "-"], cwd=folder, capture_output=True,
                         text=True, timeout=120)
    assert ran.returncode == 0, ran.stderr
    assert json.loads(ran.stdout.splitlines()[-1])["userdata"]["kw"]["speed"] == 1
    refused = subprocess.run([sys.executable, "root_exec.py", "--param", 'args={"speed": 3}'], cwd=folder,
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "--param" in refused.stderr
