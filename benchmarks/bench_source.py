"""Benchmark of `smdl validate --source`: the 44 ROPOD specs with and without reading the classes.

    python benchmarks/bench_source.py [--quick]

Both runs happen in this process, alternately, each after a full garbage collection
(the same collector state on both sides: `collect` pauses the collector itself on both),
so the ratio is against a floor measured in the same run under the same conditions. In
process there are two figures: "cold", where every run reads the source roots again
(`Project.forget()` first), and "warm", a later run of the same process, which reuses the
parsed modules of the run before (nothing changed on disk: `Project.reuse`). As a command
(`smdl validate`, cold start) every run is cold.
Target (issue #8): with `--source` within 2x of without. Needs ../shared/corpus.

The composed case is one root spec, written to a temporary folder, whose states each
run one of the ROPOD specs as a nested machine (twice over, so every machine is used
twice): `--source` then checks every leaf of every use. Its ratio is against the same
composed spec validated without `--source`, and against the flat specs with `--source`.
"""

from __future__ import annotations

import gc
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from smdl.lint import Options, collect  # noqa: E402

CORPUS = ROOT.parent / "shared" / "corpus"
SPECS = CORPUS / "ropod_experiment_executor" / "config" / "experiment_definitions"
CODE = CORPUS / "code"


def alternately(repeat: int, *calls):
    """The best time of each call, the calls run in turn, each after a full collection."""
    best = [float("inf")] * len(calls)
    for _ in range(repeat):
        for index, call in enumerate(calls):
            gc.collect()
            start = time.perf_counter()
            call()
            best[index] = min(best[index], time.perf_counter() - start)
    return best


def in_process(repeat: int):
    from smdl.source import Project

    def cold():
        getattr(Project, "forget", lambda: None)()  # (releases before reuse had nothing to forget)
        collect(Options([str(SPECS)], source_roots=[str(CODE)]))

    plain, source, warm = alternately(
        repeat,
        lambda: collect(Options([str(SPECS)])),
        cold,
        lambda: collect(Options([str(SPECS)], source_roots=[str(CODE)])),  # right after `cold`: reuses it
    )
    return plain, source, warm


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
        from smdl.source import Project

        def cold():
            getattr(Project, "forget", lambda: None)()
            collect(Options([root], source_roots=[str(CODE)]))

        plain, source = alternately(repeat, lambda: collect(Options([root])), cold)
        results, _, _ = collect(Options([root], source_roots=[str(CODE)]))
    return plain, source, results


def command(repeat: int):
    base = [sys.executable, "-m", "smdl", "validate", "--exit-zero", str(SPECS)]

    def call(args):
        return lambda: subprocess.run(args, capture_output=True, check=True)

    return alternately(repeat, call(base), call([*base, "--source", str(CODE)]))


def main() -> int:
    if not SPECS.is_dir():
        print("the shared corpus (../shared/corpus) is not present; nothing to measure")
        return 0
    quick = "--quick" in sys.argv
    results, _, _ = collect(Options([str(SPECS)], source_roots=[str(CODE)]))
    print(f"{len(results)} specs, {sum(len(r.diagnostics) for r in results)} findings with --source")
    plain, cold, warm = in_process(5 if quick else 20)
    flat = (plain, cold)
    print(f"in process: without --source {plain * 1000:8.1f} ms, with {cold * 1000:8.1f} ms cold, ratio {cold / plain:.2f}x "
          f"(target <= 2x); a later run of the process, reusing the parsed modules: {warm * 1000:8.1f} ms, ratio {warm / plain:.2f}x")
    plain, source = command(3 if quick else 7)
    print(f"   command: without --source {plain * 1000:8.1f} ms, with {source * 1000:8.1f} ms, ratio {source / plain:.2f}x (target <= 2x)")
    plain, source, results = composed(5 if quick else 20)
    found = sum(len(r.diagnostics) for r in results)
    print(f"  composed: one root using each spec twice ({len(results)} files, {found} findings with --source)")
    print(f"  composed: without --source {plain * 1000:8.1f} ms, with {source * 1000:8.1f} ms, ratio {source / plain:.2f}x (target <= 2x); "
          f"with --source vs the flat specs with --source {source / flat[1]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
