"""``--source`` checks of what a spec gives a class: arguments (SM205, SM206) and userdata (SM208).

Registered by :mod:`smdl.source.check`, which holds the rest; each check takes one
:class:`smdl.source.check_tree.Scope` (one use of a machine) and yields findings with
keys relative to its body.
"""

from __future__ import annotations

import functools

from smdl.rules.diagnostics import TABLE, WARNING, name
from smdl.rules.fixes import rename
from smdl.rules.suggest import closest
from smdl.source import Lookup
from smdl.source.check import CONTEXT, listing, related, rule, subject, what

_SHOWN = 6


@rule("SM205", "unread-argument", "Argument the state class never reads", WARNING)
def unread_argument(scope):
    """
    The spec passes an argument that the state's class never reads: not a
    constructor parameter, and not taken from `**kwargs` (`kwargs.get('k', ...)`,
    `kwargs['k']`, `kwargs.pop`, or a stored copy of `kwargs`). The class then runs
    with its default instead: the goal goes to the default action server, the topic
    is the default one. Usually the key is misspelt. A global `[arguments]` key is
    reported only when no state of the machine reads it (the states and the leaf
    branches of its concurrences get them); it is not reported when any state's
    class cannot be read (its module is not under the roots, or the class passes
    `**kwargs` on), but a class certainly missing from its module (SM202) reads
    nothing. Classes that pass `**kwargs` on to code outside the source roots are
    not checked.

    Bad:
        [state_descriptions.DOCK.arguments]
        dock_action_topic = "/collect_cart"

    Good:
        [state_descriptions.DOCK.arguments]
        dock_action_server_name = "/collect_cart"
    """
    for leaf in scope.leaves:
        accepted = leaf.found.accepted()
        if accepted is None:
            continue
        cls = leaf.found.facts.ref.name
        for key in leaf.state.arguments:
            if key not in accepted:
                message = f"Argument {name(key)} of {what(leaf)} is never read by class {name(cls)}"
                yield unread_argument.rule(
                    message + _reads_hint(key, accepted, leaf.found, leaf.state.arguments), (*leaf.key, "arguments", key),
                    subject=subject(leaf), related=related(leaf.found), fix=_key_fix(key, accepted, leaf.state.arguments),
                )
    # a class that is certainly not in its module (SM202) reads nothing: the state cannot even be built
    everything = [leaf.found.accepted() for leaf in scope.leaves if leaf.found.status != Lookup.NO_CLASS]
    if not everything or any(a is None for a in everything):
        return
    read = set().union(*everything)
    for key in scope.machine.arguments:
        if key not in read:
            hint = _nearest(key, read - CONTEXT, "they read", scope.machine.arguments)
            message = f"Global argument {name(key)} is read by no state's class{hint}"
            yield unread_argument.rule(message, ("arguments", key))


def _key_fix(key, accepted, given):
    """The unsafe fix of an unread argument: the key becomes the first key the hint names, when
    the table does not give it yet and it is close enough to ``key`` for a did-you-mean."""
    reads = tuple(sorted(set(accepted) - CONTEXT))
    if not reads:
        return ()
    first = _order(key, reads, tuple(sorted(set(given) & set(reads))))[0]
    if first in given or not _close(key, first):
        return ()
    return rename(key, first, safe=False)


@functools.lru_cache(maxsize=1024)
def _close(key, meant) -> bool:
    """Whether ``meant`` is close enough to ``key`` for a did-you-mean (cached, as :func:`_ranked`)."""
    return closest(key, [meant]) == meant


def _reads_hint(key, accepted, found, given) -> str:
    hint = _nearest(key, accepted - CONTEXT, "it reads", given)
    if found.facts.signature is not None and found.facts.signature.varkw is None:
        hint += "; its constructor does not accept it"
    return hint


def _nearest(key, reads, what, given=()) -> str:
    """``; did you mean one of the keys it reads: ...?`` with the keys most probably meant first.

    ``given`` are the keys the same table already passes: a misspelt key is not one of
    them (`go_to_action_topic` beside `go_to_progress_topic` meant `goto_action_server_name`).
    """
    return _ranked(key, tuple(sorted(reads)), what, tuple(sorted(set(given) & set(reads))))


