"""Ingest of event batches (what ``POST /api/events`` and ``smdl runs import`` do): the PostgreSQL
store against the SQLite store, on the same batches, in the same process, in turns.

Robots send small batches: ``--runs`` runs of ``--events`` events each, cut into batches of
``--batch`` lines (every batch one ``Store.ingest`` call, one transaction). Each round ingests
every batch into a fresh store of each backend, the backends taking turns so drift of the
machine's load hits both alike; the best round of each is kept. A second pass sends every batch
again (all duplicates: a retried POST). Printed: events/s of each, and PostgreSQL / SQLite.

Without ``--url`` a throwaway cluster is started as the tests do (tests/store_support/postgres.py:
``initdb`` and ``pg_ctl`` on this machine, fsync off, on loopback), so both stores write to the
local disk and the figure compares the backends, not a network.

Then the recorder: whole ``smdl run`` processes of benchmarks/bench_store.py's long machine
(``--steps``, 0 to leave it out) with ``--store`` on each backend, against ``--events FILE``.
Usage:

    python benchmarks/bench_store_postgres.py [--runs N] [--events E] [--batch B] [--repeat R] [--steps S] [--url URL]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from timing import timed  # noqa: E402

from smdl.store import open_store  # noqa: E402


def batches(runs: int, events: int, batch: int) -> list[list[str]]:
    """The lines robots would send, run by run, cut into batches of ``batch`` lines."""
    lines = []
    for run in range(runs):
        run_id = f"bench-{run:04d}"
        lines.append(json.dumps({"event": "started", "seq": 0, "stamp": 1000.0 + run, "run_id": run_id,
                                 "sm_id": "bench", "initial": "A", "transitions": [["A", "go", "B"]]}))
        for seq in range(1, events):
            lines.append(json.dumps({"event": "transition", "seq": seq, "stamp": 1000.0 + run + seq / 1e3,
                                     "run_id": run_id, "state": "AB"[seq % 2], "outcome": "go",
                                     "target": "BA"[seq % 2], "duration_s": 0.001, "userdata": {"n": seq}}))
    return [lines[start:start + batch] for start in range(0, len(lines), batch)]


def ingest_all(url: str, cut: list[list[str]]) -> tuple[float, float]:
    """Seconds to ingest every batch into a fresh store at ``url``, then again (all duplicates)."""
    with open_store(url) as store:
        first = timed(lambda: [store.ingest(batch, "bench") for batch in cut])
        again = timed(lambda: [store.ingest(batch, "bench") for batch in cut])
        stored = sum(len(store.events(row.run_id)) for row in store.runs())
    expected = sum(len(batch) for batch in cut)
    if stored != expected:
        raise SystemExit(f"{url}: {stored} events stored, {expected} sent")
    return first, again


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--events", type=int, default=200)
    parser.add_argument("--batch", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--url", help="an empty PostgreSQL database to use (default: a throwaway cluster)")
    args = parser.parse_args()
    cut = batches(args.runs, args.events, args.batch)
    total = sum(len(batch) for batch in cut)
    cluster = None
    if args.url is None:
        from store_support.postgres import Cluster, why_not

        reason = why_not()
        if reason is not None:
            raise SystemExit(f"no PostgreSQL: {reason}")
        cluster = Cluster()
        cluster.start()
    try:
        results: dict[str, list[tuple[float, float]]] = {"sqlite": [], "postgresql": []}
        with tempfile.TemporaryDirectory() as tmp:
            for round_number in range(args.repeat):
                results["sqlite"].append(ingest_all(str(Path(tmp) / f"runs{round_number}.db"), cut))
                if cluster is not None:
                    url = cluster.url(cluster.new_database())
                else:
                    url = args.url
                    with open_store(url) as store:  # empty it: every round starts from nothing
                        store.conn.execute("TRUNCATE runs, events, checkpoints")
                results["postgresql"].append(ingest_all(url, cut))
            recorded = recorder(Path(tmp), cluster, args) if args.steps else {}
    finally:
        if cluster is not None:
            cluster.stop()
    print(f"{total:,} events ({args.runs} runs x {args.events}) in batches of {args.batch} "
          f"({len(cut)} ingest calls), best of {args.repeat}")
    best = {kind: (min(first for first, _ in rows), min(again for _, again in rows)) for kind, rows in results.items()}
    for kind, (first, again) in best.items():
        print(f"  {kind:<10} new: {total / first:>9,.0f} events/s   again (duplicates): {total / again:>9,.0f} events/s")
    print(f"  postgresql / sqlite, events/s: new {best['sqlite'][0] / best['postgresql'][0]:.2f}x, "
          f"again {best['sqlite'][1] / best['postgresql'][1]:.2f}x")
    if recorded:
        base = recorded["--events FILE"]
        print(f"smdl run, {args.steps:,} steps, whole processes, best of {args.repeat}:")
        for name, seconds in recorded.items():
            print(f"  {name:22s} {seconds:8.3f} s  {seconds / base:5.2f}x --events FILE")


def recorder(folder: Path, cluster, args) -> dict[str, float]:
    """Best seconds of ``smdl run`` with --events FILE, --store sqlite and --store postgresql, in turns."""
    from bench_store import SPEC, STATES, timed_run

    (folder / "spec.toml").write_text(SPEC)
    (folder / "bench_store_states.py").write_text(STATES)
    events, db = folder / "run.jsonl", folder / "run.db"

    def sqlite() -> float:
        db.unlink(missing_ok=True)
        return timed_run(folder, args.steps, "--store", f"sqlite:///{db}")

    def postgresql() -> float:
        url = cluster.url(cluster.new_database()) if cluster is not None else args.url
        return timed_run(folder, args.steps, "--store", url)

    variants = {"--events FILE": lambda: timed_run(folder, args.steps, "--events", str(events)),
                "--store sqlite": sqlite, "--store postgresql": postgresql}
    series: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.repeat):
        for name, variant in variants.items():
            series[name].append(variant())
    return {name: min(times) for name, times in series.items()}


if __name__ == "__main__":
    main()
