"""Behaviour that mutation testing found unpinned: each test here fails on one mutant that the rest of
the suite let through (issue "One-way layers", Tests that pin behaviour). The mutant each one kills is
named in its docstring; every one was applied by hand and seen to fail the test.

Every run is deterministic: no sleeps, no waiting on threads' timing (the concurrence's evaluation
order is driven directly, and preemption is asked from inside a state or before the run starts).
"""

from __future__ import annotations

import json
import math
import threading
from types import SimpleNamespace

import pytest
import tomli
import yaml
from click.testing import CliRunner
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import smdl
from smdl.cli import cli
from smdl.generate.convert import convert_file
from smdl.runtime import FINISHED, PREEMPTED, Machine
from smdl.runtime.concurrent import ConcurrentState
from smdl.runtime.tree import Concurrence


def findings(tmp_path, name, text, *args):
    """``[(code, line, column, end_line, end_column)]`` of ``smdl validate -f json`` on one file."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    result = CliRunner().invoke(cli, ["validate", "-f", "json", *args, str(path)], catch_exceptions=False)
    assert result.exit_code in (0, 1), result.output
    (report,) = json.loads(result.stdout)["files"]
    return [(d["code"], d["line"], d["column"], d["end_line"], d["end_column"]) for d in report["diagnostics"]]


# -- 1. a concurrence decides after each branch's end, in turn -----------------------------------------


def waiting_concurrence(outcome_map, names):
    """A concurrence that only waits and decides (no threads): its spec and one stub runner per branch."""
    state = object.__new__(ConcurrentState)
    state.spec = Concurrence(("BOTH",), {}, outcome_map, "failed", "on_decision")
    state.runners = [SimpleNamespace(branch=SimpleNamespace(name=n), preempt=lambda: None) for n in names]
    state.interrupted = []  # no branch ended by a KeyboardInterrupt
    return state


@pytest.mark.parametrize("order", [["A", "B"], ["B", "A"]])
def test_ends_that_arrive_together_are_still_evaluated_one_at_a_time(order):
    """Mutant: ``_wait`` decides on every end seen so far (``_first_satisfied(ended)``) instead of the
    ends up to the one being evaluated. Two branches that end before the waiter looks are taken in
    the order they ended: after A alone, `a_only` is satisfied, so `both` (earlier in the map, but
    needing B too) never gets the chance; ended B first, nothing decides until A, then `both` does."""
    state = waiting_concurrence({"both": {"A": ["done"], "B": ["done"]}, "a_only": {"A": ["done"]}}, ["A", "B"])
    ended = {name: ("done", None, None) for name in order}
    decision, asked, failure = state._wait(threading.Condition(), ended, list(order))
    assert (decision, asked, failure) == ("a_only" if order[0] == "A" else "both", [], None)


# -- 2. --preempt follow: a branch that serviced the request is not asked again -------------------------

PAIR = """
sm_id = "pair"
states = ["BOTH"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.BOTH]
initial_state = true
transitions = { done = "DONE", failed = "FAILED" }

[state_descriptions.BOTH.concurrence]
default_outcome = "failed"

[state_descriptions.BOTH.concurrence.branches.SOLO]
state_module_name = "fakes"
state_class_name = "Solo"

[state_descriptions.BOTH.concurrence.branches.PAIR.machine]
states = ["FIRST", "SECOND"]
outcomes = ["OK"]

[state_descriptions.BOTH.concurrence.branches.PAIR.machine.state_descriptions.FIRST]
state_module_name = "fakes"
state_class_name = "First"
initial_state = true
transitions = { next = "SECOND" }

[state_descriptions.BOTH.concurrence.branches.PAIR.machine.state_descriptions.SECOND]
state_module_name = "fakes"
state_class_name = "Second"
transitions = { next = "OK" }

[state_descriptions.BOTH.concurrence.outcome_map]
done = { SOLO = "next", PAIR = "OK" }
"""


class Servicing:
    """A leaf that records being asked to stop and, asked, services the request before it returns."""

    def __init__(self, log, key, services=True):
        self.log, self.key, self.services, self.pending = log, key, services, False

    def execute(self, userdata):
        self.log.append(("ran", self.key))
        if self.services:
            self.pending = False
        return "next"

    def request_preempt(self):
        self.log.append(("asked", self.key))
        self.pending = True

    def preempt_requested(self):
        return self.pending


def run_pair(services_first):
    log: list = []
    states = {key: Servicing(log, key, key != "BOTH/PAIR/FIRST" or services_first)
              for key in ("BOTH/SOLO", "BOTH/PAIR/FIRST", "BOTH/PAIR/SECOND")}
    machine = Machine(smdl.loads(PAIR).spec, states=states, preempt="follow")
    machine.request_preempt()  # asked before the run: it reaches the first states of every branch
    return machine.run(), log


def test_follow_a_branch_that_serviced_the_request_runs_on_unasked():
    """Mutant: ``BranchControl.requested`` forgets ``serviced`` (a branch is asked again after it serviced
    the request). PAIR/FIRST services it, so PAIR/SECOND runs as usual, not asked to stop."""
    result, log = run_pair(services_first=True)
    assert (result.result, result.outcome) == (FINISHED, "DONE")
    assert sorted(key for kind, key in log if kind == "asked") == ["BOTH/PAIR/FIRST", "BOTH/SOLO"]
    assert ("ran", "BOTH/PAIR/SECOND") in log


def test_follow_a_branch_that_did_not_service_the_request_asks_its_next_state():
    """The other side of the same rule: unserviced, the request reaches the branch's next state."""
    result, log = run_pair(services_first=False)
    assert (result.result, result.outcome) == (FINISHED, "DONE")
    assert sorted(key for kind, key in log if kind == "asked") == ["BOTH/PAIR/FIRST", "BOTH/PAIR/SECOND", "BOTH/SOLO"]


