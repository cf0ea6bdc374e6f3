"""Driving an exported SCXML document in python-statemachine as smdl would: each leaf's outcome
is the event ``outcome.NAME`` sent from its invocation (``_event.invokeid``), and a random walk
through the document is replayed by smdl's runtime with fakes that return in the walk's order."""

from __future__ import annotations

import re
import threading
import xml.etree.ElementTree as ET

from smdl.generate.export.scxml_text import xml_id
from smdl.runtime import Machine

NS = "{http://www.w3.org/2005/07/scxml}"
SMDL_CLASS = "{urn:smdl:scxml}class"
ANY = "not_in_the_map"  # what a walk returns on a catch-all `outcome` transition
DEADLINE_S = 10


def load(text, tmp_path):
    from statemachine.io import load as load_document

    path = tmp_path / "machine.scxml"
    path.write_text(text, encoding="utf-8")
    return load_document(str(path), format="scxml")()


class Leaf:
    """A state holding an ``<invoke>``: its id, its invocation's id (None: unaddressed), its outcomes."""

    def __init__(self, state):
        invoke = state.find(f"{NS}invoke")
        self.state = state.get("id")
        self.invoke = invoke.get("id")
        events = [t.get("event") for t in state.findall(f"{NS}transition")]
        self.outcomes = [e[len("outcome."):] if e != "outcome" else ANY for e in events if e.startswith("outcome")]


def leaves(text) -> dict:
    """Every invoking state of the document by id."""
    root = ET.fromstring(text.encode("utf-8"))
    return {s.get("id"): Leaf(s) for s in root.iter(f"{NS}state") if s.find(f"{NS}invoke") is not None}


def unescape(ident: str) -> str:
    """The name an escaped id segment stands for (the inverse of :func:`xml_id`)."""
    units = re.split(r"((?:_x[0-9A-F]{4}_)+)", ident)
    return "".join(
        bytes.fromhex("".join(part[i + 2 : i + 6] for i in range(0, len(part), 7))).decode("utf-16-be") if index % 2 else part
        for index, part in enumerate(units)
    )


def send(machine, leaf: Leaf, outcome: str) -> None:
    """The event a leaf's invocation sends when its state returns ``outcome`` (an escaped event suffix)."""
    if leaf.invoke is None:
        machine.send("outcome." + outcome)
    else:
        machine.send("outcome." + outcome, _invokeid=leaf.invoke)


def leaf_paths(spec, prefix=(), ident="") -> dict:
    """The id of the invoking state of every leaf path: leaf states and leaf branches, at any depth."""
    found = {}
    for name, state in spec.descriptions.items():
        found.update(_state_paths(state, (*prefix, name), f"{ident}.{xml_id(name)}" if ident else xml_id(name)))
    return found


def _state_paths(state, path, ident) -> dict:
    if state.kind == "machine":
        return leaf_paths(state.machine, path, ident)
    if state.kind == "concurrence":
        found = {}
        for name, branch in state.concurrence.branches.items():
            region = f"{ident}.{xml_id(name)}"
            if branch.kind == "leaf":
                found[f"{region}.smdl.run"] = (*path, name)
            else:
                found.update(_state_paths(branch, (*path, name), region if branch.kind == "machine" else region + ".smdl.run"))
        return found
    return {ident: path}


class Replay:
    """Fakes for smdl's runtime that return a walk's outcomes in the walk's order: each waits until
    it is the next leaf of the walk, or until it is preempted (a concurrence decided without it).
    Past the end of the walk a leaf preempts the run when the walk stopped inside the machine, and
    otherwise waits to be preempted (only leaves the document cancelled are still running)."""

    def __init__(self, sequence, terminated):
        self.order = [path for path, _ in sequence]
        self.scripts: dict = {}
        for path, outcome in sequence:
            self.scripts.setdefault(path, []).append(outcome)
        self.terminated = terminated
        self.cond = threading.Condition()
        self.machine = None

    def fake(self, path):
        replay = self

        class Fake:
            preempted = False

            def execute(self, userdata):
                with replay.cond:
                    ready = replay.cond.wait_for(lambda: self.preempted or replay._turn(path), DEADLINE_S)
                    assert ready, f"{path} never got its turn"
                    if not self.preempted and replay.order:
                        replay.order.pop(0)
                        replay.cond.notify_all()
                        return replay.scripts[path].pop(0)
                if not self.preempted and not replay.terminated:
                    replay.machine.request_preempt()
                self.preempted = False
                return "preempted"

            def request_preempt(self):
                with replay.cond:
                    self.preempted = True
                    replay.cond.notify_all()

        return Fake()

    def _turn(self, path) -> bool:
        if self.order:
            return self.order[0] == path
        return not self.terminated

    def run(self, spec, paths):
        machine = Machine(spec, states={path: self.fake(path) for path in paths})
        self.machine = machine
        found = {}
        thread = threading.Thread(target=lambda: found.update(result=machine.run()), daemon=True)
        thread.start()
        thread.join(DEADLINE_S * 2)
        assert not thread.is_alive(), "the runtime hangs"
        assert not self.order and not any(self.scripts.values()), "the runtime did not return what the walk did"
        return found["result"]


def random_walk(text, spec, rng, steps, tmp_path):
    """Send random outcomes of active leaves: ``(machine, [(leaf path, outcome)])``."""
    machine, known = load(text, tmp_path), leaves(text)
    paths = leaf_paths(spec)
    sequence = []
    for _ in range(steps):
        active = [known[s.id] for s in machine.configuration if s.id in known]
        if machine.is_terminated or not active:
            break
        leaf = rng.choice(active)
        hopeful = [o for o in leaf.outcomes if "fail" not in o]  # mostly avoid failing, to get further
        outcome = rng.choice(hopeful if hopeful and rng.random() < 0.8 else leaf.outcomes)
        send(machine, leaf, outcome)
        sequence.append((paths[leaf.state], unescape(outcome)))
    return machine, sequence
