"""Writing spec TOML from Python values, so tests can build odd machines safely."""

from __future__ import annotations

from pathlib import Path

from runtime_support.specs import toml_value as _value

from smdl.rules.diagnostics import quote

ROOT = Path(__file__).resolve().parent.parent.parent
# Composed examples reference other files (they cannot be copied alone) and nest machines,
# which test generation does not cover yet.
EXAMPLES = sorted(
    p for p in (ROOT / "examples").rglob("*.toml")
    if not {"invalid", "composition"} & set(p.relative_to(ROOT / "examples").parts)
)
POSTERS = [ROOT / "examples" / "pick_and_place.toml", ROOT / "examples" / "dock_and_enter_elevator.toml"]
CORPUS = ROOT.parent / "shared" / "corpus" / "ropod_experiment_executor"


def corpus_files():
    """The ROPOD TOML specs (site variants included), or [] when the corpus is absent."""
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.rglob("*") if p.is_file() and ".toml" in p.name)


def spec_toml(sm_id, states, outcomes, transitions, initial=None, arguments=None, module="no_such_pkg.states", success=None) -> str:
    """TOML text of a machine; ``transitions`` maps state -> {outcome: target}."""
    lines = [f"sm_id = {quote(sm_id)}", f"states = {_value(list(states))}", f"outcomes = {_value(list(outcomes))}"]
    if success is not None:
        lines.append(f"success_outcomes = {_value(list(success))}")
    lines.append("[state_descriptions]")
    initial = states[0] if initial is None and states else initial
    for state in states:
        key = quote(state)
        lines.append(f"[state_descriptions.{key}]")
        lines.append(f"state_module_name = {quote(module)}")
        lines.append(f"state_class_name = {quote('State' + str(states.index(state)))}")
        if state == initial:
            lines.append("initial_state = true")
        lines.append(f"[state_descriptions.{key}.transitions]")
        for outcome, target in transitions.get(state, {}).items():
            lines.append(f"{quote(outcome)} = {quote(target)}")
        if arguments and state in arguments:
            lines.append(f"[state_descriptions.{key}.arguments]")
            for name, value in arguments[state].items():
                lines.append(f"{quote(name)} = {_value(value)}")
    return "\n".join(lines) + "\n"


def chain_spec(n: int, sm_id: str = "chain") -> str:
    """A machine of ``n`` states in a row, each with a retry, a back edge and a failure."""
    states = [f"S{i}" for i in range(n)]
    transitions = {}
    for i, state in enumerate(states):
        nxt = states[i + 1] if i + 1 < n else "DONE"
        t = {"succeeded": nxt, "failed": state, "failed_after_retrying": "FAILED"}
        if i > 0:
            t["back"] = states[i - 1]
        transitions[state] = t
    return spec_toml(sm_id, states, ["DONE", "FAILED"], transitions)
