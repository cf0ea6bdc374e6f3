"""Test generation stays near-linear: shared search tree, one sync per folder, same runs as before."""

from __future__ import annotations

import os
import random

import networkx as nx
import pytest
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.generate.testgen import composed, files
from smdl.generate.testgen.paths import _Machine, cover
from smdl.validate.pipeline import validate_text
from tests.testgen_support.specs import spec_toml


def wide_spec(n: int, seed: int = 7) -> str:
    """A random machine whose every state has a failure exit: about one covering run per state, each short."""
    rng = random.Random(seed)
    states = [f"S{i}" for i in range(n)]
    transitions = {s: {"next": states[(i + 1) % n], "jump": states[rng.randrange(n)], "failed": "FAILED"} for i, s in enumerate(states)}
    return spec_toml("wide", states, ["DONE", "FAILED"], transitions)


def nx_nearest(machine, start, wanted):
    """The search as networkx's ``bfs_edges`` does it: the reference the paths must equal."""
    if wanted(start):
        return [start]
    parent = {}
    for source, target in nx.bfs_edges(machine.graph, start):
        parent[target] = source
        if wanted(target):
            path = [target]
            while path[-1] != start:
                path.append(parent[path[-1]])
            return path[::-1]
    return None


@st.composite
def machines(draw):
    """Random machines of up to 9 states: any transitions, exits or none, unreachable parts."""
    n = draw(st.integers(1, 9))
    states = [f"S{i}" for i in range(n)]
    transitions = {}
    for state in states:
        row = {}
        for k in range(draw(st.integers(0, 4))):
            row[f"o{k}"] = draw(st.sampled_from([*states, "DONE", "FAILED"]))
        transitions[state] = row
    return spec_toml("random", states, ["DONE", "FAILED"], transitions)


def spec_of(text):
    """The spec of ``text`` when it has an initial state (a random machine may have errors: still searched)."""
    spec = validate_text(text).spec
    return spec if spec is not None and spec.initial_state in spec.descriptions else None


@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(), st.data())
def test_nearest_is_the_networkx_search(text, data):
    spec = spec_of(text)
    if spec is None:
        return
    machine = _Machine(spec)
    wanted_set = set(data.draw(st.sets(st.sampled_from(sorted(spec.descriptions)))))
    for start in spec.descriptions:
        assert machine.nearest(start, wanted_set.__contains__) == nx_nearest(machine, start, wanted_set.__contains__)
    # a shrinking search from the initial state, resumed between calls, finds what a fresh one would
    while True:
        found = machine.nearest(machine.initial, wanted_set.__contains__, "shrinking")
        assert found == nx_nearest(machine, machine.initial, wanted_set.__contains__)
        if found is None:
            break
        wanted_set.discard(found[-1])
        if wanted_set:
            wanted_set.discard(data.draw(st.sampled_from(sorted(wanted_set))))


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_cover_is_the_one_networkx_searches_gave(text):
    spec = spec_of(text)
    if spec is None:
        return
    ours = cover(spec)
    original = _Machine.nearest
    try:
        _Machine.nearest = lambda self, start, wanted, shrinking=None: nx_nearest(self, start, wanted)
        reference = cover(spec)
    finally:
        _Machine.nearest = original
    assert ours == reference


def test_reachable_states_are_the_networkx_descendants():
    spec = validate_text(wide_spec(300)).spec
    machine = _Machine(spec)
    assert machine.reachable == nx.descendants(machine.graph, spec.initial_state) | {spec.initial_state}


def _states_read_from_initial(n: int, monkeypatch) -> int:
    """How many times the searches from the initial state of one cover of ``wide_spec(n)`` ask whether a state is wanted."""
    calls = [0]
    original = _Machine.nearest

    def counting(self, start, wanted, shrinking=None):
        def counted(state):
            calls[0] += 1
            return wanted(state)

        return original(self, start, counted if start == self.initial else wanted, shrinking)

    monkeypatch.setattr(_Machine, "nearest", counting)
    cover(validate_text(wide_spec(n)).spec)
    return calls[0]


def test_searches_from_the_initial_state_read_the_machine_once(monkeypatch):
    # one covering run per state, each starting at the initial state: a fresh breadth-first
    # search per run read ever more of the machine (125,000 reads for 500 states, 2,000,000
    # for 2,000); one shared tree is read about once per run plus once in all
    small, large = _states_read_from_initial(500, monkeypatch), _states_read_from_initial(2000, monkeypatch)
    assert small <= 4 * 500 and large <= 4 * 2000, (small, large)


@pytest.fixture
def syncs(monkeypatch):
    """Counts of ``os.fsync`` and ``os.sync`` calls, the real calls still made."""
    counted = {"fsync": 0, "sync": 0}
    real_fsync, real_sync = os.fsync, getattr(os, "sync", None)

    def fsync(fd):
        counted["fsync"] += 1
        return real_fsync(fd)

    def sync():
        counted["sync"] += 1
        return real_sync()

    monkeypatch.setattr(os, "fsync", fsync)
    if real_sync is not None:
        monkeypatch.setattr(os, "sync", sync)
    return counted


def test_writing_a_suite_syncs_once_per_folder(tmp_path, syncs):
    spec = validate_text(wide_spec(40)).spec
    planned = composed.plan(spec, str(tmp_path / "spec.toml"), tmp_path / "tests")
    actions = files.write(planned)
    assert [a.action for a in actions] == ["created"] * 41
    for item in planned:
        assert item.path.read_text(encoding="utf-8") == item.text
    assert syncs["fsync"] + syncs["sync"] <= 2, syncs  # was one fsync per file: 41
    assert not [p for p in (tmp_path / "tests").iterdir() if p.name.startswith(".smdl-")]