# -- 3. a preempted run services the request of the state it ended in -----------------------------------

FLAT = """
sm_id = "flat"
states = ["A", "B"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "fakes"
state_class_name = "A"
initial_state = true
transitions = { next = "B" }

[state_descriptions.B]
state_module_name = "fakes"
state_class_name = "B"
transitions = { next = "DONE" }
"""


class AsksToStop:
    """A state whose execute asks its own machine to stop (no second thread) and records the SMACH calls."""

    def __init__(self, machine_box):
        self.box, self.calls = machine_box, []

    def execute(self, userdata):
        self.box["machine"].request_preempt()
        return "next"

    def request_preempt(self):
        self.calls.append("request_preempt")

    def service_preempt(self):
        self.calls.append("service_preempt")


def test_a_preempted_run_calls_service_preempt_on_the_state_it_ended_in():
    """Mutant: ``_preempted`` never calls ``service_preempt`` (before this test only the executor's
    68 KB golden file noticed). The run ends PREEMPTED in A, and A's request is serviced once."""
    box: dict = {}
    first, second = AsksToStop(box), AsksToStop(box)
    box["machine"] = machine = Machine(smdl.loads(FLAT).spec, states={"A": first, "B": second})
    result = machine.run()
    assert (result.result, result.trace, result.message) == (PREEMPTED, ["A"], "preempted in state `A`")
    assert "service_preempt" in first.calls and first.calls.count("service_preempt") == 1
    assert second.calls == []


def test_a_run_preempted_before_its_first_state_services_that_state():
    box: dict = {}
    first = AsksToStop(box)
    machine = Machine(smdl.loads(FLAT).spec, states={"A": first, "B": AsksToStop(box)})
    machine.request_preempt()
    result = machine.run()
    assert (result.result, result.trace) == (PREEMPTED, ["A"])
    assert first.calls == ["service_preempt"]


# -- 4. YAML: end columns of findings ------------------------------------------------------------------

YAML_TYPO = """\
sm_id: typo
states: [GO]
outcomes: [DONE]
state_descriptions:
    - state:
        name: GO
        state_module_name: m
        state_class_name: C
        transitions:
            - transition:
                name: done
                state: {target}
"""


@pytest.mark.parametrize(("target", "width"), [("DOEN", 4), ('"DOEN"', 6), ("'DOEN'", 6), ("D_O_E_N_", 8)])
def test_a_yaml_finding_ends_where_its_value_ends(tmp_path, target, width):
    """Mutant: the YAML span's end column is one short (or long). The SM101 of an undefined target spans
    exactly the target's text (quotes included), end exclusive."""
    found = findings(tmp_path, "typo.yaml", YAML_TYPO.format(target=target))
    column = YAML_TYPO.splitlines()[11].index("{") + 1
    assert ("SM101", 12, column, 12, column + width) in found


def test_a_yaml_key_finding_ends_where_its_key_ends(tmp_path):
    text = YAML_TYPO.format(target="DONE").replace("state_class_name: C\n", "state_class_name: C\n        colour: red\n")
    found = findings(tmp_path, "key.yaml", text)
    assert [f for f in found if f[0] == "SM005"] == [("SM005", 9, 9, 9, 15)]


# -- 5. YAML: a `#` inside a string is no comment -------------------------------------------------------


@pytest.mark.parametrize("target", ['"DOEN # smdl: ignore"', "'DOEN # smdl: ignore'",
                                    '"DOEN  # smdl: ignore[SM101]"'])
def test_an_ignore_comment_inside_a_yaml_string_suppresses_nothing(tmp_path, target):
    """Mutant: the suppression reader takes every `` #`` as a comment start, also inside a quoted string.
    The string is the transition's target; its SM101 must stay."""
    found = findings(tmp_path, "quoted.yaml", YAML_TYPO.format(target=target))
    assert [f[0] for f in found if f[0] == "SM101"] == ["SM101"]


def test_an_ignore_comment_after_a_yaml_string_still_works(tmp_path):
    found = findings(tmp_path, "comment.yaml", YAML_TYPO.format(target='"DOEN # not it"  # smdl: ignore[SM101]'))
    assert "SM101" not in [f[0] for f in found]


# -- 6. convert writes -inf (and every other float) so that TOML reads the same value back ----------------

