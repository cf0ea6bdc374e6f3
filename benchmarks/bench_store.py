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
import resource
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


def child_cpu() -> float:
    """CPU seconds (user + system) of the waited-for children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_run(folder: Path, steps: int, *options: str) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, every thread) of one ``smdl run`` process."""
    command = [sys.executable, "-m", "smdl", "run", str(folder / "spec.toml"), "-q",
               "--userdata", '{"robot": "bench", "goal": [1.5, 2.5, 0.0]}', *options]
    env = {**os.environ, "BENCH_STEPS": str(steps)}
    cpu = child_cpu()
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    took = time.perf_counter() - start
    cpu = child_cpu() - cpu
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(options) or 'events off'}: exit {done.returncode}\n{done.stderr}")
    if "stopped recording" in done.stderr:  # a store that gave up is cheap: its time would be no figure
        raise SystemExit(f"{' '.join(options)}: the store did not keep up with the run\n{done.stderr}")
    return took, cpu


def check_stored(db: Path, steps: int) -> None:
    """Fail unless the last run stored every event (``steps + 2``: started, the transitions, finished)
    with no gap, and its newest checkpoint is its last step's."""
    import sqlite3

    with sqlite3.connect(db) as con:
        (count, low, high), = con.execute("SELECT COUNT(*), MIN(seq), MAX(seq) FROM events").fetchall()
        (checkpoint,) = con.execute("SELECT MAX(seq) FROM checkpoints").fetchone()
    con.close()
    if (count, low, high) != (steps + 2, 0, steps + 1):
        raise SystemExit(f"the store holds {count:,} events, seq {low}..{high}; expected {steps + 2:,}, 0..{steps + 1}")
    if checkpoint != steps - 1:  # the transition into the last step (its target is an outcome after it)
        raise SystemExit(f"the newest checkpoint is at seq {checkpoint}, expected {steps - 1}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # 90,000: within the recorder's queue (100,000 steps). On a quiet machine a run of no-op states
    # makes steps faster than SQLite stores them, and a store that falls more than the queue behind
    # stops recording (the run never waits for its store), which this benchmark reports as a failure.
    parser.add_argument("--steps", type=int, default=90_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-check-store", dest="check_store", action="store_false",
                        help="do not read the store back after each round")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "spec.toml").write_text(SPEC)
        (folder / "bench_store_states.py").write_text(STATES)
        events, db = folder / "run.jsonl", folder / "runs.db"

        def store_only() -> tuple[float, float]:
            db.unlink(missing_ok=True)
            return timed_run(folder, args.steps, "--store", f"sqlite:///{db}")

        def both() -> tuple[float, float]:
            db.unlink(missing_ok=True)
            return timed_run(folder, args.steps, "--store", f"sqlite:///{db}", "--events", str(events))

        variants = {
            "events off": lambda: timed_run(folder, args.steps),
            "--events FILE": lambda: timed_run(folder, args.steps, "--events", str(events)),
            "--store sqlite": store_only,
            "--store sqlite --events FILE": both,
        }
        walls: dict[str, list[float]] = {name: [] for name in variants}
        cpus: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(args.repeat):
            for name, variant in variants.items():
                wall, cpu = variant()
                walls[name].append(wall)
                cpus[name].append(cpu)
            if args.check_store:
                check_stored(db, args.steps)
    best = {name: min(times) for name, times in walls.items()}
    best_cpu = {name: min(times) for name, times in cpus.items()}
    base, base_cpu = best["--events FILE"], best_cpu["--events FILE"]
    print(f"smdl run, {args.steps:,} steps, whole processes, best of {args.repeat} (wall; CPU = user + system):")
    for name in variants:
        print(f"  {name:30s} wall {best[name]:7.3f} s {best[name] / base:5.2f}x   "
              f"CPU {best_cpu[name]:7.3f} s {best_cpu[name] / base_cpu:5.2f}x --events FILE")
    print(f"--store sqlite / --events FILE: wall {best['--store sqlite'] / base:.2f}x, "
          f"CPU {best_cpu['--store sqlite'] / base_cpu:.2f}x (goal <= 1.5x)")


if __name__ == "__main__":
    main()
