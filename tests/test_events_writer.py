"""Writing the events file: whole lines only (a write that fails part-way is undone), lone
surrogates escaped, one write per line. Failures are injected with a raw file whose
``write`` gives up part-way, as a full disk does."""

from __future__ import annotations

import errno
import io
import json
import os

import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st
from runtime_support.specs import single_state

import smdl
from smdl.runtime import EventWriter
from smdl.runtime import driver as run_driver
from smdl.runtime.driver import RunOptions, drive


class FillingDisk(io.FileIO):
    """A raw file with room for ``room`` more bytes: a write beyond it writes what fits (a short
    count), and the next one fails with ENOSPC, as ``write(2)`` does on a full disk."""

    def __init__(self, path, room, mode="wb"):
        super().__init__(path, mode)
        self.room = room
        self.calls = 0

    def write(self, data):
        self.calls += 1
        if self.room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        data = bytes(data)[: self.room]
        self.room -= len(data)
        return super().write(data)


def events(count):
    return [{"event": "transition", "seq": n, "stamp": 1.5, "state": "A", "outcome": "go", "target": "B",
             "duration_s": 0.25, "note": "é" * n} for n in range(count)]


def whole_lines(path):
    data = path.read_bytes()
    assert not data or data.endswith(b"\n"), data[-40:]
    return [json.loads(line) for line in data.decode("utf-8").splitlines()]


@settings(max_examples=examples(60), deadline=None)
@given(room=st.integers(min_value=0, max_value=2_000))
def test_a_write_that_fails_part_way_leaves_whole_lines(tmp_path_factory, room):
    path = tmp_path_factory.mktemp("disk") / "e.jsonl"
    handle = FillingDisk(path, room)
    writer = EventWriter(handle)
    sent = events(20)
    written = 0
    with pytest.raises(OSError, match="No space left"):
        for event in sent:
            writer(event)
            written += 1
    handle.close()
    assert whole_lines(path) == sent[:written]
    assert writer.size == path.stat().st_size


def test_one_write_per_line_when_the_disk_has_room(tmp_path):
    path = tmp_path / "e.jsonl"
    handle = FillingDisk(path, 10**9)
    writer = EventWriter(handle)
    for event in events(5):
        writer(event)
    handle.close()
    assert handle.calls == 5
    assert whole_lines(path) == events(5)


def test_a_short_write_is_finished(tmp_path):
    class Short(io.FileIO):
        def write(self, data):  # at most 7 bytes a call, as a pipe or a signal can make it
            return super().write(bytes(data)[:7])

    path = tmp_path / "e.jsonl"
    with Short(path, "wb") as handle:
        writer = EventWriter(handle)
        for event in events(3):
            writer(event)
    assert whole_lines(path) == events(3)


SURROGATE = b"caf\xe9.txt".decode("utf-8", "surrogateescape")


@pytest.mark.parametrize("kind", ["file", "text"])
def test_a_lone_surrogate_is_written_as_its_json_escape(tmp_path, kind):
    event = {"event": "finished", "userdata": {"name": SURROGATE, SURROGATE: 1}}
    if kind == "file":
        path = tmp_path / "e.jsonl"
        with open(path, "wb", buffering=0) as handle:
            EventWriter(handle)(event)
        text = path.read_bytes().decode("utf-8")  # strict: valid UTF-8
    else:
        stream = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
        EventWriter(stream)(event)
        text = stream.buffer.getvalue().decode("utf-8")
    assert "\\udce9" in text
    assert json.loads(text) == event


def test_a_stream_that_is_not_utf8_gets_json_escapes():
    stream = io.TextIOWrapper(io.BytesIO(), encoding="ascii")
    event = {"event": "finished", "userdata": {"x": "é\U0001f600", "name": SURROGATE}}
    EventWriter(stream)(event)
    text = stream.buffer.getvalue().decode("ascii")
    assert json.loads(text) == event


def test_the_run_stops_clearly_and_the_file_keeps_whole_lines(tmp_path, monkeypatch, capsys):
    """Through the command-line driver: the disk fills during the run (exit 3, a clear message)."""
    path = tmp_path / "e.jsonl"
    monkeypatch.setattr(run_driver, "open", lambda target, mode, buffering: FillingDisk(target, 300),
                        raising=False)
    machine = smdl.runtime.Machine(smdl.loads(single_state("Returns")).spec)
    err = io.StringIO()
    code = drive(machine.table, machine.runner(), machine.preemption, RunOptions(events=str(path)), stderr=err)
    assert code == 3
    assert "cannot write events (No space left on device)" in err.getvalue()
    assert [e["event"] for e in whole_lines(path)] == ["started"]
