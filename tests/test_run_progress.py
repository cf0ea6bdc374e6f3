"""The live progress line of ``smdl run``: flat lines unchanged, active paths of composed runs,
the same line from the runtime and a composed executor, fitting the terminal, and a real pty run."""

from __future__ import annotations

import io
import itertools
import types
from pathlib import Path

import pytest
from runtime_support.executors import build_executor
from runtime_support.trees import tree_states

import smdl.runtime.terminal as terminal
from smdl.cli.common import load_valid
from smdl.runtime import Machine
from smdl.runtime.progress import ActiveStates
from smdl.runtime.terminal import Progress, fit, shorten
from smdl.runtime.tree import TreeTable

ROOT = Path(__file__).resolve().parent.parent
COMPOSITION = ROOT / "examples" / "composition"
CLEAR = "\r\x1b[K"
MOVE, LOOK, DETECT = "MOVE_WHILE_SCANNING/MOVE", "MOVE_WHILE_SCANNING/SCAN/LOOK", "MOVE_WHILE_SCANNING/SCAN/DETECT"


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def clock(monkeypatch):
    """The progress clock made a counter: each reading is 0.5 s after the one before."""
    ticks = itertools.count()
    monkeypatch.setattr(terminal, "time", types.SimpleNamespace(monotonic=lambda: next(ticks) * 0.5))


def spec_of(name):
    return load_valid(str(COMPOSITION / name), None).spec


def lines(screen) -> list[str]:
    """What was drawn, one entry per redraw (the clearing at the end gives the last, empty one)."""
    return screen.getvalue().split(CLEAR)[1:]


def where(drawn) -> list[str]:
    """The states part of each drawn line, repeats of the same text dropped."""
    shown = [line[2:].rsplit("  ", 2)[0].rstrip() for line in drawn if line]
    return [text for index, text in enumerate(shown) if index == 0 or shown[index - 1] != text]


# -- flat machines: the same bytes as before composition ------------------------------------------


def test_flat_progress_lines_are_unchanged(clock):
    screen = Terminal()
    progress = Progress(screen, interval=3600)
    progress({"event": "started", "initial": "GO_TO_TABLE"})
    progress({"event": "transition", "state": "GO_TO_TABLE", "target": "PICK"})
    progress({"event": "feedback", "state": "PICK"})
    progress({"event": "transition", "state": "PICK", "target": None})
    progress.close()
    assert screen.getvalue() == (
        f"{CLEAR}> GO_TO_TABLE     0.5s  0 transition(s)"
        f"{CLEAR}> PICK     0.5s  1 transition(s)"
        f"{CLEAR}> PICK     1.0s  1 transition(s)"
        f"{CLEAR}> PICK     1.5s  1 transition(s)"
        f"{CLEAR}"
    )


def test_a_flat_table_is_shown_as_before():
    table = Machine(spec_of("pick.toml")).table  # a flat spec: a Table, no root
    assert Progress(Terminal(), table=table).tree is None


# -- composed machines: the active paths, from the events -----------------------------------------


def composed_run(spec, scripts, order=(), hold=(), executor=None):
    """Run ``spec`` on gated fakes with progress on a fake terminal; the drawn lines."""
    screen = Terminal()
    states = tree_states(spec, scripts, order, hold)
    if executor is None:
        machine = Machine(spec, states=states)
        progress = Progress(screen, interval=3600, table=machine.table, width=200)
        machine.run(on_event=progress)
    else:
        progress = executor.Progress(screen, interval=3600, table=executor.TABLE, width=200)
        executor.execute(on_event=progress, states=states)
    progress.close()
    return lines(screen)


FOUND = {LOOK: ["succeeded"], DETECT: ["found"], "PICK/LOOK_AT_SURFACE": ["succeeded"],
         "PICK/FIND_OBJECTS": ["succeeded"], "PICK/GRASP": ["succeeded"]}


