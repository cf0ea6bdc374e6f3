"""Reading a batch of event lines at once (smdl.store.ingest.parse_lines, the monitor's ingest path):
the same outcome as :func:`~smdl.store.ingest.parse` line by line, with orjson's reader (when it is
installed) and with the standard library's; and through a store, a batch as ``smdl run --monitor``
sends it (bytes, one run named by its header) keeps its good lines beside a bad one and takes the
same batch again as duplicates."""

from __future__ import annotations

import json

import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.store import ingest, open_store
from smdl.store.ingest import one_run, parse, parse_lines

HOSTILE = [
    '{"event": "transition", "seq": 1, "stamp": 1.5, "state": "A", "target": "B"}',
    '  {"event": "x", "seq": 2, "stamp": 3}  ',
    "", "   ", "\u00a0", "\u2028", "\ufeff{}", "{", "[1]", "NaN", '"x"', "01", '{"a": 1} {"b": 2}',
    '{"event": "x", "seq": 1, "stamp": NaN}', '{"event": "x", "seq": 1, "stamp": Infinity}',
    '{"event": "x", "seq": 1, "stamp": 1e400}', '{"event": "x", "seq": 1, "stamp": 1' + "0" * 30 + "}",
    '{"event": "x", "seq": 1, "stamp": -1' + "0" * 30 + "}", '{"event": "x", "seq": 1, "stamp": 4611686018427387903}',
    '{"event": "x", "seq": 1, "stamp": true}', '{"event": "x", "seq": true, "stamp": 1}',
    '{"event": "x", "seq": 1.0, "stamp": 1}', '{"event": "x", "seq": -1, "stamp": 1}',
    '{"event": "x", "seq": 4611686018427387904, "stamp": 1}', '{"event": "x", "seq": 1, "stamp": 1, "big": 1' + "0" * 30 + "}",
    '{"event": "x", "seq": 1, "stamp": 1, "far": 1e400}', '{"event": "", "seq": 1, "stamp": 1}',
    '{"event": "' + "e" * 257 + '", "seq": 1, "stamp": 1}', '{"event": "x", "seq": 1, "stamp": 1, "run_id": 5}',
    '{"event": "x", "seq": 1, "stamp": 1, "run_id": ""}', '{"event": "x", "seq": 1, "stamp": 1, "state": ["A"]}',
    '{"event": "started", "seq": 0, "stamp": 1}', '{"event": "finished", "seq": 0, "stamp": 1, "sm_id": ""}',
    '{"event": "started", "seq": 0, "stamp": 1, "sm_id": "M", "run_id": "r"}',
    '{"event": "x", "seq": 1, "stamp": 1, "seq": 2}', '{"event": "x", "seq": 1, "stamp": 1, "note": "\\ud800"}',
    '{"event": "x", "seq": 1, "stamp": 1, "note": "\ud800"}', '{"event": "x", "seq": 1, "stamp": 1, "note": "é\u2028"}',
    '{"event": "x", "seq": 1, "stamp": 1, "note": "\x01"}', "[" * 5000 + "]" * 5000,
    '{"event": "x", "seq": 1, "stamp": 1, "deep": ' + "[" * 100_000 + "]" * 100_000 + "}",
]


def one_by_one(lines):
    """What a store's loop over the lines took before parse_lines: parse() of each line not blank."""
    taken, refused = [], []
    for number, raw in enumerate(lines, 1):
        if not (raw.strip() if isinstance(raw, (str, bytes)) else True):
            continue
        parsed = parse(raw) if isinstance(raw, (str, bytes)) else "not a line of text"
        if isinstance(parsed, str):
            refused.append((number, parsed))
        else:
            taken.append((number, *parsed))
    return taken, refused


def normal(value):
    """A value as orjson reads it: a whole number beyond 64 bits is a float (see ingest._fast_loads)."""
    if type(value) is int and not -2**63 <= value < 2**64:
        return float(value)
    if isinstance(value, dict):
        return {key: normal(item) for key, item in value.items()}
    if isinstance(value, list):
        return [normal(item) for item in value]
    return value


KEYS = ("event", "seq", "stamp", "run_id", "state", "sm_id", "path", "target", "initial", "outcome", "result")


def same(got, wanted):
    """The same lines taken (numbers, bodies, every field a store reads) and refused (numbers, reasons)."""
    (taken, refused), (taken_wanted, refused_wanted) = got, wanted
    assert refused == refused_wanted
    assert [(number, body) for number, _, body in taken] == [(number, body) for number, _, body in taken_wanted]
    for (_, event, _), (_, wanted_event, _) in zip(taken, taken_wanted, strict=True):
        # repr: a NaN in a value is not equal to itself
        assert repr([event.get(key) for key in KEYS]) == repr([wanted_event.get(key) for key in KEYS])
        assert repr(normal(event)) == repr(normal(wanted_event))


@pytest.fixture(params=["fast reader", "standard library"])
def reader(request, monkeypatch):
    if request.param == "standard library":
        monkeypatch.setattr(ingest, "_FAST", [None])
    elif ingest._fast_loads() is None:
        pytest.skip("orjson is not installed (the monitor extra brings it)")
    return request.param


def as_bytes(text: str) -> bytes:
    return text.encode("utf-8", "surrogatepass")


