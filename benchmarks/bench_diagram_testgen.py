"""Benchmark: DOT text vs parsing the same spec, and the size of generated covering suites.

Run: python benchmarks/bench_diagram_testgen.py [--states 10000] [--testgen-states 1000]
         [--layout-states 100 300 1000] [--floor-timeout 60] [--scaling-states 1000 10000]

1. DOT text of a 10,000-state spec (intermediate graph + template), timed against
   ``tomli.loads`` of the same spec text in the same run (target: ratio <= 1).
2. SVG and PNG of big machines with the layout chosen by size, against plain
   ``dot -Tsvg`` on the DOT of the same machine drawn with ``--engine dot`` (the floor;
   stopped after ``--floor-timeout`` seconds, then the ratio is an upper bound).
   Targets: 100 states <= 0.1x the floor, 1,000 states under 10 s.
3. Test generation for 1,000-state specs: number of covering runs and their total
   length against the number of transitions (a lower bound on any covering suite;
   target <= 3x), and against the tighter bound that every run ends with exactly
   one transition into an outcome (so each of those needs a run of its own).
4. `generate tests` (covering runs, rendering, writing every file) of a random machine
   whose every state has a failure exit (about one short covering run per state), at
   ``--scaling-states`` (1,000 and 10,000 states): the ratio of the two, wall and CPU
   time. Target: <= 12x (linear = 10x).
"""

from __future__ import annotations

import argparse
import random
import tempfile
import time

from timing import best_of


def chain_spec(n: int) -> str:
    """ROPOD-shaped: states in a row, each with a retry, a back edge and a failure exit."""
    lines = ['sm_id = "chain"', "states = [" + ", ".join(f'"S{i}"' for i in range(n)) + "]", 'outcomes = ["DONE", "FAILED"]', "[state_descriptions]"]
    for i in range(n):
        nxt = f"S{i + 1}" if i + 1 < n else "DONE"
        lines += [f"[state_descriptions.S{i}]", 'state_module_name = "pkg.states"', f'state_class_name = "State{i % 7}"']
        if i == 0:
            lines.append("initial_state = true")
        lines += [f"[state_descriptions.S{i}.transitions]", f'succeeded = "{nxt}"', f'failed = "S{i}"', 'failed_after_retrying = "FAILED"']
        if i:
            lines.append(f'back = "S{i - 1}"')
        lines += [f"[state_descriptions.S{i}.arguments]", f"timeout_s = {i % 50}.0", f'topic = "/robot/s{i}"']
    return "\n".join(lines) + "\n"


def sparse_exit_spec(n: int, seed: int = 7) -> str:
    """A random machine: three transitions between states each, exits from 2% of the states."""
    rng = random.Random(seed)
    lines = ['sm_id = "sparse"', "states = [" + ", ".join(f'"S{i}"' for i in range(n)) + "]", 'outcomes = ["DONE", "FAILED"]', "[state_descriptions]"]
    for i in range(n):
        lines += [f"[state_descriptions.S{i}]", 'state_module_name = "pkg.states"', 'state_class_name = "State"']
        if i == 0:
            lines.append("initial_state = true")
        lines += [f"[state_descriptions.S{i}.transitions]", f'next = "S{(i + 1) % n}"', f'jump = "S{rng.randrange(n)}"', f'retry = "S{i}"']
        if i % 50 == 49:
            lines.append(f'exit = "{rng.choice(["DONE", "FAILED"])}"')
    return "\n".join(lines) + "\n"


def exit_everywhere_spec(n: int, seed: int = 7) -> str:
    """A random machine: a next state, a random jump and a failure exit from every state."""
    rng = random.Random(seed)
    lines = ['sm_id = "exits"', "states = [" + ", ".join(f'"S{i}"' for i in range(n)) + "]", 'outcomes = ["DONE", "FAILED"]', "[state_descriptions]"]
    for i in range(n):
        lines += [f"[state_descriptions.S{i}]", 'state_module_name = "pkg.states"', 'state_class_name = "State"']
        if i == 0:
            lines.append("initial_state = true")
        lines += [f"[state_descriptions.S{i}.transitions]", f'next = "S{(i + 1) % n}"', f'jump = "S{rng.randrange(n)}"', 'failed = "FAILED"']
    return "\n".join(lines) + "\n"


def bench_dot(states: int, repeat: int) -> None:
    import tomli

    from smdl.generate.diagram import render_text
    from smdl.generate.diagram.compose import build
    from smdl.validate.pipeline import validate_text

    text = chain_spec(states)
    result = validate_text(text)
    assert result.errors == 0, result.diagnostics[:3]
    spec = result.spec
    render_text(build(spec, [result]), "dot")  # warm the template cache
    floor = best_of(repeat, lambda: tomli.loads(text))
    dot = best_of(repeat, lambda: render_text(build(spec, [result]), "dot"))
    mermaid = best_of(repeat, lambda: render_text(build(spec, [result]), "mermaid"))
    edges = len({(s, t) for s, _, t in spec.transitions()})
    print(f"DOT for {states} states, {edges} edges ({len(text) / 1e6:.1f} MB of TOML):")
    print(f"  tomli.loads (floor)   {floor * 1e3:8.1f} ms")
    print(f"  DOT text              {dot * 1e3:8.1f} ms   ratio {dot / floor:.2f}x (target <= 1x)")
    print(f"  Mermaid text          {mermaid * 1e3:8.1f} ms   ratio {mermaid / floor:.2f}x")


