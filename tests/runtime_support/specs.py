"""Spec texts for runtime tests, built with correct TOML quoting, and scripted fake states."""

from __future__ import annotations

from smdl.rules.diagnostics import quote


def toml_string(value: str) -> str:
    """A TOML basic string for any text (control characters and DEL escaped)."""
    return quote(value)


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_string(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def spec_text(sm_id, states, outcomes, success=None, arguments=None) -> str:
    """A spec. ``states`` is a list of (name, module, class, transitions dict, arguments dict);
    the first one is the initial state."""
    lines = [
        f"sm_id = {toml_string(sm_id)}",
        f"states = {toml_value([s[0] for s in states])}",
        f"outcomes = {toml_value(list(outcomes))}",
    ]
    if success is not None:
        lines.append(f"success_outcomes = {toml_value(list(success))}")
    if arguments:
        lines.append("[arguments]")
        lines += [f"{toml_string(k)} = {toml_value(v)}" for k, v in arguments.items()]
    for index, (name, module, class_name, transitions, args) in enumerate(states):
        key = f"state_descriptions.{toml_string(name)}"
        lines.append(f"[{key}]")
        lines.append(f"state_module_name = {toml_string(module)}")
        lines.append(f"state_class_name = {toml_string(class_name)}")
        if index == 0:
            lines.append("initial_state = true")
        lines.append(f"[{key}.transitions]")
        lines += [f"{toml_string(o)} = {toml_string(t)}" for o, t in transitions.items()]
        if args:
            lines.append(f"[{key}.arguments]")
            lines += [f"{toml_string(k)} = {toml_value(v)}" for k, v in args.items()]
    return "\n".join(lines) + "\n"


def single_state(class_name, module="runtime_support.faults", transitions=None, arguments=None, outcomes=("DONE",)):
    """A one-state machine ``ONLY`` running ``module.class_name``; ``done`` ends it with DONE."""
    transitions = transitions if transitions is not None else {"done": "DONE"}
    return spec_text("single", [("ONLY", module, class_name, transitions, arguments or {})], outcomes)


class Scripted:
    """A fake state returning scripted outcomes in turn, then ``fallback`` forever."""

    def __init__(self, script, fallback):
        self.script = list(script)
        self.fallback = fallback
        self.calls = 0

    def execute(self, userdata):
        self.calls += 1
        userdata["calls"] = userdata.get("calls", 0) + 1
        if self.script:
            return self.script.pop(0)
        if self.fallback is None:  # an endless machine: stop it the hard way
            raise RuntimeError("script exhausted")
        return self.fallback


def escape_outcomes(spec) -> dict:
    """For each state, an outcome that leads closer to a machine outcome (the spec has no traps)."""
    outcomes = set(spec.outcomes)
    distance = {name: 0 for name in outcomes}
    best: dict = {}
    changed = True
    while changed:
        changed = False
        for source, outcome, target in spec.transitions():
            if target in distance and distance.get(source, 1 << 30) > distance[target] + 1:
                distance[source] = distance[target] + 1
                best[source] = outcome
                changed = True
    return best


def scripted_states(spec, scripts: dict) -> dict:
    """Fresh scripted fakes for every state: ``scripts[name]`` first, then the way out."""
    way_out = escape_outcomes(spec)
    return {
        name: Scripted(scripts.get(name, ()), way_out.get(name))
        for name, state in spec.descriptions.items()
    }
