"""The runtime library: loading, state construction, semantics, preemption and faults."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from runtime_support.specs import Scripted, single_state, spec_text

import smdl
from smdl.runtime import Machine, Userdata

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "examples" / "demo"
FAULTS = "runtime_support.faults"


def two_states(first="Returns", first_args=None, second="Returns", second_args=None, **extra):
    return spec_text(
        "two",
        [
            ("A", FAULTS, first, {"done": "B", "again": "A"}, first_args or {}),
            ("B", FAULTS, second, {"done": "DONE", "failed": "FAILED"}, second_args or {}),
        ],
        ["DONE", "FAILED"],
        **extra,
    )


def run_text(text, **kwargs):
    events = []
    result = smdl.loads(text, filename="t.toml").run(on_event=events.append, **kwargs)
    return result, events


def kinds(events):
    return [e["event"] for e in events]


# -- loading --------------------------------------------------------------------------------------


def test_load_demo_and_run_it(monkeypatch):
    monkeypatch.syspath_prepend(str(DEMO))
    machine = smdl.load(DEMO / "pick_and_place.toml")
    result = machine.run(userdata={"log": []})
    assert (result.outcome, result.result) == ("DONE", "FINISHED")
    assert result.trace == ["GO_TO_TABLE", "SCAN_TABLE", "SCAN_TABLE", "PICK", "PICK", "PICK", "PLACE"]
    assert result.userdata["placed"] == "table/cup"
    assert result.duration_s > 0


def test_spec_with_errors_raises_spec_error_with_diagnostics():
    text = two_states().replace('"done" = "DONE"', '"done" = "DOEN"')
    with pytest.raises(smdl.SpecError) as caught:
        smdl.loads(text, filename="bad.toml")
    codes = [d.code for d in caught.value.diagnostics]
    assert "SM101" in codes
    assert "bad.toml:" in str(caught.value) and "SM101" in str(caught.value)


def test_missing_file_is_a_spec_error(tmp_path):
    with pytest.raises(smdl.SpecError) as caught:
        smdl.load(tmp_path / "nope.toml")
    assert caught.value.diagnostics


# -- construction -----------------------------------------------------------------------------------


@pytest.fixture
def constructed(monkeypatch):
    """The keyword arguments every ``faults.Returns`` got, in order of construction."""
    from runtime_support import faults

    seen = []
    original = faults.Returns.__init__

    def spying(self, outcome="done", **kwargs):
        seen.append(dict(kwargs, outcome=outcome))
        original(self, outcome, **kwargs)

    monkeypatch.setattr(faults.Returns, "__init__", spying)
    return seen


def test_state_argument_wins_over_global_and_sm_id_state_name_are_passed(constructed):
    text = spec_text(
        "args",
        [("ONLY", FAULTS, "Returns", {"done": "DONE"}, {"speed": 2, "outcome": "done"})],
        ["DONE"],
        arguments={"speed": 1, "colour": "red"},
    )
    assert smdl.loads(text).run().result == "FINISHED"
    assert constructed == [{"speed": 2, "colour": "red", "sm_id": "args", "state_name": "ONLY", "outcome": "done"}]


def test_overridden_arguments_win(constructed):
    spec = smdl.loads(two_states(first_args={"speed": 1})).spec
    Machine(spec, arguments={"A": {"speed": 9}}).run()
    assert [c.get("speed") for c in constructed] == [9, None]


def test_constructor_without_keywords_gets_no_sm_id():
    result, _ = run_text(single_state("NoKeywords"))
    assert result.result == "FINISHED"


def test_state_constructed_on_first_entry_and_reused_on_reentry(constructed):
    text = spec_text(
        "loop",
        [
            ("A", FAULTS, "Returns", {"done": "B"}, {}),
            ("B", FAULTS, "Returns", {"done": "DONE", "again": "A"}, {"outcome": "done"}),
        ],
        ["DONE"],
    )
    spec = smdl.loads(text).spec
    script = Scripted(["again", "again", "done"], None)
    result = Machine(spec, states={"B": script}).run()
    assert result.trace == ["A", "B", "A", "B", "A", "B"]
    assert script.calls == 3
    assert [c["state_name"] for c in constructed] == ["A"]
    assert result.userdata["seen"] == ["A", "A", "A"]


def test_every_missing_module_and_class_is_reported_before_any_state_runs():
    text = spec_text(
        "missing",
        [
            ("A", FAULTS, "Returns", {"done": "B"}, {}),
            ("B", "no_such_module_xyz", "Thing", {"done": "C"}, {}),
            ("C", FAULTS, "NoSuchClass", {"done": "D"}, {}),
            ("D", "runtime_support.broken_module", "Thing", {"done": "DONE"}, {}),
        ],
        ["DONE"],
    )
    result, events = run_text(text)
    assert result.result == "ERROR" and result.trace == []
    message = result.message
    assert "state `B`: cannot import module `no_such_module_xyz`" in message
    assert "state `C`: module `runtime_support.faults` has no class `NoSuchClass`" in message
    assert "state `D`: cannot import module `runtime_support.broken_module`" in message
    assert "simulated missing dependency" in message
    assert kinds(events) == ["started", "error", "finished"]
    assert events[1]["state"] is None and events[2]["result"] == "ERROR"


def test_arguments_a_constructor_cannot_take_are_reported_before_running():
    result, events = run_text(single_state("NoKeywords", arguments={"speed": 3}))
    assert result.result == "ERROR"
    assert "state `ONLY`: `runtime_support.faults.NoKeywords` cannot take the spec's arguments" in result.message
    assert "speed" in result.message
    assert kinds(events) == ["started", "error", "finished"]


def test_constructor_that_raises():
    result, events = run_text(single_state("ConstructorRaises"))
    assert result.result == "ERROR" and result.outcome is None
    assert result.message == (
        "state `ONLY`: constructing `runtime_support.faults.ConstructorRaises` raised ValueError: no robot connected"
    )
    assert kinds(events) == ["started", "error", "finished"]
    assert "no robot connected" in events[1]["traceback"] and events[1]["state"] == "ONLY"


# -- semantics --------------------------------------------------------------------------------------


def test_outcome_picks_transition_and_machine_outcome_ends_run():
    spec = smdl.loads(two_states()).spec
    states = {"A": Scripted(["again", "done"], None), "B": Scripted(["failed"], None)}
    events = []
    result = Machine(spec, states=states).run(on_event=events.append)
    assert (result.outcome, result.result, result.message) == ("FAILED", "FAILED", None)
    assert result.trace == ["A", "A", "B"]
    exits = [(e["state"], e["outcome"], e["target"]) for e in events if e["event"] == "transition"]
    assert exits == [("A", "again", "A"), ("A", "done", "B"), ("B", "failed", "FAILED")]
    assert events[-1]["outcome"] == "FAILED" and events[-1]["result"] == "FAILED"


@pytest.mark.parametrize(
    ("success", "spec_success", "expected"),
    [
        (None, None, "FAILED"),  # DONE is declared: only DONE counts
        (["FAILED"], None, "FINISHED"),  # --success wins
        (None, ["FAILED"], "FINISHED"),  # success_outcomes in the spec
        (["DONE"], ["FAILED"], "FAILED"),
    ],
)
def test_success_outcomes(success, spec_success, expected):
    text = two_states(second_args={"outcome": "failed"}, success=spec_success)
    result, _ = run_text(text, success=success)
    assert result.outcome == "FAILED" and result.result == expected


def test_every_outcome_is_success_without_done():
    text = spec_text("x", [("ONLY", FAULTS, "Returns", {"done": "END"}, {})], ["END", "OTHER"])
    result, _ = run_text(text)
    assert result.result == "FINISHED"


def test_undeclared_success_outcome_is_rejected():
    with pytest.raises(ValueError, match="success outcome `NOPE` is not declared"):
        smdl.loads(two_states()).run(success=["NOPE"])


def test_userdata_is_one_blackboard_with_attribute_and_item_access():
    board = Userdata({"count": 1})

    class Writer:
        def execute(self, userdata):
            userdata.count += 1
            userdata["note"] = "hi"
            return "done"

    class Reader:
        def execute(self, userdata):
            assert userdata["count"] == 2 and userdata.note == "hi"
            return "done"

    spec = smdl.loads(two_states()).spec
    result = Machine(spec, states={"A": Writer(), "B": Reader()}).run(userdata=board)
    assert result.result == "FINISHED"
    assert result.userdata is board and board.as_dict() == {"count": 2, "note": "hi"}
    assert "count" in board and len(board) == 2 and sorted(board) == ["count", "note"]
    with pytest.raises(AttributeError):
        board.missing  # noqa: B018
    with pytest.raises(KeyError):
        board["missing"]


def test_userdata_mapping_from_caller_is_copied():
    seed = {"n": 1}
    result, _ = run_text(two_states(), userdata=seed)
    assert seed == {"n": 1}
    assert result.userdata["n"] == 1 and result.userdata["seen"] == ["A", "B"]


def test_state_base_class():
    state = smdl.State(outcomes=["done", "failed"], sm_id="m", state_name="S")
    assert state.outcomes == ("done", "failed") and state.sm_id == "m" and state.state_name == "S"
    assert not state.preempt_requested()
    state.request_preempt()
    assert state.preempt_requested()
    state.service_preempt()
    assert not state.preempt_requested()
    with pytest.raises(NotImplementedError):
        state.execute(Userdata())


# -- faults -----------------------------------------------------------------------------------------


def test_state_that_raises():
    result, events = run_text(single_state("Raises"))
    assert result.result == "ERROR" and result.outcome is None and result.trace == ["ONLY"]
    assert result.message == "state `ONLY` raised RuntimeError: gripper jammed"
    assert kinds(events) == ["started", "error", "finished"]
    assert "gripper jammed" in events[1]["traceback"] and events[2]["message"] == result.message


def test_unknown_outcome_names_state_value_and_allowed():
    result, events = run_text(single_state("UnknownOutcome", transitions={"done": "DONE", "failed": "DONE"}))
    assert result.result == "ERROR"
    assert result.message == (
        "state `ONLY` returned `no_such_outcome`, which has no transition; it may return `done`, `failed`"
    )
    assert kinds(events) == ["started", "transition", "error", "finished"]
    assert events[1]["outcome"] == "no_such_outcome" and events[1]["target"] is None


@pytest.mark.parametrize(("class_name", "shown"), [("NonString", "42 (int)"), ("ReturnsNone", "None (NoneType)")])
def test_non_string_outcome(class_name, shown):
    result, events = run_text(single_state(class_name))
    assert result.result == "ERROR" and result.outcome is None
    assert result.message == f"state `ONLY` returned {shown} instead of an outcome name; it may return `done`"
    assert events[1]["event"] == "transition" and events[1]["outcome"] is None


def test_unserialisable_userdata_still_gives_events():
    from smdl.runtime import event_json

    result, events = run_text(single_state("StoresUnserialisable"))
    assert result.result == "FINISHED"
    lines = [event_json(e) for e in events]
    assert len(lines) == 3 and "<unlocked _thread.lock object" in lines[-1]


# -- preemption -------------------------------------------------------------------------------------


def _run_in_thread(machine, **kwargs):
    out = {}
    thread = threading.Thread(target=lambda: out.setdefault("result", machine.run(**kwargs)))
    thread.start()
    return thread, out


def test_preempting_a_state_that_waits_for_it():
    from runtime_support.faults import SleepsUntilPreempted

    sleeper = SleepsUntilPreempted()
    machine = Machine(smdl.loads(two_states()).spec, states={"A": sleeper})
    events = []
    thread, out = _run_in_thread(machine, on_event=events.append)
    assert sleeper.started.wait(5)
    began = time.monotonic()
    machine.request_preempt()
    thread.join(5)
    assert not thread.is_alive() and time.monotonic() - began < 2
    result = out["result"]
    assert result.result == "PREEMPTED" and result.outcome is None and result.trace == ["A"]
    assert result.userdata["was_preempted"] is True
    assert result.message == "preempted in state `A`"
    assert kinds(events) == ["started", "transition", "finished"]
    assert events[1]["target"] is None and events[2]["result"] == "PREEMPTED"


def test_preempting_a_state_that_ignores_it_ends_when_it_returns():
    machine = smdl.loads(two_states(first="IgnoresPreemption", first_args={"duration_s": 0.3}))
    thread, out = _run_in_thread(machine)
    time.sleep(0.1)
    machine.request_preempt()
    thread.join(5)
    assert out["result"].result == "PREEMPTED" and out["result"].trace == ["A"]


def test_request_between_runs_applies_to_the_next_run_only():
    machine = smdl.loads(two_states())
    machine.request_preempt()
    first = machine.run()
    assert first.result == "PREEMPTED" and first.trace == ["A"]
    assert machine.run().result == "FINISHED"


def test_keyboard_interrupt_writes_final_event_then_propagates():
    class Interrupted:
        def execute(self, userdata):
            raise KeyboardInterrupt

    events = []
    machine = Machine(smdl.loads(two_states()).spec, states={"A": Interrupted()})
    with pytest.raises(KeyboardInterrupt):
        machine.run(on_event=events.append)
    assert events[-1]["event"] == "finished" and events[-1]["result"] == "PREEMPTED"
    assert events[-1]["message"] == "interrupted in state `A`"


def test_machine_check_lists_problems_without_running():
    machine = smdl.loads(single_state("Nope"))
    assert machine.check() == ["state `ONLY`: module `runtime_support.faults` has no class `Nope`"]
    assert smdl.loads(single_state("Returns")).check() == []


def test_result_repr_shows_result_outcome_and_message_first():
    result, _ = run_text(single_state("Raises"))
    assert repr(result) == (
        "Result(result='ERROR', outcome=None, message='state `ONLY` raised RuntimeError: gripper jammed', states=1)"
    )
    done, _ = run_text(single_state("Returns"))
    assert repr(done) == "Result(result='FINISHED', outcome='DONE', message=None, states=1)"


def test_the_loop_runs_any_object_with_execute_so_a_machine_can_be_a_state():
    """The core's shape for nested machines: a state whose ``execute`` runs another table's
    loop in the same :class:`Run` (one blackboard, one event sequence, one preemption)."""
    from smdl.runtime.loop import Run, run_steps
    from smdl.runtime.table import Preemption, Table

    inner = Table("inner", "X", ["ok"], {"X": {"go": "Y"}, "Y": {"go": "ok"}}, {}, ["ok"])
    outer = Table("outer", "A", ["DONE"], {"A": {"ok": "B"}, "B": {"done": "DONE"}}, {}, ["DONE"])
    events = []
    run = Run(Userdata(), events.append, Preemption())

    class Nested:
        def execute(self, userdata):
            outcome, failure, _, _ = run_steps(inner, run, {"X": Scripted([], "go"), "Y": Scripted([], "go")},
                                               lambda name: None, [])
            return failure or outcome

    trace = []
    ending = run_steps(outer, run, {"A": Nested(), "B": Scripted([], "done")}, lambda name: None, trace)
    assert ending == ("DONE", None, None, "B") and trace == ["A", "B"]
    steps = [(e["seq"], e["state"], e["outcome"], e["target"]) for e in events]
    assert steps == [(0, "X", "go", "Y"), (1, "Y", "go", "ok"), (2, "A", "ok", "B"), (3, "B", "done", "DONE")]
    assert run.board["calls"] == 3  # one blackboard for both levels
