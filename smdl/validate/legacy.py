"""``smdl run --legacy``: run a spec the original loaders accepted, with their choices.

Three errors are forgiven, each replaced by what the ROPOD and mas loaders did, and each
said as a warning: no initial state (the first described state starts), several initial
states (the first marked starts), a state listed in ``states`` but never described (the
run fails only if it is reached). So is a YAML state described twice, or a transition or an
argument given twice (SM110 under `state_descriptions`): the spec smdl read already holds
what mas_execution_manager's loader made of them (the later description merged into the
first, the later transition or argument used). Every other error still stops the run.
"""

from __future__ import annotations

import copy

FORGIVEN = frozenset({"SM102", "SM103", "SM104"})


def forgiven(diagnostic) -> bool:
    """Whether ``--legacy`` runs despite ``diagnostic`` (see the module docstring)."""
    if diagnostic.code in FORGIVEN:
        return True
    return diagnostic.code == "SM110" and tuple(diagnostic.key[:1]) == ("state_descriptions",)


def legacy_spec(result):
    """``(spec, warnings, errors)``: the spec to run under the loaders' rules, the deviations
    it takes (one sentence each), and the errors that still stop it (the spec is then None)."""
    errors = [d for d in result.diagnostics if d.severity == "error"]
    stopping = [d for d in errors if not forgiven(d)]
    # Only the root file is read as the loaders would have: a referenced file's error stops the run.
    stopping += [d for other in result.others for d in other.diagnostics if d.severity == "error"]
    if stopping or result.spec is None:
        return None, [], stopping or errors
    spec = result.spec
    warnings = []
    codes = {d.code for d in errors}
    if "SM102" in codes and spec.descriptions:
        first = next(iter(spec.descriptions))
        spec = _with_initial(spec, first)
        warnings.append(
            f"no state is marked `initial_state`; starting at `{first}`, the first described, as the original loaders did"
        )
    if "SM103" in codes:
        marked = ", ".join(f"`{name}`" for name in spec.initial_states)
        warnings.append(
            f"several states are marked `initial_state` ({marked}); starting at `{spec.initial_state}`, the first marked"
        )
    for diagnostic in errors:
        if diagnostic.code == "SM110" and forgiven(diagnostic):
            warnings.append(f"line {diagnostic.line}: {diagnostic.message[0].lower()}{diagnostic.message[1:]}")
    for name in spec.states:
        if name not in spec.descriptions:
            warnings.append(
                f"state `{name}` is listed in `states` but never described; the run fails if it is reached"
            )
    return spec, warnings, []


def _with_initial(spec, name):
    """A copy of ``spec`` whose state ``name`` is the initial one (the original is unchanged)."""
    changed = copy.copy(spec)
    changed.descriptions = dict(spec.descriptions)
    state = copy.copy(spec.descriptions[name])
    state.initial = True
    changed.descriptions[name] = state
    return changed
