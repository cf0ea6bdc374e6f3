"""The first few names reachable from each state of a closed part of the graph, in linear time.

A trap message names where the trap's transitions lead (SM108). Searching from every
trap state is quadratic when thousands of states form one loop; instead the strongly
connected components (Tarjan, iterative) are visited sinks first, and each keeps only
the ``keep`` smallest names of everything reachable from it, merged from its successors.
"""

from __future__ import annotations

import heapq


def smallest_reachable(nodes, succ, keep: int) -> dict:
    """``node -> the keep smallest names reachable from it (itself included)``, sorted.

    ``nodes`` must be closed under ``succ`` (every successor of a node is a node), as
    the states from which no outcome can be reached are.
    """
    order: dict = {}
    low: dict = {}
    stack: list = []
    on_stack: set = set()
    result: dict = {}
    for root in nodes:
        if root in order:
            continue
        order[root] = low[root] = len(order)
        stack.append(root)
        on_stack.add(root)
        work = [(root, iter(succ.get(root, ())))]
        while work:
            node, pending = work[-1]
            for nxt in pending:
                if nxt not in order:
                    order[nxt] = low[nxt] = len(order)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(succ.get(nxt, ()))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], order[nxt])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == order[node]:
                    _close(node, stack, on_stack, succ, result, keep)
    return result


def _close(head, stack, on_stack, succ, result, keep):
    """Pop the component of ``head`` and record its smallest reachable names."""
    members = []
    while True:
        member = stack.pop()
        on_stack.discard(member)
        members.append(member)
        if member == head:
            break
    inside = set(members)
    names = set(heapq.nsmallest(keep, members))
    for member in members:
        for nxt in succ.get(member, ()):
            if nxt not in inside:
                names.update(result[nxt])  # a later component: done already (sinks come first)
    top = heapq.nsmallest(keep, names)
    for member in members:
        result[member] = top
