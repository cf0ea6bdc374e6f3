"""``smdl run --store --resume`` of composed machines (issue 14, design section 6): a run killed
inside a nested machine resumes at the leaf, one killed inside a concurrence re-enters it whole."""

from __future__ import annotations

import json

import pytest
from store_support import CONCURRENT_GATE, NESTED_GATE
from test_run_store import kill_in_gate, run, steps

from smdl.store import open_store


def write(tmp_path, text, name="machine.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def entered(events):
    """The path of each state a transition leaves, in order."""
    return ["/".join(event.get("path") or [event["state"]]) for event in events if event["event"] == "transition"]


def whole_run(spec, tmp_path):
    reference = tmp_path / "whole.db"
    done = run(spec, reference)
    assert done.returncode == 0, done.stderr
    with open_store(str(reference)) as store:
        return steps(reference, store.runs()[0].run_id)


def test_a_run_killed_inside_a_nested_machine_resumes_at_the_leaf(tmp_path):
    spec, db = write(tmp_path, NESTED_GATE), tmp_path / "runs.db"
    whole = whole_run(spec, tmp_path)
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl", gate="OUTER/GATE", where=("OUTER", "GATE"),
                 said=b"in 6\n")
    with open_store(str(db)) as store:
        (first,) = store.runs()
        point = store.checkpoint(first.run_id)
    assert point.paths == [["OUTER", "GATE"]] and point.userdata == {"n": 6, "seen": [1, 2, 3, 4, 5, 6]}
    resumed = run(spec, db, "--resume", "last")
    assert resumed.returncode == 0, resumed.stderr
    with open_store(str(db)) as store:
        second = store.runs()[0]
    assert second.resumed_from == first.run_id and (second.result, second.outcome) == ("FINISHED", "DONE")
    before, after = entered(steps(db, first.run_id)), entered(steps(db, second.run_id))
    assert before == ["A", "A", "A", "OUTER/B", "OUTER/B", "OUTER/B"]
    assert after == ["OUTER/GATE", "OUTER/C", "OUTER", "LAST"]  # neither A nor B runs again
    assert before + after == entered(whole)
    assert steps(db, second.run_id)[-1]["userdata"] == whole[-1]["userdata"]
    started = steps(db, second.run_id)[0]
    assert started["event"] == "started" and started["initial"] == "OUTER"


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_the_first_checkpoint_of_a_resumed_run_is_its_whole_path(tmp_path):
    """A resumed run killed again before its first step resumes at the same leaf, not at the top."""
    spec, db = write(tmp_path, NESTED_GATE), tmp_path / "runs.db"
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl", gate="OUTER/GATE", where=("OUTER", "GATE"),
                 said=b"in 6\n")
    (tmp_path / "signal").unlink()
    (tmp_path / "wait").unlink()
    # the resumed run stops in GATE again; its first checkpoint (written at `started`) is the leaf's path
    kill_in_gate(spec, db, tmp_path, tmp_path / "second.jsonl", gate="OUTER/GATE", where=("OUTER", "GATE"),
                 said=b"in 6\n", more=("--resume", "last"))
    with open_store(str(db)) as store:
        second = store.runs()[0]
        assert second.resumed_from is not None
        point = store.checkpoint(second.run_id)
    assert point.paths == [["OUTER", "GATE"]] and point.seq == 0
    assert point.userdata == {"n": 6, "seen": [1, 2, 3, 4, 5, 6]}


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_a_run_killed_inside_a_concurrence_enters_it_again_whole(tmp_path):
    spec, db = write(tmp_path, CONCURRENT_GATE), tmp_path / "runs.db"
    whole = whole_run(spec, tmp_path)
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl", gate="BOTH/GATE", where=("BOTH",))
    with open_store(str(db)) as store:
        (first,) = store.runs()
        point = store.checkpoint(first.run_id)
    # the concurrence's checkpoint: the userdata it was entered with, not a branch's progress
    assert point.paths == [["BOTH"]] and point.userdata == {"n": 3, "seen": [1, 2, 3]}
    resumed = run(spec, db, "--resume", "last")
    assert resumed.returncode == 0, resumed.stderr
    with open_store(str(db)) as store:
        second = store.runs()[0]
    assert second.resumed_from == first.run_id and (second.result, second.outcome) == ("FINISHED", "DONE")
    before, after = entered(steps(db, first.run_id)), entered(steps(db, second.run_id))
    top = [name for name in before + after if "/" not in name]
    assert top == [name for name in entered(whole) if "/" not in name] == ["A", "A", "A", "BOTH", "LAST"]
    # every branch starts afresh: both run again in the resumed run
    assert sorted(name for name in after if "/" in name) == ["BOTH/GATE", "BOTH/TICK"]
    assert "BOTH/GATE" not in before
    assert steps(db, second.run_id)[-1]["userdata"] == whole[-1]["userdata"] == {
        "n": 4, "seen": [1, 2, 3, 4], "ticks": 1}


