"""Benchmark of reading legacy YAML specs: `smdl validate` of a YAML spec against PyYAML's own loaders.

    python benchmarks/bench_yaml.py [--quick]

A valid 1,000-state spec in mas_execution_manager's list-of-wrappers form (3-4
transitions and one argument per state) is generated reproducibly (seeded), plus the
same spec with one undefined target (so the locator runs). Floors measured in the same
run: `yaml.safe_load` (pure Python, the default) and `yaml.load(Loader=CSafeLoader)`
(libyaml, what smdl uses when the machine has it). Target (issue 10): validate <= 2x
`yaml.safe_load`. The floors and smdl are timed in turn and alike (`timing.py`: the
garbage collector emptied, then paused for each call, as smdl pauses it itself). Read the
ratios, not the absolute times: this machine is noisy.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import yaml  # noqa: E402
from timing import interleaved  # noqa: E402

from smdl.language.dialects.yaml_load import C_LOADER, LOADER  # noqa: E402
from smdl.validate.pipeline import validate_text  # noqa: E402


def make_spec(n: int, seed: int = 7, defect: bool = False) -> str:
    rng = random.Random(seed)
    names = [f"STATE_{i}" for i in range(n)]
    lines = [f"sm_id: bench_{n}", "states: [" + ", ".join(names) + "]", "outcomes: [DONE, FAILED]", "state_descriptions:"]
    for i, state in enumerate(names):
        nxt = names[i + 1] if i + 1 < n else "DONE"
        transitions = [("succeeded", nxt), ("failed", state), ("failed_after_retrying", "FAILED")]
        if rng.random() < 0.5 and i > 0:
            transitions.append(("replan", names[rng.randrange(i)]))
        lines += ["    - state:", f"        name: {state}", "        state_module_name: robot_states.navigation",
                  "        state_class_name: GoTo", "        transitions:"]
        for outcome, target in transitions:
            lines += ["            - transition:", f"                name: {outcome}", f"                state: {target}"]
        lines += ["        arguments:", "            - argument:", "                name: number_of_retries",
                  f"                value: {rng.randint(1, 5)}"]
    text = "\n".join(lines) + "\n"
    if defect:
        text = text.replace("state: STATE_1\n", "state: STATE_1X\n", 1)
    return text


def main(argv) -> int:
    repeat = 3 if "--quick" in argv else 7
    n = 1_000
    valid, broken = make_spec(n), make_spec(n, defect=True)
    assert validate_text(valid, "bench.yaml").diagnostics == []
    assert "SM101" in [d.code for d in validate_text(broken, "bench.yaml").diagnostics]
    calls = [lambda: yaml.load(valid, Loader=yaml.SafeLoader), lambda: yaml.compose(valid, Loader=LOADER),
             lambda: validate_text(valid, "bench.yaml"), lambda: validate_text(broken, "bench.yaml")]
    if C_LOADER:
        calls.append(lambda: yaml.load(valid, Loader=LOADER))
    times = interleaved(repeat, *calls)  # one garbage-collector policy for the floors and smdl
    floor_py, compose, clean, findings = times[:4]
    floor_c = times[4] if C_LOADER else None
    print(f"{n:,}-state YAML spec, {len(valid) / 1024:.0f} KiB; libyaml {'used' if C_LOADER else 'NOT available'}")
    print(f"  yaml.safe_load (floor)         {floor_py * 1000:8.1f} ms")
    if floor_c is not None:
        print(f"  yaml.load(CSafeLoader)         {floor_c * 1000:8.1f} ms")
    print(f"  yaml.compose (smdl's loader)   {compose * 1000:8.1f} ms")
    print(f"  smdl validate, valid           {clean * 1000:8.1f} ms   {clean / floor_py:5.2f}x safe_load" +
          (f"   {clean / floor_c:5.2f}x CSafeLoader" if floor_c else ""))
    print(f"  smdl validate, SM101 + SM106s      {findings * 1000:8.1f} ms   {findings / floor_py:5.2f}x safe_load" +
          (f"   {findings / floor_c:5.2f}x CSafeLoader" if floor_c else ""))
    goal = clean / floor_py <= 2.0
    print(f"goal validate <= 2x yaml.safe_load: {'met' if goal else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
