"""Benchmark of `smdl validate`: stage times and ratios against floors measured in the same run.

    python benchmarks/bench_validate.py [--quick]

Specs of 10, 1,000, 10,000 and 100,000 states (3-4 transitions each) are generated
reproducibly (seeded). This machine is noisy: read the ratios, not the absolute times.
Floors and smdl are timed alike (`timing.py`): the garbage collector emptied, then paused
for each call, as smdl pauses it itself.
Targets: cold validate of the poster example <= 3.5x `python -c pass` (issue #7; 5x in
issue #2); validate of a valid 10,000-state spec <= 2x `tomli.loads`; the same spec with
one finding <= 2x `tomli.loads` (issue #7); 100,000 vs 10,000 states <= 12x.
"""

from __future__ import annotations

import os
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import tomli  # noqa: E402
from timing import best_of, interleaved  # noqa: E402

from smdl import checks  # noqa: E402
from smdl.language import model, parse, schema  # noqa: E402
from smdl.language.dialects.toml import TOML  # noqa: E402
from smdl.language.index import build as build_index  # noqa: E402
from smdl.report import Summary, formatter  # noqa: E402
from smdl.validate.pipeline import FileResult, locate, validate_text  # noqa: E402

SIZES = (10, 1_000, 10_000, 100_000)


def make_spec(n: int, seed: int = 7, defect: str = "") -> str:
    """A valid machine of ``n`` states: a chain with retries, skips and back-edges."""
    rng = random.Random(seed)
    names = [f"STATE_{i}" for i in range(n)]
    lines = [f'sm_id = "bench_{n}"', "states = [" + ", ".join(f'"{s}"' for s in names) + "]", 'outcomes = ["DONE", "FAILED"]', "", "[arguments]", "timeout_s = 30.0", ""]
    for i, state in enumerate(names):
        nxt = names[i + 1] if i + 1 < n else "DONE"
        lines += [f"[state_descriptions.{state}]", 'state_module_name = "robot_states.navigation"', 'state_class_name = "GoTo"']
        if i == 0:
            lines.append("initial_state = true")
        lines += [f"[state_descriptions.{state}.transitions]", f'succeeded = "{nxt}"', f'failed = "{state}"', 'failed_after_retrying = "FAILED"']
        if rng.random() < 0.5 and i > 0:
            lines.append(f'replan = "{names[rng.randrange(i)]}"')
        lines += [f"[state_descriptions.{state}.arguments]", f"number_of_retries = {rng.randint(1, 5)}", ""]
    text = "\n".join(lines) + "\n"
    if defect == "one":  # an undefined self-loop target: one finding (SM101)
        text = text.replace('failed = "STATE_1"', 'failed = "STATE_1X"', 1)
    elif defect == "cascade":  # the chain cut after its first state: SM101, and SM106 for every other state
        text = text.replace('succeeded = "STATE_1"', 'succeeded = "STATE_1X"', 1)
    return text


def best(fn, repeat: int) -> float:
    return best_of(repeat, fn)