def _graphviz(dot_text: str, fmt: str, timeout: float):
    """Seconds for `dot -T<fmt>` on ``dot_text``, or None when it did not finish within ``timeout``."""
    import subprocess

    start = time.perf_counter()
    try:
        done = subprocess.run(["dot", f"-T{fmt}"], input=dot_text.encode(), capture_output=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return None
    assert done.returncode == 0, done.stderr.decode()[:500]
    return time.perf_counter() - start


def bench_layout(states: list, floor_timeout: float) -> None:
    from smdl.generate.diagram import render
    from smdl.generate.diagram.compose import build
    from smdl.generate.diagram.dot import render_dot
    from smdl.generate.diagram.layout import choose
    from smdl.validate.pipeline import validate_text

    print(f"SVG/PNG of big machines: layout chosen by size vs plain `dot -Tsvg` (floor, stopped after {floor_timeout:.0f} s)")
    for shape, make in (("chain", chain_spec), ("random", sparse_exit_spec)):
        for n in states:
            result = validate_text(make(n))
            graph = build(result.spec, [result])
            engine = choose(graph).name
            start = time.perf_counter()
            render(graph, "svg")
            svg = time.perf_counter() - start
            start = time.perf_counter()
            render(graph, "png")
            png = time.perf_counter() - start
            line = f"  {shape:6} {n:5d} states, {len(graph.edges):5d} edges: {engine:8}  svg {svg:6.2f} s  png {png:6.2f} s"
            if n <= 300:
                floor = _graphviz(render_dot(graph, "dot"), "svg", floor_timeout)
                if floor is None:
                    line += f"   plain dot > {floor_timeout:.0f} s: ratio < {svg / floor_timeout:.4f}x"
                else:
                    line += f"   plain dot {floor:6.2f} s: ratio {svg / floor:.4f}x"
            print(line + ("   (target <= 0.1x)" if n == 100 else "   (target < 10 s)" if n == 1000 else ""))


def bench_testgen(name: str, text: str) -> None:
    from smdl.generate.testgen.composed import plan
    from smdl.generate.testgen.paths import cover, lower_bounds
    from smdl.validate.pipeline import validate_text

    result = validate_text(text)
    assert result.errors == 0, result.diagnostics[:3]
    spec = result.spec
    start = time.perf_counter()
    runs = cover(spec)
    cover_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        files = plan(spec, folder + "/spec.toml", folder)
        plan_s = time.perf_counter() - start
    bounds = lower_bounds(spec)
    tight = max(bounds.values())
    size = sum(len(f.text) for f in files) / 1e6
    print(f"Test generation, {name}: {len(spec.descriptions)} states, {bounds['transitions']} transitions:")
    print(f"  covering runs         {len(runs.runs):8d}   total length {runs.length} steps")
    print(f"  vs transitions        {runs.length / bounds['transitions']:8.2f}x  (bound: {bounds['transitions']} steps; target <= 3x)")
    print(f"  vs one-run-per-exit   {runs.length / tight:8.2f}x  (bound: {tight} steps)")
    print(f"  time                  {cover_s * 1e3:8.1f} ms cover, {plan_s * 1e3:.1f} ms all {len(files)} files ({size:.1f} MB)")


def bench_testgen_scaling(sizes: list) -> None:
    from timing import timed

    from smdl.generate.testgen.composed import plan
    from smdl.generate.testgen.files import write
    from smdl.validate.pipeline import validate_text

    print(f"generate tests of a machine with an exit from every state: plan and write every file ({' vs '.join(map(str, sizes))} states)")
    walls, cpus = [], []
    for n in sizes:
        spec = validate_text(exit_everywhere_spec(n)).spec
        with tempfile.TemporaryDirectory() as folder:
            cpu = [0.0]

            def generate(spec=spec, folder=folder, cpu=cpu):
                start = time.process_time()
                write(plan(spec, folder + "/spec.toml", folder + "/tests"))
                cpu[0] = time.process_time() - start

            walls.append(timed(generate))
            cpus.append(cpu[0])
        print(f"  {n:6d} states: {walls[-1]:7.2f} s wall, {cpus[-1]:7.2f} s CPU")
    if len(sizes) == 2:
        print(f"  RATIO {sizes[1]} vs {sizes[0]} states: {walls[1] / walls[0]:.2f}x wall, {cpus[1] / cpus[0]:.2f}x CPU   "
              f"(target <= {12 * sizes[1] / sizes[0] / 10:.0f}x; linear = {sizes[1] / sizes[0]:.0f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10_000)
    parser.add_argument("--testgen-states", type=int, default=1_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--layout-states", type=int, nargs="*", default=[60, 100, 300, 1000])
    parser.add_argument("--floor-timeout", type=float, default=60.0)
    parser.add_argument("--scaling-states", type=int, nargs="*", default=[1_000, 10_000])
    args = parser.parse_args()
    bench_dot(args.states, args.repeat)
    print()
    if args.layout_states:
        bench_layout(args.layout_states, args.floor_timeout)
        print()
    bench_testgen("ROPOD-shaped chain (retry, back edge, failure exit per state)", chain_spec(args.testgen_states))
    print()
    bench_testgen("random, exits from 2% of states", sparse_exit_spec(args.testgen_states))
    if args.scaling_states:
        print()
        bench_testgen_scaling(args.scaling_states)


if __name__ == "__main__":
    main()
