"""Graph checks on the model of a machine (after the schema check and the model).

Each check is a function registered with :func:`smdl.rules.check`; this package
imports them all, and :func:`run` calls every check whose needs are sound.
"""

from __future__ import annotations

from smdl.checks import composition, concurrence, depth, initial, names, paths, reachability, transitions  # noqa: F401  (register checks)
from smdl.checks.graph import GraphFacts
from smdl.rules import RULES


def run(spec) -> list:
    """Diagnostics of every graph check whose needed parts of ``spec`` are sound."""
    facts = GraphFacts(spec)
    diagnostics = []
    for code in sorted(RULES):
        rule = RULES[code]
        if rule.check is None or not spec.sound(*rule.needs):
            continue
        diagnostics.extend(rule.check(spec, facts))
    return diagnostics
