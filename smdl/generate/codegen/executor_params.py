"""The root's ``[parameters]`` in ``smdl generate executor``: a tree whose root parameters are placeholders.

The validated tree has the defaults substituted. Here the unbound root is bound again
with one :class:`~smdl.generate.codegen.rootparams.RootParameter` per root parameter, through the
same :func:`smdl.compose.tree.instantiate` that ``smdl run --param`` uses, so each
placeholder lands exactly where that parameter's value would (whole, at every depth).
The generated module swaps them for the bound values before it runs
(:mod:`smdl.generate.codegen.rootparams`). Specs whose root declares no parameters never come here.
"""

from __future__ import annotations

from smdl.generate.codegen.literal import python_literal
from smdl.generate.codegen.rootparams import RootParameter, bind_value

# Context keys that depend on argument values; every other key is structure and must not
# change when the root parameters become placeholders.
VALUES = ("plan", "arguments")


class Parameterised:
    """The root's defaults and its tree bound to placeholders instead."""

    __slots__ = ("defaults", "spec")

    def __init__(self, spec, defaults: dict) -> None:
        self.spec = spec
        self.defaults = defaults


def parameterised(spec) -> Parameterised | None:
    """The placeholder tree of ``spec``, or None when its root declares no parameters, or was not
    bound by the composition layer, or uses a root parameter as a whole arguments table (whose
    keys the merge needs): it is then compiled with the values it has, and takes no ``--param``."""
    if spec.parameters is None or getattr(spec, "unbound", None) is None:
        return None
    from smdl.compose.tree import NotATable, instantiate

    placeholders = {name: RootParameter(name) for name in spec.parameters}
    try:
        tree = instantiate(spec.unbound, placeholders)
    except NotATable:  # a root parameter is a whole arguments table: its keys are needed to merge
        return None
    return Parameterised(tree, dict(spec.parameters))


def check_only_values_differ(bound: dict, marked: dict, defaults: dict) -> None:
    """Raise ValueError unless ``marked`` (the placeholder tree's context) is ``bound`` (the validated
    tree's) with placeholders where values were, and binding the defaults gives back ``bound``'s values.

    Parameters only ever reach arguments; this proves it for the spec at hand (a placeholder
    anywhere else would be written differently from the value it replaced), so an
    executor never runs a tree other than the one that was validated.
    """
    if (bound["tree"] is None) != (marked["tree"] is None):
        raise ValueError("binding the root's parameters changes the machine's shape")
    for before, after in ((bound, marked), (bound["tree"], marked["tree"])):
        for key in before or {}:
            if key not in VALUES and key != "tree" and before[key] != after[key]:
                raise ValueError(f"binding the root's parameters changes the executor's `{key}`")
    if [entry[:3] for entry in part(bound, "plan")] != [entry[:3] for entry in part(marked, "plan")]:
        raise ValueError("binding the root's parameters changes the executor's `PLAN`")
    for before, after in zip(part(bound, "arguments"), part(marked, "arguments"), strict=True):
        if python_literal(before) != python_literal(bind_value(after, defaults)):
            raise ValueError("binding the root's parameters to their defaults does not give the validated arguments")


def part(context: dict, key: str) -> list:
    """The flat context's ``key``, or the tree's for a composite spec."""
    return context[key] if context["tree"] is None else context["tree"][key]


def parameters_literals(defaults: dict) -> list[tuple[str, str]]:
    """``PARAMETERS`` as (name, default) literals, in declaration order."""
    return [(python_literal(name), python_literal(value)) for name, value in defaults.items()]