def test_concurrent_branches_and_nested_machines_are_shown_by_path():
    drawn = composed_run(spec_of("move_while_scanning.toml"), FOUND, order=[LOOK, DETECT], hold=[MOVE])
    assert where(drawn) == [
        "MOVE_WHILE_SCANNING",
        "MOVE_WHILE_SCANNING{MOVE, SCAN}",  # entered; SCAN's first state is not known yet
        "MOVE_WHILE_SCANNING{MOVE, SCAN/LOOK}",
        "MOVE_WHILE_SCANNING{MOVE, SCAN/DETECT}",  # a leaf branch and a machine branch in its second state
        "MOVE_WHILE_SCANNING{MOVE, SCAN}",  # DETECT found the cup: SCAN is ending
        "MOVE_WHILE_SCANNING{MOVE}",  # the decision preempts MOVE
        "MOVE_WHILE_SCANNING",  # every branch has ended
        "PICK",
        "PICK/LOOK_AT_SURFACE",
        "PICK/FIND_OBJECTS",
        "PICK/GRASP",
        "PICK",
        "DONE",
    ]
    assert drawn[-2].endswith("  7 transition(s)")  # every step at every depth that went somewhere
    assert drawn[-1] == ""  # closed: the line is cleared for the summary


def test_the_executor_draws_the_same_lines_as_the_runtime(tmp_path):
    spec = spec_of("move_while_scanning.toml")
    executor = build_executor(spec, tmp_path)
    runtime = composed_run(spec, FOUND, order=[LOOK, DETECT], hold=[MOVE])
    assert where(composed_run(spec, FOUND, order=[LOOK, DETECT], hold=[MOVE], executor=executor)) == where(runtime)


def tree_of(name):
    return ActiveStates(TreeTable(spec_of(name)))


def feed(active, *events):
    for event in events:
        active.update(event)
    return active.text()


def test_events_in_order_give_the_active_paths():
    active = tree_of("move_while_scanning.toml")
    c = ["MOVE_WHILE_SCANNING"]
    assert feed(active, {"event": "started", "initial": "MOVE_WHILE_SCANNING"}) == "MOVE_WHILE_SCANNING"
    assert feed(active, {"event": "state_entered", "path": c, "kind": "concurrence"}) == "MOVE_WHILE_SCANNING{MOVE, SCAN}"
    # a machine branch starts in its initial state; its state_entered may come after the other branch's end
    assert feed(active, {"event": "transition", "path": [*c, "MOVE"], "target": None}) == "MOVE_WHILE_SCANNING{SCAN}"
    assert feed(active, {"event": "state_entered", "path": [*c, "SCAN"], "kind": "machine"}) == \
        "MOVE_WHILE_SCANNING{SCAN/LOOK}"
    assert feed(active, {"event": "transition", "path": [*c, "SCAN", "LOOK"], "target": "DETECT"}) == \
        "MOVE_WHILE_SCANNING{SCAN/DETECT}"
    assert feed(active, {"event": "feedback", "state": "DETECT"}) == "MOVE_WHILE_SCANNING{SCAN/DETECT}"
    assert feed(active, {"event": "state_exited", "path": [*c, "SCAN"], "result": "PREEMPTED"}) == \
        "MOVE_WHILE_SCANNING"
    assert feed(active, {"event": "state_exited", "path": c}, {"event": "transition", "path": c, "target": "FAILED"}) \
        == "FAILED"


def test_branches_are_shown_in_document_order_whatever_order_they_start_in():
    active = tree_of("move_while_scanning.toml")
    c = ["MOVE_WHILE_SCANNING"]
    feed(active, {"event": "started", "initial": c[0]}, {"event": "state_entered", "path": c, "kind": "concurrence"},
         {"event": "state_entered", "path": [*c, "SCAN"], "kind": "machine"})
    assert active.text() == "MOVE_WHILE_SCANNING{MOVE, SCAN/LOOK}"


