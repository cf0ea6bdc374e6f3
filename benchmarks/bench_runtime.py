"""Benchmark: transitions per second of the runtime and the generated executor.

Run: python benchmarks/bench_runtime.py [--transitions 1000000] [--peer-transitions 100000]
     python benchmarks/bench_runtime.py --setup   # first: install the peer libraries

All variants run the same machine shape in the same process: two no-op states that
hand control back and forth (``A --go--> B --go--> A``), one shared counter that says
``stop`` (-> ``DONE``) after N transitions. The floor is the hand-written loop
``state = table[state][instances[state].execute(ud)]`` over those same states, and
every figure is printed as a ratio to the floor measured in the same run. The
variants run in interleaved rounds (each round runs each once), best of the rounds.
Targets: executor >= 0.5x the floor, runtime >= 0.3x, events on <= 2x events off.

The events file (what ``smdl run --events FILE`` writes: ``EventWriter`` over an unbuffered
file) is measured too, per event: the time a run with it takes beyond the same run with
events off, divided by the events written, against the floor of writing the same events
(collected from one run beforehand) with one prebuilt ``json.JSONEncoder`` and one
``os.write`` per line, the least a writer that loses nothing in a crash can do. Target:
<= 1.5x. Every variant runs with the collector in the same state (enabled, collected just
before), and the floor's events stay alive through every round, so both sides carry the
same heap.

The peers a user would otherwise pick (python-statemachine, transitions, sismic) are
installed by ``--setup`` into ``benchmarks/out/peers`` (git-ignored) with this
interpreter's pip, never into the project's dependencies; a peer that cannot be
imported is skipped with a message.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"
PEERS = OUT / "peers"
PEER_PACKAGES = ["python-statemachine", "transitions", "sismic"]
sys.path.insert(0, str(HERE.parent))
if PEERS.is_dir():
    sys.path.append(str(PEERS))

SPEC = """
sm_id = "ping_pong"
states = ["A", "B"]
outcomes = ["DONE"]
[state_descriptions.A]
state_module_name = "bench.noop"
state_class_name = "Noop"
initial_state = true
[state_descriptions.A.transitions]
go = "B"
stop = "DONE"
[state_descriptions.B]
state_module_name = "bench.noop"
state_class_name = "Noop"
[state_descriptions.B.transitions]
go = "A"
stop = "DONE"
"""


class Countdown:
    """The no-op state: returns ``go`` until the shared budget of transitions is spent."""

    __slots__ = ("left",)

    def __init__(self, left: int) -> None:
        self.left = left

    def execute(self, userdata) -> str:
        self.left -= 1
        return "go" if self.left else "stop"


def noop_event(event) -> None:
    pass


def best_of(repeats: int, n: int, once) -> float:
    """Transitions per second: the best of ``repeats`` runs of ``once(n)``."""
    return interleaved(repeats, [(n, once)])[0]


def interleaved(repeats: int, variants) -> list[float]:
    """Transitions per second of each ``(n, once)``, best of ``repeats`` rounds.

    Each round runs every variant once, in turn, so a burst of load from other jobs on a
    shared machine slows all variants of a round rather than skewing one ratio.
    """
    best = [float("inf")] * len(variants)
    for _ in range(repeats):
        for index, (n, once) in enumerate(variants):
            began = time.perf_counter()
            once(n)
            best[index] = min(best[index], time.perf_counter() - began)
    return [n / spent for (n, _), spent in zip(variants, best, strict=True)]


def floor_loop(n: int) -> None:
    counter = Countdown(n)
    instances = {"A": counter, "B": counter}
    table = {"A": {"go": "B", "stop": "DONE"}, "B": {"go": "A", "stop": "DONE"}}
    ud = {}
    state = "A"
    for _ in range(n):
        state = table[state][instances[state].execute(ud)]
    assert state == "DONE"


def runtime_variant(spec, on_event):
    from smdl.runtime import Machine

    def once(n: int) -> None:
        counter = Countdown(n)
        result = Machine(spec, states={"A": counter, "B": counter}).run(on_event=on_event)
        assert result.outcome == "DONE" and len(result.trace) == n

    return once


def executor_variant(module, on_event):
    def once(n: int) -> None:
        counter = Countdown(n)
        assert module.run(on_event=on_event, states={"A": counter, "B": counter}) == "DONE"

    return once


def events_file_variant(spec, path):
    """A run writing its events to ``path`` as ``smdl run --events FILE`` does."""
    from smdl.runtime import EventWriter, Machine

    def once(n: int) -> None:
        counter = Countdown(n)
        with open(path, "wb", buffering=0) as handle:
            result = Machine(spec, states={"A": counter, "B": counter}).run(on_event=EventWriter(handle))
        assert result.outcome == "DONE"

    return once


def events_floor_variant(events, path):
    """The floor: the same events written with one prebuilt encoder and one ``os.write`` per line."""
    encode = json.JSONEncoder(ensure_ascii=False, allow_nan=False).encode

    def once(n: int) -> None:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            for event in events:
                os.write(fd, (encode(event) + "\n").encode("utf-8"))
        finally:
            os.close(fd)

    return once


def collected_events(spec, n: int) -> list:
    from smdl.runtime import Machine

    counter = Countdown(n)
    events: list = []
    Machine(spec, states={"A": counter, "B": counter}).run(on_event=events.append)
    return events


def events_file_costs(spec, n: int, repeats: int) -> None:
    """Per event: the events file beyond events off, against the floor of writing the same lines."""
    OUT.mkdir(exist_ok=True)
    events = collected_events(spec, n)  # alive through every round: the same heap on every side
    variants = [
        ("runtime, events off", runtime_variant(spec, None)),
        ("runtime, --events FILE", events_file_variant(spec, OUT / "bench_events.jsonl")),
        ("floor: encoder + os.write per line", events_floor_variant(events, OUT / "bench_floor.jsonl")),
    ]
    best = [float("inf")] * len(variants)
    for _ in range(repeats):
        for index, (_, once) in enumerate(variants):
            gc.collect()
            began = time.perf_counter()
            once(n)
            best[index] = min(best[index], time.perf_counter() - began)
    off, on, floor = best
    per_event = (on - off) / len(events)
    floor_per_event = floor / len(events)
    print(f"events file, {len(events):,} events, best of {repeats}:")
    print(f"  run with events off        {off:8.3f} s")
    print(f"  run with --events FILE     {on:8.3f} s  ({on / off:.2f}x events off)")
    print(f"  floor, the same lines      {floor:8.3f} s")
    print(f"  per event: {per_event * 1e6:.2f} us, floor {floor_per_event * 1e6:.2f} us: "
          f"{per_event / floor_per_event:.2f}x the floor (target <= 1.5)")


def load_executor(spec):
    from smdl.fileio import write_atomic
    from smdl.generate.codegen.executor import generate_executor

    OUT.mkdir(exist_ok=True)
    path = OUT / "bench_executor.py"
    write_atomic(path, generate_executor(spec, "ping_pong.toml"))
    import importlib.util

    loader = importlib.util.spec_from_file_location("bench_executor", path)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    return module


def transitions_variant():
    from transitions import Machine

    class Model:
        pass

    def once(n: int) -> None:
        model = Model()
        Machine(model, states=["A", "B", "DONE"], initial="A", auto_transitions=False, transitions=[
            ["go", "A", "B"], ["go", "B", "A"], ["stop", "A", "DONE"], ["stop", "B", "DONE"],
        ])
        counter = Countdown(n)
        for _ in range(n):
            model.trigger(counter.execute(None))
        assert model.state == "DONE"

    return once


def statemachine_variant():
    from statemachine import State, StateMachine

    class PingPong(StateMachine):
        a = State(initial=True)
        b = State()
        done = State(final=True)
        go = a.to(b) | b.to(a)
        stop = a.to(done) | b.to(done)

    def once(n: int) -> None:
        machine = PingPong()
        counter = Countdown(n)
        for _ in range(n):
            machine.send(counter.execute(None))
        assert machine.current_state_value == "done"

    return once


def sismic_variant():
    from sismic.interpreter import Interpreter
    from sismic.io import import_from_yaml

    chart = import_from_yaml("""
