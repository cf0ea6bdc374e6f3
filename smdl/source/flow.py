"""Which userdata a state may read before anything wrote it (for SM208).

A forward "must be written" analysis over a machine's transitions: a key is written
on entry to a state when every path from the initial state to it passes a state that
may write it. States with unknown writes count as writing everything. A nested
machine starts with what was certainly written on entry to the state that runs it
(``start``): the whole run shares one blackboard.
"""

from __future__ import annotations

from collections import deque

ALL = None  # "may write any key"


def entries(spec, writes, start=frozenset()) -> dict:
    """``{state: keys certainly written on entry, or ALL}`` for each state reachable from the initial one.

    ``writes`` maps a state to the keys it may write (ALL, or absent: unknown).
    """
    described = spec.descriptions
    first = spec.initial_state
    succ = {s: [t for t in d.transitions.values() if t in described] for s, d in described.items()}
    entry: dict = {first: start}  # absent = not reached yet
    queue = deque([first])
    while queue:
        state = queue.popleft()
        written = writes.get(state, ALL)
        known = entry[state]
        out = ALL if written is ALL or known is ALL else known | written
        for target in succ.get(state, ()):
            if target == first:
                continue  # the first entry is what the machine starts with
            before = target in entry
            now = _meet(entry[target], out) if before else out
            if not before or now != entry[target]:
                entry[target] = now
                queue.append(target)
    return entry


def missing(facts, known) -> list:
    """The keys ``facts`` (a state's userdata facts, or None) certainly reads that ``known`` lacks, sorted."""
    if facts is None or known is ALL or facts.writes is None:
        return []
    return sorted(set(facts.certain) - set(facts.guarded) - set(facts.writes) - set(known))


def unwritten_reads(spec, userdata) -> dict:
    """``{state: sorted keys}`` of certain reads not written on some path; ``userdata`` maps state to facts or None."""
    writes = {s: (f.writes if f is not None else ALL) for s, f in userdata.items()}
    found = {}
    for state, known in entries(spec, writes).items():
        keys = missing(userdata.get(state), known)
        if keys:
            found[state] = keys
    return found


def _meet(a, b):
    if a is ALL:
        return b
    if b is ALL:
        return a
    return a & b