VALUES = st.recursive(
    st.one_of(
        st.floats(allow_nan=False),  # infinities of both signs included
        st.sampled_from([float("inf"), float("-inf"), -0.0, 1e300, -1e-300]),
        st.integers(min_value=-(2**63), max_value=2**63 - 1),
        st.booleans(),
        st.text(max_size=8),
    ),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(min_size=1, max_size=5), inner, max_size=3),
    max_leaves=8,
)

CONVERTED = """\
sm_id: values
states: [GO]
outcomes: [DONE]
state_descriptions:
    - state:
        name: GO
        state_module_name: m
        state_class_name: C
        transitions:
            - transition:
                name: done
                state: DONE
        arguments:
            - argument:
                name: value
                value: {value}
"""


def same(a, b) -> bool:
    """Equal, with the sign of zero and of infinity counted (``-0.0 == 0.0`` in Python)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b and math.copysign(1, a) == math.copysign(1, b)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("value", [float("-inf"), float("inf"), [float("-inf"), 1.5], {"low": float("-inf")}])
def test_convert_keeps_negative_infinity(tmp_path, value):
    """Mutant: ``toml_value`` writes every infinity as ``inf``. A `-.inf` argument must come back negative."""
    path = tmp_path / "values.yaml"
    path.write_text(CONVERTED.format(value=yaml.safe_dump(value, sort_keys=False, default_flow_style=True).strip()), encoding="utf-8")
    text, _ = convert_file(str(path))
    assert same(tomli.loads(text)["state_descriptions"]["GO"]["arguments"]["value"], value)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(VALUES)
def test_convert_round_trips_argument_values(tmp_path, value):
    """Any value YAML can hold and TOML can write comes back from the TOML text equal, signs included."""
    path = tmp_path / "values.yaml"
    path.write_text(CONVERTED.format(value=yaml.safe_dump(value, sort_keys=False, default_flow_style=True, width=10**6).strip()),
                    encoding="utf-8")
    assert same(yaml.safe_load(path.read_text(encoding="utf-8"))["state_descriptions"][0]["state"]["arguments"][0]
                ["argument"]["value"], value)
    text, _ = convert_file(str(path))
    assert same(tomli.loads(text)["state_descriptions"]["GO"]["arguments"]["value"], value)


# -- 7. SM127: an entry is shadowed when an earlier one asks for no more ---------------------------------

CONCURRENCE = """
sm_id = "m"
states = ["BOTH"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.BOTH]
initial_state = true
transitions = {{ {first} = "DONE", {second} = "DONE", failed = "FAILED" }}

[state_descriptions.BOTH.concurrence]
default_outcome = "failed"

[state_descriptions.BOTH.concurrence.branches.A]
state_module_name = "m"
state_class_name = "C"

[state_descriptions.BOTH.concurrence.branches.B]
state_module_name = "m"
state_class_name = "C"

[state_descriptions.BOTH.concurrence.outcome_map]
{first} = {{ {first_entry} }}
{second} = {{ {second_entry} }}
"""

WIDE, NARROW = 'A = ["x", "y"]', 'A = "x", B = "z"'


@pytest.mark.parametrize(("first", "second", "shadowed"), [
    (("wide", WIDE), ("narrow", NARROW), True),  # A=x, B=z always satisfies `wide` first
    (("narrow", NARROW), ("wide", WIDE), False),  # A=y satisfies `wide` only
    (("one", 'A = "x"'), ("more", WIDE), False),  # A=y: `more` decides
    (("more", WIDE), ("one", 'A = "x"'), True),
])
def test_sm127_shadowing_is_the_subset_test(tmp_path, first, second, shadowed):
    """Mutant: ``_implies`` tests the subset the other way round (``earlier's outcomes <= this entry's``)."""
    text = CONCURRENCE.format(first=first[0], first_entry=first[1], second=second[0], second_entry=second[1])
    found = [f for f in findings(tmp_path, "c.toml", text) if f[0] == "SM127"]
    assert found == ([("SM127", 23, 1, 23, 1 + len(second[0]))] if shadowed else [])


# -- 8. SM112 waits for a sound `success_outcomes` ------------------------------------------------------

SUCCESS = """
sm_id = "m"
states = ["A"]
outcomes = ["DONE", "FAILED"]
success_outcomes = {success}

[state_descriptions.A]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = {{ ok = "DONE", bad = "FAILED" }}
"""


@pytest.mark.parametrize(("success", "expected"), [
    ('["", "DONE"]', [("SM004", 5, 21, 5, 23)]),  # the empty name is a schema error, not an unknown outcome
    ('["DONE", ""]', [("SM004", 5, 29, 5, 31)]),
    ('["DONE", "SUCCEEDED"]', [("SM112", 5, 29, 5, 40)]),  # a sound array: SM112 itself
])
def test_sm112_does_not_repeat_a_schema_error_of_success_outcomes(tmp_path, success, expected):
    """Mutant: SM112 runs without its gate (``needs=(NAMES, SUCCESS)`` without SUCCESS), so an entry the
    schema already refused is also reported as an undeclared outcome."""
    assert findings(tmp_path, "s.toml", SUCCESS.format(success=success)) == expected