statechart:
  name: ping_pong
  root state:
    name: root
    initial: A
    states:
      - name: A
        transitions:
          - {event: go, target: B}
          - {event: stop, target: DONE}
      - name: B
        transitions:
          - {event: go, target: A}
          - {event: stop, target: DONE}
      - name: DONE
        type: final
""")

    def once(n: int) -> None:
        interpreter = Interpreter(chart)
        interpreter.execute_once()
        counter = Countdown(n)
        for _ in range(n):
            interpreter.queue(counter.execute(None))
            interpreter.execute_once()
        assert interpreter.final

    return once


PEER_VARIANTS = [
    ("transitions", transitions_variant),
    ("python-statemachine", statemachine_variant),
    ("sismic", sismic_variant),
]


def setup() -> int:
    OUT.mkdir(exist_ok=True)
    command = [sys.executable, "-m", "pip", "install", "--upgrade", "--target", str(PEERS), *PEER_PACKAGES]
    print("$", " ".join(command))
    return subprocess.call(command)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=1_000_000)
    parser.add_argument("--peer-transitions", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--events-transitions", type=int, default=200_000,
                        help="transitions of the events-file runs (0: skip them)")
    parser.add_argument("--setup", action="store_true", help="install the peer libraries into benchmarks/out/peers")
    options = parser.parse_args(argv)
    if options.setup:
        return setup()

    import smdl

    spec = smdl.loads(SPEC, "ping_pong.toml").spec
    module = load_executor(spec)
    n = options.transitions
    print(f"Python {sys.version.split()[0]}, {n:,} transitions, best of {options.repeats}")
    ours = [
        ("hand-written loop (floor)", floor_loop),
        ("runtime, events off", runtime_variant(spec, None)),
        ("runtime, no-op on_event", runtime_variant(spec, noop_event)),
        ("executor, events off", executor_variant(module, None)),
        ("executor, no-op on_event", executor_variant(module, noop_event)),
    ]
    rates = interleaved(options.repeats, [(n, once) for _, once in ours])
    rows = [(name, rate) for (name, _), rate in zip(ours, rates, strict=True)]
    for name, make in PEER_VARIANTS:
        try:
            once = make()
        except ImportError as exc:
            print(f"skipped {name}: {exc} (run with --setup to install it)")
            continue
        rows.append((f"{name} (peer)", best_of(options.repeats, options.peer_transitions, once)))
    floor = rows[0][1]
    print(f"{'variant':32} {'transitions/s':>15} {'x floor':>8}")
    for name, rate in rows:
        print(f"{name:32} {rate:15,.0f} {rate / floor:8.3f}")
    rate = dict(rows)
    print()
    for kind in ("runtime", "executor"):
        off, on = rate[f"{kind}, events off"], rate[f"{kind}, no-op on_event"]
        print(f"{kind}: events on cost {off / on:.2f}x events off (target <= 2)")
    print(f"executor: {rate['executor, events off'] / floor:.3f}x floor (target >= 0.5)")
    print(f"runtime:  {rate['runtime, events off'] / floor:.3f}x floor (target >= 0.3)")
    if options.events_transitions:
        print()
        events_file_costs(spec, options.events_transitions, options.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
