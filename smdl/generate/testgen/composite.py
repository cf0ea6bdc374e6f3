"""Integration tests of a definition's ``machine`` states: one per outcome of the nested machine.

Each runs the definition alone with every other state scripted: the shortest way to the
composite state, then the nested machine's shortest inner path to that outcome with fakes
of its own states (a composite state inside it is scripted whole: it has its own tests),
then the parent's transition for that outcome, then the shortest way out that does not
enter the composite again (else the run is preempted where it stands).
"""

from __future__ import annotations

from smdl.generate.testgen.files import shown
from smdl.generate.testgen.paths import outcome_runs
from smdl.generate.testgen.script import Script, key


class Plan:
    """The tests of one composite state, and what could not be covered (as header lines)."""

    def __init__(self):
        self.tests: list = []  # (name, Script)
        self.uncoverable: list = []


def machine_state_plans(definition, state_name: str, name_of) -> Plan:
    """One test per outcome of the nested machine of ``state_name`` (``name_of(outcome)`` names it)."""
    plan = Plan()
    state = definition.descriptions[state_name]
    inner = state.machine
    runs = outcome_runs(inner)
    for outcome in dict.fromkeys(inner.outcomes):
        script = Script(definition)
        prefix = script.to(state_name)
        if prefix is None:
            plan.uncoverable.append(f"{state_name} (the initial state cannot reach it): every outcome of it")
            return plan
        if outcome not in runs:
            plan.uncoverable.append(f"{state_name} returning {outcome} (no reachable state of its machine leads to it)")
            continue
        script.scripted({state_name})
        for name in inner.descriptions:
            script.fake(key(state_name, name))
        script.walk(prefix)
        script.paths.append(state_name)
        script.walk(runs[outcome].steps, (state_name,))
        target = state.transitions[outcome]
        script.steps.append((state_name, outcome, target))
        script.covers = [f"{shown(state_name)} --{shown(outcome)}--> {shown(target)}"]
        script.finish(target, state_name, inner.initial_state)
        plan.tests.append((name_of(outcome), script))
    return plan
