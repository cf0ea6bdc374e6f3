"""Benchmark of validating composed specs, with ratios against floors measured in the same run.

    python benchmarks/bench_compose.py [--quick] [--baseline REF]

1. A composed machine of 10,000 leaf states spread over 100 files (a root whose 100
   states each run the root machine of one file of 100 states, with parameters) is
   validated from disk, compared with `tomli.loads` of the same 101 texts.
   Target: <= 2.5x. The same again with `extends`: each file's root machine extends a
   `[machines.base]` of the same file holding the 100 states, and changes a parameter's
   default, one state's arguments and another's transition. Target: <= 2.5x. And with
   one shared parent: the 100 files each extend `base.toml` (100 states) and set two
   arguments of every state (102 files; less text for as many resolved states).
   Floor and validation are timed in turn and alike (`timing.py`: the garbage collector
   emptied, then paused for each call, as smdl pauses it itself).
   Then each composed case again, with this checkout and with REF (below) in turn, each in
   its own process, by CPU time (`time.process_time`: another job's load on the shared
   cores moves the wall clock of both sides by a different amount), each ratio against
   `tomli.loads` timed alike in the same process.
2. A flat spec of 10,000 states is validated by this checkout and by REF (default
   `main`, exported with `git archive` into a temporary folder and run in a
   subprocess), each timed the same way. Target: this checkout <= 1.05x REF.
This machine is noisy: read the ratios, not the absolute times.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import tomli  # noqa: E402
from bench_validate import make_spec  # noqa: E402
from timing import interleaved  # noqa: E402

FILES = 100
STATES = 100


def sub_machine(index: int) -> str:
    """One file: a chain of STATES leaf states with retries, using its two parameters."""
    lines = [f'sm_id = "part_{index}"', "states = [" + ", ".join(f'"S{i}"' for i in range(STATES)) + "]",
             'outcomes = ["DONE", "FAILED"]', "", "[parameters]", 'surface = "table"', "retries = 3", ""]
    for i in range(STATES):
        nxt = f"S{i + 1}" if i + 1 < STATES else "DONE"
        lines += [f"[state_descriptions.S{i}]", 'state_module_name = "robot_states.manipulation"', 'state_class_name = "Pick"']
        if i == 0:
            lines.append("initial_state = true")
        lines.append(f'transitions = {{ succeeded = "{nxt}", failed = "S{i}", failed_after_retrying = "FAILED" }}')
        lines.append('arguments = { surface = { param = "surface" }, number_of_retries = { param = "retries" } }')
        lines.append("")
    return "\n".join(lines)


def extending_machine(index: int) -> str:
    """One file of the `extends` case: its STATES states in `[machines.base]`, the root machine extending it."""
    base = sub_machine(index).replace(f'sm_id = "part_{index}"', "[machines.base]", 1)
    base = base.replace("[parameters]", "[machines.base.parameters]").replace("[state_descriptions.", "[machines.base.state_descriptions.")
    child = [f'sm_id = "part_{index}"', 'extends = "#base"', "", "[parameters]", "retries = 2", "",
             "[state_descriptions.S0]", 'arguments = { timeout_s = 5.0 }', "",
             f"[state_descriptions.S{STATES - 1}]", f'transitions = {{ failed = "S{STATES - 2}" }}', ""]
    return "\n".join(child) + "\n" + base


def shared_parent() -> str:
    """The parent of the shared-parent case: one file's STATES states (its sm_id is `base`)."""
    return sub_machine(0).replace('sm_id = "part_0"', 'sm_id = "base"', 1)


def extending_child(index: int) -> str:
    """One file of the shared-parent case: it extends `base.toml` and sets two arguments of every state."""
    lines = [f'sm_id = "part_{index}"', 'extends = "base.toml"', "", "[parameters]", "retries = 2", ""]
    for i in range(STATES):
        lines += [f"[state_descriptions.S{i}]", f'arguments = {{ speed = {i % 7}.5, surface = {{ param = "surface" }} }}', ""]
    return "\n".join(lines)


def root_machine() -> str:
    lines = ['sm_id = "composed"', "states = [" + ", ".join(f'"USE_{i}"' for i in range(FILES)) + "]",
             'outcomes = ["DONE", "FAILED"]', ""]
    for i in range(FILES):
        nxt = f"USE_{i + 1}" if i + 1 < FILES else "DONE"
        lines += [f"[state_descriptions.USE_{i}]", f'machine = "parts/part_{i}.toml"']
        if i == 0:
            lines.append("initial_state = true")
        lines += [f'transitions = {{ DONE = "{nxt}", FAILED = "FAILED" }}', f'arguments = {{ surface = "shelf_{i}" }}', ""]
    return "\n".join(lines)


