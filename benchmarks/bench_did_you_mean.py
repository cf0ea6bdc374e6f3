"""Benchmark of "did you mean" at scale: validate time as a ratio of `tomli.loads` of the same spec.

    python benchmarks/bench_did_you_mean.py [--quick]

Cases (generated, seeded):
- one typo among N states (`S50001_TYPO` among `S0` ... `S99999`): the hint must name
  `S50001`, and the run must cost about what a clean run costs;
- a chain of N states, each with one misspelt transition target (N findings, each
  with a hint): the run must stay near linear in N;
- N listed names each misspelt against its description (N paired SM104 findings).

Printed: seconds of `tomli.loads`, seconds of `validate_text`, their ratio, and the
ratio between sizes (a linear run grows like the sizes do). This machine is noisy:
read the ratios, not the absolute times.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import tomli  # noqa: E402
from timing import best_of  # noqa: E402

from smdl.validate.pipeline import validate_text  # noqa: E402


def _state(lines, state, transitions, initial=False):
    lines += [f"[state_descriptions.{state}]", 'state_module_name = "robot.states"', 'state_class_name = "Step"']
    if initial:
        lines.append("initial_state = true")
    lines.append(f"[state_descriptions.{state}.transitions]")
    lines += [f'{outcome} = "{target}"' for outcome, target in transitions]


def _header(names, listed=None):
    listed = names if listed is None else listed
    return ['sm_id = "bench"', "states = [" + ", ".join(f'"{s}"' for s in listed) + "]", 'outcomes = ["DONE", "FAILED"]']


def one_typo(n: int, typo: bool = True) -> str:
    """A chain ``S0 -> S1 -> ... -> DONE``; one transition leads to ``S{n//2+1}_TYPO``."""
    names = [f"S{i}" for i in range(n)]
    lines = _header(names)
    for i, state in enumerate(names):
        nxt = names[i + 1] if i + 1 < n else "DONE"
        transitions = [("succeeded", nxt), ("failed", "FAILED")]
        if i == n // 2:
            transitions.append(("replan", f"{names[i + 1]}_TYPO" if typo else names[i + 1]))
        _state(lines, state, transitions, initial=i == 0)
    return "\n".join(lines) + "\n"


def _misspell(word: str, rng: random.Random) -> str:
    i = rng.randrange(1, len(word) - 1)
    kind = rng.randrange(3)
    if kind == 0:  # swap two neighbours
        return word[:i] + word[i + 1] + word[i] + word[i + 2 :]
    if kind == 1:  # drop one
        return word[:i] + word[i + 1 :]
    return word[:i] + "X" + word[i:]  # insert one


def typo_chain(n: int, seed: int = 3) -> str:
    """A chain of ``n`` states; each also has one transition to a misspelt neighbour."""
    rng = random.Random(seed)
    names = [f"STEP_{i:05d}_MOVE" for i in range(n)]
    lines = _header(names)
    for i, state in enumerate(names):
        nxt = names[i + 1] if i + 1 < n else "DONE"
        wrong = _misspell(names[rng.randrange(n)], rng)
        _state(lines, state, [("succeeded", nxt), ("retry", wrong), ("failed", "FAILED")], initial=i == 0)
    return "\n".join(lines) + "\n"


def listed_typos(n: int, seed: int = 5) -> str:
    """``n`` described states whose names in `states` are each misspelt."""
    rng = random.Random(seed)
    names = [f"STEP_{i:05d}_MOVE" for i in range(n)]
    lines = _header(names, [_misspell(s, rng) for s in names])
    for i, state in enumerate(names):
        nxt = names[i + 1] if i + 1 < n else "DONE"
        _state(lines, state, [("succeeded", nxt), ("failed", "FAILED")], initial=i == 0)
    return "\n".join(lines) + "\n"


def measure(label: str, text: str, repeat: int):
    floor = best_of(repeat, lambda: tomli.loads(text))
    result = {}
    run = best_of(repeat, lambda: result.setdefault("r", validate_text(text)))
    diagnostics = validate_text(text).diagnostics
    print(f"{label:<34} tomli {floor:8.3f}s  validate {run:8.3f}s  ratio {run / floor:6.2f}  findings {len(diagnostics)}")
    return run, diagnostics


def main() -> None:
    quick = "--quick" in sys.argv
    repeat = 1 if quick else 3
    size = 20_000 if quick else 100_000
    measure(f"no typo, {size:,} states", one_typo(size, typo=False), repeat)
    _, found = measure(f"one typo, {size:,} states", one_typo(size), repeat)
    hint = [d.message for d in found if d.code == "SM101"]
    print(f"  hint: {hint[0] if hint else 'none'}")
    sizes = (1_000, 2_000) if quick else (2_000, 8_000)
    for make, what in ((typo_chain, "misspelt targets"), (listed_typos, "misspelt `states` entries")):
        times = []
        for n in sizes:
            run, found = measure(f"{what}, {n:,} states", make(n), repeat)
            hinted = sum("did you mean" in d.message or "misspelt?" in d.message for d in found)
            print(f"  findings that name what was meant: {hinted} of {len(found)}")
            times.append(run)
        print(f"  growth {sizes[1] / sizes[0]:.0f}x states -> {times[1] / times[0]:.1f}x time")


if __name__ == "__main__":
    main()
