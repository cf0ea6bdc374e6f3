"""Benchmark of `smdl validate --source`: the 44 ROPOD specs with and without reading the classes.

    python benchmarks/bench_source.py [--quick]

Both runs happen in this process, back to back, so the ratio is against a floor
measured in the same run. Each run is a fresh `collect` (a fresh source project: the
modules are parsed again), in-process and as a command (`smdl validate`, cold start).
Target (issue #8): with `--source` within 2x of without. Needs ../shared/corpus.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from timing import best_of  # noqa: E402

from smdl.lint import Options, collect  # noqa: E402

CORPUS = ROOT.parent / "shared" / "corpus"
SPECS = CORPUS / "ropod_experiment_executor" / "config" / "experiment_definitions"
CODE = CORPUS / "code"


def in_process(repeat: int):
    plain = best_of(repeat, lambda: collect(Options([str(SPECS)])))
    source = best_of(repeat, lambda: collect(Options([str(SPECS)], source_roots=[str(CODE)])))
    return plain, source


def command(repeat: int):
    base = [sys.executable, "-m", "smdl", "validate", "--exit-zero", str(SPECS)]

    def call(args):
        return lambda: subprocess.run(args, capture_output=True, check=True)

    return best_of(repeat, call(base)), best_of(repeat, call([*base, "--source", str(CODE)]))


def main() -> int:
    if not SPECS.is_dir():
        print("the shared corpus (../shared/corpus) is not present; nothing to measure")
        return 0
    quick = "--quick" in sys.argv
    results, _, _ = collect(Options([str(SPECS)], source_roots=[str(CODE)]))
    print(f"{len(results)} specs, {sum(len(r.diagnostics) for r in results)} findings with --source")
    for label, (plain, source) in (("in process", in_process(5 if quick else 20)), ("command", command(3 if quick else 7))):
        print(f"{label:>10}: without --source {plain * 1000:8.1f} ms, with {source * 1000:8.1f} ms, ratio {source / plain:.2f}x (target <= 2x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
