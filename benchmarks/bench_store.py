"""The run store's cost on a run: ``smdl run --store sqlite`` (a checkpoint per step) against
``smdl run --events FILE``, on a long machine of no-op states (goal: <= 1.5x).

Each variant is a real ``smdl run`` process (python -m smdl), timed from start to exit, in
turns with the others so drift of the machine's load hits every variant alike; the best of
``--repeat`` rounds is kept and divided by the events-file run of the same rounds. The run
with events off is printed as the floor both are measured over. Usage:

    python benchmarks/bench_store.py [--steps N] [--repeat R]

A run whose store stops recording (it fell behind the run) fails the benchmark: its time would
be that of a run without a store.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """
sm_id = "long_ping_pong"
states = ["A", "B"]
outcomes = ["DONE"]
[state_descriptions.A]
state_module_name = "bench_store_states"
state_class_name = "Countdown"
initial_state = true
[state_descriptions.A.transitions]
go = "B"
stop = "DONE"
[state_descriptions.B]
state_module_name = "bench_store_states"
state_class_name = "Countdown"
[state_descriptions.B.transitions]
go = "A"
stop = "DONE"
"""

STATES = """
import os

LEFT = [int(os.environ["BENCH_STEPS"])]


class Countdown:
    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        LEFT[0] -= 1
        userdata["left"] = LEFT[0]
        return "go" if LEFT[0] > 0 else "stop"
"""


def timed_run(folder: Path, steps: int, *options: str) -> float:
    command = [sys.executable, "-m", "smdl", "run", str(folder / "spec.toml"), "-q",
               "--userdata", '{"robot": "bench", "goal": [1.5, 2.5, 0.0]}', *options]
    env = {**os.environ, "BENCH_STEPS": str(steps)}
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    took = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(options) or 'events off'}: exit {done.returncode}\n{done.stderr}")
    if "stopped recording" in done.stderr:  # a store that gave up is cheap: its time would be no figure
        raise SystemExit(f"{' '.join(options)}: the store did not keep up with the run\n{done.stderr}")
    return took


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "spec.toml").write_text(SPEC)
        (folder / "bench_store_states.py").write_text(STATES)
        events, db = folder / "run.jsonl", folder / "runs.db"

        def store_only() -> float:
            db.unlink(missing_ok=True)
            return timed_run(folder, args.steps, "--store", f"sqlite:///{db}")

        def both() -> float:
            db.unlink(missing_ok=True)
            return timed_run(folder, args.steps, "--store", f"sqlite:///{db}", "--events", str(events))

        variants = {
            "events off": lambda: timed_run(folder, args.steps),
            "--events FILE": lambda: timed_run(folder, args.steps, "--events", str(events)),
            "--store sqlite": store_only,
            "--store sqlite --events FILE": both,
        }
        series: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(args.repeat):
            for name, variant in variants.items():
                series[name].append(variant())
    best = {name: min(times) for name, times in series.items()}
    base = best["--events FILE"]
    print(f"smdl run, {args.steps:,} steps, whole processes, best of {args.repeat}:")
    for name, seconds in best.items():
        print(f"  {name:30s} {seconds:8.3f} s  {seconds / base:5.2f}x --events FILE")
    ratio = best["--store sqlite"] / base
    print(f"--store sqlite / --events FILE: {ratio:.2f}x (goal <= 1.5x)")


if __name__ == "__main__":
    main()
