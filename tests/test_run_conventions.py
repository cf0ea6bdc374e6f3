"""The pieces that let existing classes run unchanged, one by one: constructor filling by
name, the default experiment server and its JSON, the keyed userdata view, declared outcomes."""

from __future__ import annotations

import json

import pytest
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import smdl
from smdl.runtime.declared import class_outcomes, instance_outcomes, outcome_problems
from smdl.runtime.experiment import ExperimentServer, message_json
from smdl.runtime.keyed import KeyedView, UndeclaredKeyError, declared_keys
from smdl.runtime.loading import construction_problem, constructor_call, run_context
from smdl.runtime.table import Userdata

SERVER = object()
CONTEXT = run_context("sm", "DOCK", SERVER)


class Ropod:
    def __init__(self, name, experiment_server, **kwargs):
        pass


class Mas:
    def __init__(self, save_sm_state=True, **kwargs):
        pass


class Plain:
    def __init__(self, speed=1.0):
        pass


class Positional:
    def __init__(self, name, /, robot, *, experiment_server=None):
        pass


class Needs:
    def __init__(self, robot, arm):
        pass


@pytest.mark.parametrize(("cls", "arguments", "context", "expected"), [
    (Ropod, {"timeout_s": 3}, CONTEXT,
     ([], {"timeout_s": 3, "name": "DOCK", "experiment_server": SERVER, "sm_id": "sm", "state_name": "DOCK"})),
    (Mas, {"number_of_retries": 3}, CONTEXT,
     ([], {"number_of_retries": 3, "save_sm_state": False, "sm_id": "sm", "state_name": "DOCK"})),
    (Plain, {"speed": 2.0}, CONTEXT, ([], {"speed": 2.0})),  # nothing it does not name
    (Plain, {}, run_context("sm", "A", SERVER, {"speed": 3.0}), ([], {"speed": 3.0})),
    (Ropod, {"name": "spec wins"}, CONTEXT,
     ([], {"name": "spec wins", "experiment_server": SERVER, "sm_id": "sm", "state_name": "DOCK"})),
    (Mas, {}, run_context("sm", "A", SERVER, {"save_sm_state": True}),
     ([], {"save_sm_state": True, "sm_id": "sm", "state_name": "A"})),
    (Positional, {"robot": "r"}, CONTEXT, (["DOCK"], {"robot": "r", "experiment_server": SERVER})),
])
def test_constructor_call(cls, arguments, context, expected):
    assert constructor_call(cls, arguments, context) == expected
    assert construction_problem(cls, arguments, context) is None


def test_missing_parameters_are_named():
    assert construction_problem(Needs, {"arm": 1}, CONTEXT) == (
        "needs `robot`, which neither the spec's arguments nor the run context supply")
    assert "`robot`, `arm`" in construction_problem(Needs, {}, CONTEXT)
    assert "unexpected keyword argument 'colour'" in construction_problem(Plain, {"colour": 1}, CONTEXT)
    assert construction_problem(dict, {"a": 1}, CONTEXT) is None  # no signature: not judged


def test_experiment_server_interface():
    asked = []
    flag = {"on": False}
    server = ExperimentServer(lambda: flag["on"], asked.append)
    assert not server.is_preempt_requested() and server.is_active()
    flag["on"] = True
    assert server.is_preempt_requested()
    server.publish_feedback("progress")
    assert asked == ["progress"]
    server.set_aborted(text="gave up")
    assert (server.status, server.text, server.is_active()) == ("ABORTED", "gave up", False)
    assert not ExperimentServer().is_preempt_requested()
    ExperimentServer().publish_feedback(object())  # no listener: nothing happens


class Slotted:
    __slots__ = ("command_name", "state", "_hidden")

    def __init__(self):
        self.command_name, self.state, self._hidden = "DOCK", "ONGOING", "no"


class Stamp:
    __slots__ = ("nsecs", "secs")

    def __init__(self):
        self.secs, self.nsecs = 5, 10


class Feedback(Slotted):
    __slots__ = ("stamp",)

    def __init__(self):
        super().__init__()
        self.stamp = Stamp()


class Loop:
    def __init__(self):
        self.me = self


class BadRepr:
    def __repr__(self):
        raise RuntimeError("no")


class BadAttribute:
    __slots__ = ("fine", "broken")

    def __init__(self):
        self.fine = 1

    # `broken` is never set: reading it raises AttributeError


def test_message_json_follows_slots_through_the_class_hierarchy():
    assert message_json(Feedback()) == {"command_name": "DOCK", "state": "ONGOING", "stamp": {"secs": 5, "nsecs": 10}}


