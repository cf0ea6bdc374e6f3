"""The benchmarks' timing helper: a floor and smdl are timed under one garbage-collector policy."""

from __future__ import annotations

import gc
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def timing():
    spec = importlib.util.spec_from_file_location("bench_timing", ROOT / "benchmarks" / "timing.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def collector_on():
    was = gc.isenabled()
    gc.enable()
    yield
    if not was:
        gc.disable()


def test_every_timed_call_runs_with_the_collector_paused(timing, collector_on):
    seen = []
    timing.best_of(3, lambda: seen.append(gc.isenabled()))
    timing.interleaved(2, lambda: seen.append(gc.isenabled()), lambda: seen.append(gc.isenabled()))
    assert seen == [False] * 7
    assert gc.isenabled()  # restored after each call


def test_a_call_starts_with_no_garbage_left_from_earlier(timing, collector_on):
    counts = []

    def make_cycles():
        for _ in range(1000):
            loop: list = []
            loop.append(loop)

    timing.timed(make_cycles)  # leaves 1,000 unreachable cycles behind, the collector paused
    timing.timed(lambda: counts.append(gc.get_count()[0]))
    assert counts[0] < 100, counts  # collected before the second call, not left for it to pay


def test_the_collector_stays_off_when_it_was_off(timing):
    was = gc.isenabled()
    gc.disable()
    try:
        timing.timed(lambda: None)
        assert not gc.isenabled()
    finally:
        if was:
            gc.enable()


def test_interleaved_returns_the_fastest_call_of_each(timing):
    calls = []
    times = timing.interleaved(3, lambda: calls.append("a"), lambda: calls.append("b"))
    assert calls == ["a", "b"] * 3
    assert len(times) == 2 and all(t >= 0 for t in times)