def test_reentering_a_machine_starts_it_again_at_its_initial_state():
    active = tree_of("pick_and_place.toml")
    pick = ["PICK"]
    feed(active, {"event": "started", "initial": "GO_TO_TABLE"},
         {"event": "transition", "path": ["GO_TO_TABLE"], "target": "PICK"},
         {"event": "state_entered", "path": pick, "kind": "machine"},
         {"event": "transition", "path": [*pick, "LOOK_AT_SURFACE"], "target": "FIND_OBJECTS"},
         {"event": "transition", "path": [*pick, "FIND_OBJECTS"], "target": "GRASP"})
    assert active.text() == "PICK/GRASP"
    feed(active, {"event": "state_exited", "path": pick}, {"event": "transition", "path": pick, "target": "PLACE"},
         {"event": "state_entered", "path": ["PLACE"], "kind": "machine"})
    assert active.text() == "PLACE/PLACE_OBJECT"


def test_an_inline_nested_machine_shows_every_level():
    spec = spec_of("inline_nested.toml")
    table = TreeTable(spec)
    deep = max((node for node in table.root.walk()), key=lambda node: len(node.path))
    assert len(deep.path) >= 1
    active = ActiveStates(table)
    active.update({"event": "started", "initial": table.initial})
    for depth in range(1, len(deep.path) + 1):
        active.update({"event": "state_entered", "path": list(deep.path[:depth]), "kind": "machine"})
    assert active.text() == "/".join((*deep.path, deep.table.initial))


# -- fitting the terminal ----------------------------------------------------------------------------

TAIL = "     1.0s  3 transition(s)"


def test_a_line_that_fits_is_left_alone():
    assert fit("PICK/GRASP", TAIL, 80) == f"> PICK/GRASP{TAIL}"
    assert fit("PICK/GRASP", TAIL, None) == f"> PICK/GRASP{TAIL}"
    line = f"> PICK/GRASP{TAIL}"
    assert fit("PICK/GRASP", TAIL, len(line) + 1) == line  # the last column stays free


@pytest.mark.parametrize(("where", "room", "expected"), [
    ("MOVE_WHILE_SCANNING{MOVE, SCAN/DETECT}", 24, "…{MOVE, SCAN/DETECT}"),
    ("PICK_AND_PLACE/PICK_CAREFULLY/GRASP", 22, "…PICK_CAREFULLY/GRASP"),
    ("PICK_AND_PLACE/PICK_CAREFULLY/GRASP", 16, "…CAREFULLY/GRASP"),  # no boundary near the start: cut
    ("A_VERY_LONG_NAME_WITHOUT_ANY_BREAK", 10, "…OUT_BREAK"[:10]),
])
def test_a_long_path_keeps_its_end_from_a_boundary(where, room, expected):
    shortened = shorten(where, room)
    assert len(shortened) <= room
    assert where.endswith(shortened[1:]) and shortened.startswith("…")
    if "{" in expected or "/" in expected:
        assert shortened == expected


@pytest.mark.parametrize("width", [12, 20, 30, 40, 60, 79, 80, 200])
def test_every_line_is_narrower_than_the_terminal(width):
    line = fit("MOVE_WHILE_SCANNING{MOVE, SCAN/DETECT_OBJECTS_ON_THE_TABLE}", TAIL, width)
    assert len(line) < width
    assert line.startswith("> ") or width < 12


def test_the_progress_line_is_fitted_to_the_width(clock):
    screen = Terminal()
    progress = Progress(screen, interval=3600, width=40)
    progress({"event": "started", "initial": "A_STATE_WITH_A_RATHER_LONG_NAME"})
    progress.width = 20  # narrower than the time and count: the state is what is left
    progress({"event": "transition", "state": "A_STATE_WITH_A_RATHER_LONG_NAME", "target": "SHORT"})
    progress.close()
    (first, second, _) = lines(screen)
    assert first == "> …_LONG_NAME     0.5s  0 transition(s)"
    assert second == "> SHORT"