def write_composed(folder: Path, part=sub_machine, parent=None) -> list:
    (folder / "parts").mkdir(parents=True, exist_ok=True)
    texts = [root_machine()]
    (folder / "root.toml").write_text(texts[0], encoding="utf-8")
    if parent is not None:
        texts.append(parent())
        (folder / "parts" / "base.toml").write_text(texts[-1], encoding="utf-8")
    for i in range(FILES):
        text = part(i)
        (folder / "parts" / f"part_{i}.toml").write_text(text, encoding="utf-8")
        texts.append(text)
    return texts


_FLAT_TIMER = """
import sys, time
sys.path.insert(0, sys.argv[1])
from smdl.validate.pipeline import validate_text
text = open(sys.argv[2], encoding="utf-8").read()
times = []
for _ in range(int(sys.argv[3])):
    start = time.perf_counter()
    result = validate_text(text, "flat.toml")
    times.append(time.perf_counter() - start)
    assert not result.diagnostics
print(min(times))
"""


_COMPOSED_TIMER = """
import gc, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import tomli
from smdl.compose import validate
folder = Path(sys.argv[2])
texts = [p.read_text(encoding="utf-8") for p in sorted(folder.rglob("*.toml"))]

def cpu(fn):
    gc.collect()
    gc.disable()
    try:
        start = time.process_time()
        fn()
        return time.process_time() - start
    finally:
        gc.enable()

floors, times = [], []
for _ in range(int(sys.argv[3])):
    floors.append(cpu(lambda: [tomli.loads(t) for t in texts]))
    times.append(cpu(lambda: validate(str(folder / "root.toml"))))
print(min(times) / min(floors))
"""


def composed_ratio(tree: Path, folder: Path, repeat: int) -> float:
    """Validation of ``folder/root.toml`` by the smdl of ``tree`` over `tomli.loads` of its files, by CPU time."""
    done = subprocess.run([sys.executable, "-c", _COMPOSED_TIMER, str(tree), str(folder), str(repeat)], capture_output=True, text=True, check=True)
    return float(done.stdout.strip())


def flat_time(tree: Path, spec: Path, repeat: int) -> float:
    done = subprocess.run([sys.executable, "-c", _FLAT_TIMER, str(tree), str(spec), str(repeat)], capture_output=True, text=True, check=True)
    return float(done.stdout.strip())


def export(ref: str, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "smdl", "schemas", "templates"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def main(argv=None) -> int:
    argv = list(argv if argv is not None else sys.argv[1:])
    quick = "--quick" in argv
    ref = argv[argv.index("--baseline") + 1] if "--baseline" in argv else "main"
    repeat = 3 if quick else 7
    from smdl.compose import validate

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cases = (("composed", sub_machine, None), ("with extends", extending_machine, None),
                 ("extending one shared parent", extending_child, shared_parent))
        for label, part, parent in cases:
            where = folder / label.replace(" ", "_")
            texts = write_composed(where, part, parent)
            results = validate(str(where / "root.toml"))
            assert len(results) == len(texts) and not any(r.diagnostics for r in results), f"the {label} machine must be clean"
            leaves = sum(1 for m in results[0].spec.walk() for s in m.descriptions.values() if s.kind == "leaf")
            assert leaves == FILES * STATES
            floor, composed = interleaved(repeat, lambda texts=texts: [tomli.loads(t) for t in texts],
                                          lambda where=where: validate(str(where / "root.toml")))
            print(f"{label}: {leaves} leaf states in {len(texts)} files: validate {composed * 1000:.1f} ms, "
                  f"tomli.loads {floor * 1000:.1f} ms, ratio {composed / floor:.2f}x (target <= 2.5x)")

        base = export(ref, folder / "baseline")
        rounds = 2 if quick else 3
        for label, _, _ in cases:
            where = folder / label.replace(" ", "_")
            ours, theirs = [], []
            for _ in range(rounds):
                theirs.append(composed_ratio(base, where, repeat + 4))
                ours.append(composed_ratio(ROOT, where, repeat + 4))
            print(f"{label}, CPU time: this checkout {min(ours):.2f}x-{max(ours):.2f}x, {ref} {min(theirs):.2f}x-{max(theirs):.2f}x "
                  f"(of tomli.loads; {rounds} rounds)")

        spec = folder / "flat.toml"
        spec.write_text(make_spec(10_000), encoding="utf-8")
        ours, theirs = [], []
        for _ in range(rounds):  # interleaved, so drift of the machine's load hits both alike
            theirs.append(flat_time(base, spec, repeat))
            ours.append(flat_time(ROOT, spec, repeat))
        mine, baseline = min(ours), min(theirs)
        print(f"flat: 10,000 states: this checkout {mine * 1000:.1f} ms, {ref} {baseline * 1000:.1f} ms, "
              f"ratio {mine / baseline:.3f}x (target <= 1.05x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
