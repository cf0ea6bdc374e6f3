"""A name that would make two paths read alike (SM128).

A state of a composed machine is addressed by its path written ``PICK/GRASP``: in
``--set``, in ``Machine(states=...)``, in events' ``path`` shown as text and in the plan
the runtime and executors build. A root state named ``PICK/GRASP`` next to a machine
state ``PICK`` whose initial state is ``GRASP`` would give two leaves one address. Two
paths can only read alike where some machine (or concurrence) holds both a composite
state and a name with ``/`` in it, so that is where the finding is; flat machines keep
any name, as before.
"""

from __future__ import annotations

from smdl.checks.composition import composites
from smdl.language.model import DESCRIPTIONS
from smdl.rules import check
from smdl.rules.diagnostics import KEY, STATE, name


@check("SM128", "slash-in-composed-name", summary="A state or branch name of a composed machine contains `/`",
       needs=(DESCRIPTIONS,))
def slash_in_composed_name(spec, facts):
    """
    In a machine that nests machines or concurrences, `/` separates the names of a
    path (`PICK/GRASP` is the state GRASP inside PICK), so a name holding `/` could
    address two states at once. Flat machines may still use `/` in names.

    Bad:
        states = ["PICK", "PICK/GRASP"]

        [state_descriptions.PICK]
        machine = "pick.toml"

    Good:
        states = ["PICK", "PICK_GRASP"]

        [state_descriptions.PICK]
        machine = "pick.toml"
    """
    if not spec.is_composite:
        return
    for state_name in spec.descriptions:
        if "/" in state_name:
            yield _finding(state_name, ("state_descriptions", state_name), "State")
    for key, _state, is_branch in composites(spec):
        if is_branch and "/" in key[-1]:
            yield _finding(key[-1], key, "Branch")


def _finding(shown: str, key: tuple, what: str):
    message = (f"{what} name {name(shown)} contains `/`, which separates the names of a path in a composed "
               "machine; rename it (for example with `_`)")
    return slash_in_composed_name.rule(message, key, KEY, subject=(STATE, key[1]))
