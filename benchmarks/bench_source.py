"""Benchmark of `smdl validate --source`: the 44 ROPOD specs with and without reading the classes.

    python benchmarks/bench_source.py [--quick]

Both runs happen in this process, back to back, so the ratio is against a floor
measured in the same run. Each run is a fresh `collect` (a fresh source project: the
modules are parsed again), in-process and as a command (`smdl validate`, cold start).
Target (issue #8): with `--source` within 2x of without. Needs ../shared/corpus.

The composed case is one root spec, written to a temporary folder, whose states each
run one of the ROPOD specs as a nested machine (twice over, so every machine is used
twice): `--source` then checks every leaf of every use. Its ratio is against the same
composed spec validated without `--source`, and against the flat specs with `--source`.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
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


def composed_root(folder: Path) -> Path:
    """A root spec chaining every `*.toml` ROPOD spec as a nested machine, each used twice."""
    import tomli

    specs = sorted(SPECS.rglob("*.toml"))
    uses = [(f"USE_{n}", spec) for n, spec in enumerate(specs * 2)]
    lines = ['sm_id = "all_ropod"', f"states = [{', '.join(repr(u) for u, _ in uses)}]".replace("'", '"'),
             'outcomes = ["DONE"]']
    for index, (use, spec) in enumerate(uses):
        outcomes = tomli.loads(spec.read_text(encoding="utf-8"))["outcomes"]
        after = uses[index + 1][0] if index + 1 < len(uses) else "DONE"
        transitions = ", ".join(f'{o} = "{after}"' for o in outcomes)
        lines += [f"[state_descriptions.{use}]", f'machine = "{spec.as_posix()}"', f"transitions = {{ {transitions} }}"]
        if index == 0:
            lines.append("initial_state = true")
    root = folder / "all_ropod.toml"
    root.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return root


def composed(repeat: int):
    with tempfile.TemporaryDirectory() as folder:
        root = str(composed_root(Path(folder)))
        plain = best_of(repeat, lambda: collect(Options([root])))
        source = best_of(repeat, lambda: collect(Options([root], source_roots=[str(CODE)])))
        results, _, _ = collect(Options([root], source_roots=[str(CODE)]))
    return plain, source, results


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
    flat = in_process(5 if quick else 20)
    for label, (plain, source) in (("in process", flat), ("command", command(3 if quick else 7))):
        print(f"{label:>10}: without --source {plain * 1000:8.1f} ms, with {source * 1000:8.1f} ms, ratio {source / plain:.2f}x (target <= 2x)")
    plain, source, results = composed(5 if quick else 20)
    found = sum(len(r.diagnostics) for r in results)
    print(f"  composed: one root using each spec twice ({len(results)} files, {found} findings with --source)")
    print(f"  composed: without --source {plain * 1000:8.1f} ms, with {source * 1000:8.1f} ms, ratio {source / plain:.2f}x (target <= 2x); "
          f"with --source vs the flat specs with --source {source / flat[1]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