# -- a real run on a pseudo-terminal -----------------------------------------------------------------

FAKES = {  # module: (class, outcome, seconds); MoveBase waits until preempted (the scan decides first)
    "mdr_navigation_behaviours.move_base": ("MoveBase", "succeeded", None),
    "mdr_perception_behaviours.move_head": ("SweepHead", "succeeded", 0.3),
    "mdr_perception_behaviours.detect_objects": ("DetectObjects", "found", 0.3),
    "mdr_perception_behaviours.look_at": ("LookAt", "succeeded", 0.1),
    "mdr_perception_behaviours.perceive_planes": ("PerceivePlanes", "succeeded", 0.1),
    "mdr_manipulation_behaviours.pick_closest_from_surface": ("PickClosestFromSurface", "succeeded", 0.4),
}
FAKE_CLASS = '''import threading


class {name}:
    def __init__(self, **arguments):
        self.stop = threading.Event()

    def execute(self, userdata):
        self.stop.wait({seconds})
        return {outcome!r}

    def request_preempt(self):
        self.stop.set()
'''


def write_fakes(folder):
    for module, (name, outcome, seconds) in FAKES.items():
        package, leaf = module.split(".")
        (folder / package).mkdir(exist_ok=True)
        (folder / package / "__init__.py").write_text("", encoding="utf-8")
        text = FAKE_CLASS.format(name=name, outcome=outcome, seconds=30 if seconds is None else seconds)
        (folder / package / f"{leaf}.py").write_text(text, encoding="utf-8")


def run_on_a_pty(arguments, columns, timeout=30):
    """``smdl run ARGUMENTS`` with stderr on a pseudo-terminal ``columns`` wide: (exit code, what it drew)."""
    import fcntl
    import os
    import pty
    import select
    import struct
    import subprocess
    import sys
    import termios
    import time

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm"}
    process = subprocess.Popen([sys.executable, "-m", "smdl", "run", *map(str, arguments)], stdin=subprocess.DEVNULL,
                               stdout=subprocess.DEVNULL, stderr=slave, env=env, cwd=ROOT)
    os.close(slave)
    received, deadline = b"", time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the child closed the terminal
                    break
                if not chunk:
                    break
                received += chunk
            elif process.poll() is not None:
                break
        code = process.wait(timeout=max(deadline - time.monotonic(), 1))
    finally:
        if process.poll() is None:
            process.kill()
        os.close(master)
    return code, received.decode("utf-8", errors="replace")


@pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs a pseudo-terminal")
def test_a_composed_run_on_a_terminal_shows_the_active_paths(tmp_path):
    write_fakes(tmp_path)
    code, drawn = run_on_a_pty([COMPOSITION / "move_while_scanning.toml", "--path", tmp_path], columns=100)
    assert code == 0, drawn
    shown = drawn.replace("\r\n", "\n").split(CLEAR)
    assert any(line.startswith("> MOVE_WHILE_SCANNING{MOVE, SCAN/DETECT} ") for line in shown), shown
    assert any(line.startswith("> PICK/GRASP ") for line in shown), shown
    assert all(len(line) < 100 for line in shown[:-1])
    assert shown[-1].startswith("fetch_cup_on_the_way: FINISHED with outcome `DONE` after 2 state(s), 1 transition(s)")


@pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs a pseudo-terminal")
def test_on_a_narrow_terminal_the_line_keeps_the_running_leaves(tmp_path):
    write_fakes(tmp_path)
    code, drawn = run_on_a_pty([COMPOSITION / "move_while_scanning.toml", "--path", tmp_path], columns=50)
    assert code == 0, drawn
    shown = drawn.replace("\r\n", "\n").split(CLEAR)
    assert all(len(line) < 50 for line in shown[:-1]), shown
    assert any(line.startswith("> …{MOVE, SCAN/DETECT}") for line in shown), shown