@functools.lru_cache(maxsize=1024)
def _ranked(key, reads, what, given=()) -> str:
    """The hint of :func:`_nearest`, cached: the same mistakes recur across a team's specs.

    Order: keys not given yet first, then by the words shared with ``key``
    (:func:`smdl.rules.suggest.shared`), then by difflib's similarity.
    """
    if not reads:
        return f" ({what} no arguments)"
    ranked = _order(key, reads, given)
    shown = ", ".join(name(r) for r in ranked[:_SHOWN]) + (", …" if len(ranked) > _SHOWN else "")
    return f"; did you mean one of the keys {what}: {shown}?"


@functools.lru_cache(maxsize=1024)
def _order(key, reads, given=()) -> list:
    """``reads`` in the order of :func:`_ranked`."""
    import difflib

    from smdl.rules.suggest import shared, words

    matcher = difflib.SequenceMatcher(None, "", key)  # the key is seq2: analysed once
    typed = words(key)
    scores = {}
    for read in reads:
        matcher.set_seq1(read)
        scores[read] = (read in given, -shared(typed, words(read)), -matcher.ratio(), read)
    return sorted(reads, key=scores.__getitem__)


@rule("SM206", "missing-constructor-argument", "Required constructor parameter that nothing supplies")
def missing_parameter(scope):
    """
    The class's constructor has a parameter without a default that neither the spec's
    arguments (the state's own and the global `[arguments]` of its machine, as bound
    for each use of the machine) nor the run context (`name`, `state_name`, `sm_id`,
    `experiment_server`, `save_sm_state`) supplies, so building the state fails.

    Bad:
        # class GoToTable: def __init__(self, table_name, **kwargs)
        [state_descriptions.GO_TO_TABLE]
        state_module_name = "states.navigation"
        state_class_name = "GoToTable"

    Good:
        [state_descriptions.GO_TO_TABLE.arguments]
        table_name = "kitchen_table"
    """
    from smdl.source.values import POSITIONAL_ONLY

    for leaf in scope.leaves:
        facts = leaf.found.facts
        signature = facts.signature if facts is not None else None
        if signature is None:
            continue
        given = set(leaf.arguments) | CONTEXT
        cls = facts.ref.name
        for param in signature.required():
            if param.kind == POSITIONAL_ONLY:
                message = f"Class {name(cls)} needs the positional-only parameter {name(param.name)}, which cannot be given by name"
            elif param.name not in given:
                message = f"Class {name(cls)} needs constructor argument {name(param.name)}, which neither the spec nor the run context supplies"
            else:
                continue
            yield missing_parameter.rule(message, leaf.key, TABLE, subject=subject(leaf), related=related(leaf.found))


@rule("SM208", "userdata-not-written", "Userdata key read before any state writes it", WARNING)
def userdata_not_written(scope):
    """
    The class's `execute` certainly reads a userdata key (`userdata.k`, `userdata['k']`
    outside any branch or loop, before any `return`, and not guarded by
    `'k' in userdata` or `userdata.get`), but on some path from the initial
    state no earlier state writes it (`userdata.k = ...`, or declares it in
    `output_keys`). The read fails unless the key is given as initial userdata
    (`smdl run --userdata`). States whose code cannot be read count as writing
    everything, so they never cause this warning. The whole run shares one userdata:
    a nested machine starts with what its parent certainly wrote before the state
    that runs it, a machine state counts as writing whatever its leaves may write,
    and a concurrence branch sees only what was written before the concurrence
    started (its sibling branches run at the same time).

    Bad:
        # GO_TO reads userdata.areas; GET_PATH_PLAN writes it, but runs after GO_TO
        [state_descriptions.GO_TO.transitions]
        done = "GET_PATH_PLAN"

    Good:
        [state_descriptions.GET_PATH_PLAN.transitions]
        done = "GO_TO"
    """
    from smdl.source.flow import missing

    machine = scope.machine
    for leaf in scope.leaves:
        facts = leaf.found.facts
        keys = missing(facts.userdata if facts is not None else None, leaf.known)
        if not keys:
            continue
        if leaf.is_branch or scope.machine.path:
            before = "the concurrence starts" if leaf.is_branch else "it"
            where = f"nothing writes before {before} on some path from the start of the run"
        elif leaf.name == machine.initial_state:
            where = "nothing writes before it: it is the initial state"
        else:
            where = f"no state before it writes on some path from the initial state {name(machine.initial_state)}"
        subject_text = what(leaf)
        message = f"{subject_text[0].upper()}{subject_text[1:]} reads userdata {listing(keys)} (in class {name(facts.ref.name)}), which {where}"
        yield userdata_not_written.rule(message, leaf.key, TABLE, subject=subject(leaf), related=related(leaf.found))
