"""Hostile states and options: every run ends in a clear message, the right exit code and,
where a file can be written, a final ``finished`` event in strict JSON — through ``smdl run``
and through a generated executor alike."""

from __future__ import annotations

import json
import os
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner
from runtime_support.executors import build_executor
from runtime_support.specs import single_state

from smdl.cli import cli
from smdl.resources import data_dir
from smdl.validate.pipeline import validate_text

TESTS = Path(__file__).resolve().parent
HOSTILE = "runtime_support.hostile"

# (module, class, exit code, text the message holds)
CASES = [
    (HOSTILE, "SelfContaining", 0, "FINISHED"),
    (HOSTILE, "HugeInt", 0, "FINISHED"),
    (HOSTILE, "ReprRaises", 0, "FINISHED"),
    (HOSTILE, "NotFinite", 0, "FINISHED"),
    (HOSTILE, "Exits", 3, "state `ONLY` raised SystemExit: 7"),
    (HOSTILE, "ExitsInConstructor", 3, "constructing `runtime_support.hostile.ExitsInConstructor` raised SystemExit: 7"),
    (HOSTILE, "RaisesGeneratorExit", 3, "state `ONLY` raised GeneratorExit"),
    (HOSTILE, "ReturnsUnhashable", 3,
     "state `ONLY` returned `done` (UnhashableOutcome), which cannot be looked up (RuntimeError: hash refused)"),
    (HOSTILE, "RaisesBadMessage", 3, "state `ONLY` raised BadMessage: BadMessage()"),
    ("runtime_support.exits_on_import", "Thing", 3,
     "cannot import module `runtime_support.exits_on_import` (SystemExit: 7)"),
    ("runtime_support.bad_getattr", "Thing", 3,
     "looking up `Thing` in module `runtime_support.bad_getattr` raised RuntimeError: no attribute games here (Thing)"),
]