def killed_in_nested_gate(tmp_path):
    spec, db = write(tmp_path, NESTED_GATE), tmp_path / "runs.db"
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl", gate="OUTER/GATE", where=("OUTER", "GATE"),
                 said=b"in 6\n")
    return spec, db


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_resume_refuses_a_composed_spec_whose_leaf_is_gone_even_forced(tmp_path):
    spec, db = killed_in_nested_gate(tmp_path)
    spec.write_text(NESTED_GATE.replace("GATE", "GONE"))
    refused = run(spec, db, "--resume", "last")
    assert refused.returncode == 2 and "the spec has changed since run" in refused.stderr
    forced = run(spec, db, "--resume", "last", "--force")
    assert forced.returncode == 2 and "Traceback" not in forced.stderr
    assert "stopped in state `OUTER/GATE`, but the spec no longer has state `OUTER/GATE`" in forced.stderr


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_resume_refuses_a_path_through_a_state_that_is_no_machine_now(tmp_path):
    spec, db = killed_in_nested_gate(tmp_path)
    flat = NESTED_GATE.split("[state_descriptions.OUTER]")[0] + (
        '[state_descriptions.OUTER]\nstate_module_name = "store_support.states"\nstate_class_name = "Count"\n'
        'arguments = { every = 1 }\ntransitions = { next = "LAST" }\n\n[state_descriptions.LAST]' +
        NESTED_GATE.split("[state_descriptions.LAST]")[1])
    spec.write_text(flat)
    forced = run(spec, db, "--resume", "last", "--force")
    assert forced.returncode == 2 and "state `OUTER` is not a nested machine now" in forced.stderr, forced.stderr


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_a_forced_resume_of_a_changed_composed_spec_warns_and_runs(tmp_path):
    spec, db = killed_in_nested_gate(tmp_path)
    spec.write_text(NESTED_GATE.replace("arguments = { every = 1 }\ntransitions = { next = \"FINISHED\" }",
                                        "arguments = { every = 2 }\ntransitions = { again = \"C\", next = \"FINISHED\" }"))
    refused = run(spec, db, "--resume", "last")
    assert refused.returncode == 2 and "the spec has changed since run" in refused.stderr
    forced = run(spec, db, "--resume", "last", "--force")
    assert forced.returncode == 0 and "resuming anyway" in forced.stderr, forced.stderr
    with open_store(str(db)) as store:
        second = store.runs()[0]
    assert entered(steps(db, second.run_id)) == ["OUTER/GATE", "OUTER/C", "OUTER/C", "OUTER", "LAST"]  # C: 7 odd, 8 next


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_a_success_of_a_composed_run_is_not_resumed(tmp_path):
    spec, db = write(tmp_path, NESTED_GATE), tmp_path / "runs.db"
    assert run(spec, db).returncode == 0
    with open_store(str(db)) as store:
        done = store.runs()[0].run_id
    again = run(spec, db, "--resume", done)
    assert again.returncode == 2 and "finished with the success outcome `DONE`" in again.stderr


@pytest.mark.slow  # kill -9 and resume: real processes (the smoke test is the nested one)
def test_a_partial_checkpoint_inside_a_nested_machine_is_refused_unless_forced(tmp_path):
    spec, db = write(tmp_path, NESTED_GATE), tmp_path / "runs.db"
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl", gate="OUTER/GATE", where=("OUTER", "GATE"),
                 said=b"in 6\n")
    with open_store(str(db)) as store:
        store.db.execute("UPDATE checkpoints SET unsaved = ?", (json.dumps(["handle"]),))
    refused = run(spec, db, "--resume", "last")
    assert refused.returncode == 2 and "checkpoint is partial: userdata `handle`" in refused.stderr
    forced = run(spec, db, "--resume", "last", "--force")
    assert forced.returncode == 0, forced.stderr


def test_places_lead_transitions_to_leaves_and_stop_at_concurrences_and_nested_outcomes():
    from smdl.store.recorder import Places

    places = Places({(): frozenset({"A", "OUTER", "BOTH"}), ("OUTER",): frozenset({"B", "GATE"}),
                     ("BOTH", "M"): frozenset({"X", "Y"})}, frozenset({("BOTH",)}))
    assert places.after(["A"], "OUTER") == ["OUTER"]
    assert places.after(["OUTER", "B"], "GATE") == ["OUTER", "GATE"]
    assert places.after(["OUTER", "GATE"], "FINISHED") is None  # the nested machine's outcome: OUTER's step follows
    assert places.after(["A"], "BOTH") == ["BOTH"]
    assert places.after(["BOTH", "M", "X"], "Y") is None  # inside a concurrence: its own checkpoint stays
    assert places.after(["BOTH", "TICK"], "next") is None  # a leaf branch
    assert places.after(["BOTH"], "A") == ["A"]
    assert places.after(None, "A") == ["A"]