def test_every_hostile_line_as_parse_reads_it(reader):
    lines = [*HOSTILE, *[as_bytes(text) for text in HOSTILE], b"\xff\xfe", b"\xc2\xa0", 7, None, bytearray(b"{}")]
    same(parse_lines(lines), one_by_one(lines))


def test_a_bad_line_in_a_batch_leaves_the_others_to_the_fast_path(reader):
    good = [as_bytes(json.dumps({"event": "transition", "seq": seq, "stamp": 1.0 + seq, "state": "A",
                                 "outcome": "ok", "target": "B"})) for seq in range(1, 6)]
    lines = [*good[:2], b'{"event": "transition", "seq": 3, "stamp": ', *good[2:], b""]
    taken, refused = parse_lines(lines)
    assert [number for number, _, _ in taken] == [1, 2, 4, 5, 6]
    assert [event["seq"] for _, event, _ in taken] == [1, 2, 3, 4, 5]
    assert [body for _, _, body in taken] == [line.decode() for line in good]
    assert [number for number, _ in refused] == [3] and refused[0][1].startswith("not JSON")


json_values = st.recursive(st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats() | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                                       max_size=3), max_leaves=8)
fields = st.dictionaries(st.sampled_from(["event", "seq", "stamp", "run_id", "state", "sm_id", "path", "target", "x"]),
                         st.one_of(json_values, st.sampled_from(["started", "finished", "transition", "A"]),
                                   st.integers(-1, 10), st.floats(0, 10)), max_size=8)
hypothesis_lines = st.one_of(
    fields.map(lambda value: json.dumps(value, ensure_ascii=False)),
    fields.map(lambda value: json.dumps(value)).map(as_bytes),
    st.text(max_size=30), st.binary(max_size=30), st.sampled_from(HOSTILE[:20]),
)


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(hypothesis_lines, max_size=10))
def test_any_batch_as_parse_reads_it_line_by_line(lines):
    for fast in (ingest._fast_loads(), None):
        saved = ingest._FAST[:]
        ingest._FAST[:] = [fast]
        try:
            same(parse_lines(lines), one_by_one(lines))
        finally:
            ingest._FAST[:] = saved


def item(event):
    return (1, event, json.dumps(event))


def test_one_run_only_when_the_rule_gives_one_run_to_every_line():
    started = {"event": "started", "run_id": "r", "seq": 0}
    step = {"event": "transition", "seq": 1}
    assert one_run([item(step)], "r") == "r"
    assert one_run([item(started), item(step)], "r") == "r"
    assert one_run([item(started), item(step)], None) == "r"
    assert one_run([item(step), item(started)], None) is None  # the first line has no run
    assert one_run([item({**started, "event": "transition"}), item(step)], None) is None  # not a started event
    assert one_run([item(started), item({**step, "run_id": "s"})], "r") is None
    assert one_run([item(step)], None) is None and one_run([], "r") is None


@pytest.fixture
def any_store(store_url):
    with open_store(store_url) as store:
        yield store


def sender_batch(run_id, seqs):
    lines = []
    for seq in seqs:
        event = ({"event": "started", "seq": 0, "stamp": 1.0, "run_id": run_id, "sm_id": "M", "initial": "A",
                  "transitions": []} if seq == 0 else
                 {"event": "transition", "seq": seq, "stamp": 1.0 + seq, "state": "AB"[seq % 2], "outcome": "go",
                  "target": "BA"[seq % 2], "duration_s": 1e-5})
        lines.append(json.dumps(event).encode())
    return lines


def test_a_sender_batch_keeps_its_good_lines_beside_a_bad_one_and_is_idempotent(any_store):
    store = any_store
    lines = sender_batch("r1", range(0, 50))
    lines.insert(20, b'{"event": "transition", "seq": 20, "stamp": ')  # cut on its way
    lines.insert(30, b'{"event": "transition", "seq": 99, "stamp": 1e999}')
    body = b"\n".join(lines) + b"\n"
    report = store.ingest(body.split(b"\n"), "bot", run_id="r1")
    assert report.stored == 50 and report.duplicates == 0 and report.conflicts == 0
    assert [number for number, _ in report.rejected] == [21, 31]
    assert [seq for seq, _ in store.events("r1")] == list(range(50))
    assert store.run("r1").state == "A" and store.run("r1").last_seq == 49
    again = store.ingest(body.split(b"\n"), "bot", run_id="r1")
    assert (again.stored, again.duplicates, len(again.rejected)) == (0, 50, 2)
    more = store.ingest(sender_batch("r1", range(45, 61)), "bot", run_id="r1")
    assert (more.stored, more.duplicates) == (11, 5)
    assert store.run("r1").last_seq == 60 and store.run("r1").state == "B"
    intruder = store.ingest(sender_batch("r1", range(55, 65)), "intruder", run_id="r1")
    assert (intruder.stored, intruder.duplicates, len(intruder.rejected)) == (0, 6, 4)


def test_a_whole_number_stamp_a_column_cannot_hold_is_refused_not_raised(any_store):
    store = any_store
    lines = [*sender_batch("r2", range(0, 3)), b'{"event": "transition", "seq": 3, "stamp": 1' + b"0" * 30 + b"}"]
    report = store.ingest(lines, "bot")
    assert report.stored == 3 and report.rejected == [(4, "no `stamp` (a finite number)")]
