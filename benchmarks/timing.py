"""Timing helpers shared by the benchmark scripts (run as `python benchmarks/NAME.py`).

Every timed call runs under one garbage-collector policy, the same for a floor and for
smdl: the collector is run to empty first and then paused for the call, as smdl pauses it
while it parses and analyses a spec. Timing a floor with the collector on and smdl with it
off measured the collector's passes over the floor's objects, not the floor.
"""

from __future__ import annotations

import gc
import time


def timed(fn) -> float:
    """Seconds for one call of ``fn``, with the garbage collector emptied first and paused during it."""
    gc.collect()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter()
        fn()
        return time.perf_counter() - start
    finally:
        if was_enabled:
            gc.enable()


def best_of(repeat: int, fn) -> float:
    """The fastest of ``repeat`` calls of ``fn`` (each :func:`timed`), in seconds: the least noisy estimate."""
    return min(timed(fn) for _ in range(repeat))


def interleaved(repeat: int, *fns) -> list:
    """The fastest of ``repeat`` calls of each function (each :func:`timed`), called in turn.

    On a loaded machine a ratio of two of these is steadier than of two separately timed
    series: drift of the load hits both alike.
    """
    times: list = [[] for _ in fns]
    for _ in range(repeat):
        for fn, series in zip(fns, times, strict=True):
            series.append(timed(fn))
    return [min(series) for series in times]