@pytest.mark.parametrize(("value", "expected"), [
    (None, None), (True, True), (3, 3), ("x", "x"), (1.5, 1.5), (float("inf"), "inf"),
    (b"BRSU", "BRSU"), (b"\xff", "\\xff"), ((1, 2), [1, 2]), ({"a": (1,)}, {"a": [1]}),
    ({1: "one"}, {"1": "one"}), ({3, 1}, [1, 3]),
    (Loop(), {"me": "<cycle: Loop>"}), (BadAttribute(), {"fine": 1}),
])
def test_message_json_values(value, expected):
    assert message_json(value) == expected


def test_message_json_never_fails():
    assert message_json(BadRepr()) == "<BadRepr>"
    assert message_json(object()).startswith("<object object")
    deep: list = []
    cursor = deep
    for _ in range(100):
        cursor.append([])
        cursor = cursor[0]
    text = json.dumps(message_json(deep))
    assert text.count("[") <= 9 and "<list>" in text


@settings(deadline=None, suppress_health_check=list(HealthCheck), max_examples=examples(60))
@given(st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text() | st.binary(),
    lambda children: st.lists(children) | st.dictionaries(st.text() | st.integers(), children)
    | st.tuples(children, children) | st.frozensets(st.integers()),
    max_leaves=30,
))
def test_message_json_is_always_strict_json(value):
    json.dumps(message_json(value), allow_nan=False)


class Smach:
    def __init__(self, inputs=(), outputs=(), outcomes=("done",)):
        self.i, self.o, self.oc = inputs, outputs, outcomes

    def get_registered_input_keys(self):
        return tuple(self.i)

    def get_registered_output_keys(self):
        return tuple(self.o)

    def get_registered_outcomes(self):
        return tuple(self.oc)


def test_keyed_view_reads_only_declared_inputs():
    board = Userdata(areas=[1], area_floor=0, secret=1)
    view = KeyedView(board, "GO_TO", *declared_keys(Smach(inputs=["areas", "area_floor", "absent"])))
    assert sorted(view.keys()) == ["area_floor", "areas"]
    assert "areas" in view and "secret" not in view and "absent" not in view
    assert view.areas == [1] and view["area_floor"] == 0 and view.get("absent", 7) == 7
    with pytest.raises(UndeclaredKeyError, match="state `GO_TO` read userdata key `secret`"):
        _ = view.secret
    with pytest.raises(UndeclaredKeyError, match="`secret`"):
        view["secret"]
    with pytest.raises(UndeclaredKeyError):
        view.get("secret")
    with pytest.raises(AttributeError):
        _ = view.absent  # declared but missing: as on the plain blackboard


def test_keyed_view_drops_undeclared_writes_and_says_so():
    board = Userdata()
    dropped = []
    view = KeyedView(board, "PLAN", *declared_keys(Smach(outputs=["areas"])), on_dropped=lambda s, k: dropped.append((s, k)))
    view.areas = [1]
    view["other"] = 2
    view.more = 3
    assert board.as_dict() == {"areas": [1]}
    assert dropped == [("PLAN", "other"), ("PLAN", "more")]
    assert view.keys() == []  # written, but not declared as input


def test_declared_keys_only_for_objects_that_declare():
    assert declared_keys(object()) is None
    assert declared_keys(Smach(inputs=["a"])) == (frozenset({"a"}), frozenset())


class ClassDeclared(smdl.State):
    outcomes = ("done", "failed")


class EmptyDeclared(smdl.State):
    pass


class ListNamedOutcomes:
    """Not a declaration: a scripted fake's list of what to return."""

    outcomes = ["done", "done"]


def test_declared_outcomes():
    assert class_outcomes(ClassDeclared) == ("done", "failed")
    assert class_outcomes(EmptyDeclared) is None  # smdl.State's default: nothing declared
    assert class_outcomes(Smach) is None  # per instance
    assert class_outcomes(ListNamedOutcomes) is None
    assert instance_outcomes(Smach(outcomes={"b", "a"})) == ("a", "b")
    assert instance_outcomes(ClassDeclared()) == ("done", "failed")
    assert instance_outcomes(ClassDeclared(outcomes=["x"])) == ("x",)
    assert instance_outcomes(ListNamedOutcomes()) is None
    assert instance_outcomes(object()) is None


def test_outcome_problems_name_both_directions():
    problems = outcome_problems("A", "m.C", ("done", "failed"), {"done": "B", "oops": "C"})
    assert problems == [
        "state `A`: transition for outcome `oops`, which `m.C` never declares (it declares `done`, `failed`)",
        "state `A`: `m.C` declares outcome `failed`, but the state has no transition for it",
    ]
    assert outcome_problems("A", "m.C", ("done",), {"done": "B"}) == []


def test_source_checks_know_the_same_run_context_names():
    from smdl.runtime.loading import CONTEXT_NAMES
    from smdl.source.check import CONTEXT

    assert frozenset(CONTEXT_NAMES) == CONTEXT == frozenset(run_context("sm", "S"))
