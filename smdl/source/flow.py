"""Which userdata a state may read before anything wrote it (for SM208).

A forward "must be written" analysis over the machine's transitions: a key is
written on entry to a state when every path from the initial state to it passes a
state that may write it. States with unknown writes count as writing everything.
"""

from __future__ import annotations

from collections import deque

ALL = None  # "may write any key"


def unwritten_reads(spec, userdata) -> dict:
    """``{state: sorted keys}`` of certain reads not written on some path; ``userdata`` maps state to facts or None."""
    described = spec.descriptions
    start = spec.initial_state
    succ = {s: [t for t in d.transitions.values() if t in described] for s, d in described.items()}
    writes = {s: (f.writes if f is not None else ALL) for s, f in userdata.items()}
    entry: dict = {start: frozenset()}  # keys certainly written on entry; absent = not reached yet
    queue = deque([start])
    while queue:
        state = queue.popleft()
        written = writes.get(state, ALL)
        out = ALL if written is ALL else entry[state] | written
        for target in succ.get(state, ()):
            if target == start:
                continue  # the first entry has nothing written
            before = entry.get(target)
            now = out if before is None else _meet(before, out)
            if now != before or before is None:
                entry[target] = now
                queue.append(target)
    found = {}
    for state, known in entry.items():
        facts = userdata.get(state)
        if facts is None or known is ALL:
            continue
        own = facts.writes if facts.writes is not None else set()
        if facts.writes is None:
            continue
        missing = set(facts.certain) - set(facts.guarded) - set(own) - set(known)
        if missing:
            found[state] = sorted(missing)
    return found


def _meet(a, b):
    if a is ALL:
        return b
    if b is ALL:
        return a
    return a & b