def cold(args, repeat: int) -> float:
    """Median wall time of ``args`` in a fresh process, bytecode present (as after ``pip install``).

    Every command measured here, the ``python -c pass`` floor included, runs under the same
    environment: ``PYTHONDONTWRITEBYTECODE`` removed (any value, even "0", turns writing off
    for one side only when set by hand), and one untimed run first writes the bytecode.
    """
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, check=False)
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, check=False)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def stages(text: str, repeat: int) -> dict:
    """Time each stage of the pipeline on ``text``."""
    out = {}
    out["parse"] = best(lambda: parse.parse(text), repeat)
    document, _ = parse.parse(text)
    schema.is_valid(document)  # compile the fast validator outside the timing
    out["schema"] = best(lambda: schema.check(document), repeat)
    diagnostics = schema.check(document)
    out["model"] = best(lambda: model.build(document, diagnostics), repeat)
    spec = model.build(document, diagnostics)
    out["checks"] = best(lambda: checks.run(spec), repeat)
    out["full index (many findings)"] = best(lambda: build_index(text), max(1, repeat // 2))
    key = ("state_descriptions", f"STATE_{len(spec.states) - 1}", "transitions", "failed")
    out["locate one key (targeted)"] = best(lambda: TOML.locator(text, document).span(key, "value"), repeat)
    findings = checks.run(spec)
    result = FileResult("spec.toml", locate(findings, text, TOML, document), spec)
    out["report"] = best(lambda: formatter("text")([result], Summary([result], []), False), repeat)
    out["whole validate"] = best(lambda: validate_text(text, "spec.toml"), repeat)
    return out


def peak_memory_mb(path: str) -> float:
    code = (
        "import resource, sys; sys.path.insert(0, sys.argv[2]);"
        "from smdl.validate.pipeline import validate_path; validate_path(sys.argv[1]);"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code, path, str(ROOT)], capture_output=True, text=True, check=True)
    return int(out.stdout.strip()) / 1024


def main(argv=None) -> int:
    quick = "--quick" in (argv or sys.argv[1:])
    repeat = 3 if quick else 5
    python = sys.executable
    smdl_cmd = [python, "-m", "smdl"] if not (Path(python).parent / "smdl").exists() else [str(Path(python).parent / "smdl")]
    poster = str(ROOT / "examples" / "pick_and_place.toml")

    print("== start-up (median of cold runs)")
    floor = cold([python, "-c", "pass"], 15)
    validate_cold = cold([*smdl_cmd, "validate", poster], 15)
    validate_json = cold([*smdl_cmd, "validate", "--format", "json", poster], 15)
    print(f"python -c pass                        {floor * 1000:8.1f} ms   1.00x")
    print(f"smdl validate poster (fast path)      {validate_cold * 1000:8.1f} ms   {validate_cold / floor:5.2f}x   target <= 3.5x")
    print(f"smdl validate --format json (click)   {validate_json * 1000:8.1f} ms   {validate_json / floor:5.2f}x")
    for module in ("tomli", "click", "fastjsonschema", "jsonschema", "networkx"):
        t = cold([python, "-c", f"import {module}"], 9)
        print(f"python -c 'import {module}'{'':{max(0, 12 - len(module))}}          {t * 1000:8.1f} ms   {t / floor:5.2f}x")

    timings = {}
    floors = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in SIZES if not quick else SIZES[:3]:
            text = make_spec(n)
            path = os.path.join(tmp, f"spec_{n}.toml")
            Path(path).write_text(text)
            reps = repeat if n <= 10_000 else max(1, repeat // 2)
            floor_tomli = best(lambda text=text: tomli.loads(text), reps)
            result = stages(text, reps)
            timings[n] = result["whole validate"]
            floors[n] = floor_tomli
            print(f"\n== {n:,} states ({len(text) / 1e6:.2f} MB), tomli.loads {floor_tomli * 1000:.1f} ms")
            for stage, seconds in result.items():
                print(f"  {stage:<26}{seconds * 1000:10.1f} ms   {seconds / floor_tomli:6.2f}x tomli")
            print(f"  peak memory (whole process) {peak_memory_mb(path):8.1f} MB")
            assert not validate_text(text).diagnostics, "benchmark spec must be valid"
            if n == 10_000:
                print(f"  RATIO validate / tomli.loads: {result['whole validate'] / floor_tomli:.2f}x   target <= 2x")
                for defect, label in (("one", "one finding"), ("cascade", "one typo, 10,000 findings")):
                    bad = make_spec(n, defect=defect)
                    found = len(validate_text(bad).diagnostics)
                    floor_bad, bad_time = interleaved(reps, lambda bad=bad: tomli.loads(bad), lambda bad=bad: validate_text(bad))
                    target = "   target <= 2x" if defect == "one" else ""
                    print(f"  RATIO {label} ({found} reported) / tomli.loads: {bad_time / floor_bad:.2f}x{target}")
    if 100_000 in timings:
        print(f"\nRATIO 100,000 vs 10,000 states: {timings[100_000] / timings[10_000]:.2f}x   target <= 12x (linear = 10x)")
        print(f"      (the floor, tomli.loads, scales {floors[100_000] / floors[10_000]:.2f}x over the same sizes)")
    print(f"(max RSS of this benchmark process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