def strict(text):
    """JSON with NaN and Infinity refused, as every other JSON reader does."""
    def refuse(word):
        raise ValueError(f"not JSON: {word}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def validator():
    schema = json.loads((data_dir("schemas") / "smdl-events.schema.json").read_text(encoding="utf-8"))
    return jsonschema.Draft7Validator(schema)


def via_cli(spec_path, *options):
    result = CliRunner().invoke(cli, ["run", str(spec_path), "--path", str(TESTS), *map(str, options)],
                                catch_exceptions=False)
    return result.exit_code, result.stderr


def via_executor(spec_path, *options, folder, capsys):
    spec = validate_text(Path(spec_path).read_text(encoding="utf-8"), "h.toml").spec
    module = build_executor(spec, folder)
    code = module.main(["--path", str(TESTS), *map(str, options)])
    return code, capsys.readouterr().err


@pytest.fixture(params=["smdl run", "executor"])
def runner(request, tmp_path, capsys):
    if request.param == "smdl run":
        return via_cli
    return lambda spec, *options: via_executor(spec, *options, folder=tmp_path, capsys=capsys)


def spec_file(tmp_path, module, class_name):
    path = tmp_path / "h.toml"
    path.write_text(single_state(class_name, module=module), encoding="utf-8")
    return path


def final_event(events, validator):
    lines = events.read_text(encoding="utf-8").splitlines()
    parsed = [strict(line) for line in lines]
    for event in parsed:
        assert validator.is_valid(event), event
    assert parsed[-1]["event"] == "finished"
    return parsed[-1]


@pytest.mark.parametrize(("module", "class_name", "code", "message"), CASES, ids=[c[1] for c in CASES])
def test_hostile_state_ends_clearly(runner, tmp_path, validator, module, class_name, code, message):
    events = tmp_path / "e.jsonl"
    exit_code, err = runner(spec_file(tmp_path, module, class_name), "--events", events)
    assert exit_code == code, err
    assert message in err and "Traceback" not in err
    final = final_event(events, validator)
    assert final["result"] == ("FINISHED" if code == 0 else "ERROR")
    if code:
        assert message in final["message"]


def test_unencodable_userdata_is_written_as_described(tmp_path, validator):
    expected = {
        "SelfContaining": ("loop", [1, "<circular reference>"]),
        "HugeInt": ("huge", f"<int of {(10**5000).bit_length()} bits>"),
        "ReprRaises": ("bad", "<BadRepr object whose repr raised RuntimeError>"),
        "NotFinite": ("values", {"nan": "NaN", "inf": "Infinity", "ninf": "-Infinity", "ok": 1.5}),
    }
    for class_name, (key, value) in expected.items():
        events = tmp_path / f"{class_name}.jsonl"
        code, err = via_cli(spec_file(tmp_path, HOSTILE, class_name), "--events", events)
        assert code == 0, err
        assert "1 event(s) held values that JSON cannot represent" in err
        assert final_event(events, validator)["userdata"][key] == value
    code, err = via_cli(spec_file(tmp_path, "runtime_support.faults", "Returns"), "--events", tmp_path / "plain.jsonl")
    assert code == 0 and "JSON cannot represent" not in err


def test_nan_from_the_command_line_stays_strict_json(tmp_path, validator):
    events = tmp_path / "e.jsonl"
    code, _ = via_cli(spec_file(tmp_path, "runtime_support.faults", "Returns"), "--events", events,
                      "--userdata", '{"x": NaN, "y": -Infinity}')
    assert code == 0
    assert final_event(events, validator)["userdata"] == {"x": "NaN", "y": "-Infinity", "seen": ["ONLY"]}


def test_preempt_request_that_raises_still_preempts(monkeypatch):
    from runtime_support.hostile import Preempts

    import smdl

    machine = smdl.runtime.Machine(smdl.loads(single_state("Returns")).spec, states={"ONLY": Preempts()})
    monkeypatch.setattr(Preempts, "trigger", staticmethod(machine.request_preempt))
    result = machine.run()
    assert (result.result, result.message) == ("PREEMPTED", "preempted in state `ONLY`")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_events_to_a_full_disk_is_a_clear_error(runner, tmp_path):
    code, err = runner(spec_file(tmp_path, "runtime_support.faults", "Returns"), "--events", "/dev/full")
    assert code == 3, err
    assert "cannot write events" in err and "No space left on device" in err and "Traceback" not in err


@pytest.mark.parametrize("option", ["--userdata", "--set"])
def test_json_nested_too_deeply_is_a_usage_error(runner, tmp_path, option):
    deep = '{"a": ' * 2000 + "1" + "}" * 2000
    value = deep if option == "--userdata" else f"ONLY.x={'[' * 2000}{']' * 2000}"
    code, err = runner(spec_file(tmp_path, "runtime_support.faults", "Returns"), option, value)
    assert code == 2, err
    assert "nested too deeply" in err and "Traceback" not in err


def test_int_with_too_many_digits_is_a_usage_error(tmp_path):
    code, err = via_cli(spec_file(tmp_path, "runtime_support.faults", "Returns"), "--userdata", '{"n": ' + "9" * 5000 + "}")
    assert code == 2 and "--userdata: an integer of more than 4300 digits cannot be read" in err and "set_int_max_str_digits" not in err


def test_entries_named_like_the_userdata_methods_are_items(runner, tmp_path, validator):
    events = tmp_path / "e.jsonl"
    code, err = runner(spec_file(tmp_path, HOSTILE, "ShadowsMethods"), "--events", events,
                       "--userdata", '{"as_dict": 1, "get": 2, "keys": 3}')
    assert code == 0, err
    userdata = final_event(events, validator)["userdata"]
    assert userdata == {"as_dict": "a", "get": "g", "keys": "k", "seen": ["as_dict", "get", "keys", "g", 3]}


@pytest.mark.parametrize("name", ["as_dict", "get", "keys"])
def test_machine_run_with_an_entry_named_like_a_method(name):
    import smdl
    from smdl.runtime import Userdata

    machine = smdl.loads(single_state("Returns")).spec
    events = []
    result = smdl.runtime.Machine(machine).run(userdata={name: 1}, on_event=events.append)
    assert result.result == "FINISHED", result.message
    assert events[-1]["userdata"][name] == 1 and result.userdata[name] == 1
    board = Userdata({name: 1})
    assert Userdata(board).as_dict() == {name: 1} and board.keys() == [name] and board.get(name) == 1


def test_a_name_that_is_not_utf8_keeps_the_result_and_is_escaped(runner, tmp_path, validator):
    events = tmp_path / "e.jsonl"
    code, err = runner(spec_file(tmp_path, HOSTILE, "SurrogateName"), "--events", events)
    assert code == 0, err
    assert "FINISHED" in err and "Traceback" not in err
    assert b"caf\\udce9.txt" in events.read_bytes()
    final = final_event(events, validator)  # read as strict UTF-8
    assert final["result"] == "FINISHED"
    surrogate = b"caf\xe9.txt".decode("utf-8", "surrogateescape")
    assert final["userdata"]["name"] == surrogate
    assert final["userdata"][b"k\xff".decode("utf-8", "surrogateescape")] == 1
