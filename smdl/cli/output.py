"""Delivering a generated text: to stdout, to a file (atomically), or compared with it (--check).

Shared by the commands that turn one spec into one file (generate executor, convert,
export scxml), so they refuse the same things with the same words: a `-o` that is one
of their inputs, a `--check` without a file to compare with.
"""

from __future__ import annotations

import click

from smdl import exit_codes


def refuse_input(command: str, output: str, inputs, parent: str | None = None) -> None:
    """Exit 2 when ``output`` is one of ``inputs`` (the spec first, then its parent, then the
    files a composed spec references: :attr:`smdl.validate.Checked.inputs`): writing would
    destroy it. Before the spec is validated, ``inputs`` is the spec and its parent."""
    from smdl.validate import clash as input_clash

    inputs = [path for path in inputs if path]
    clash = input_clash(output, inputs)
    if clash is not None:
        if clash == inputs[0]:
            what = "the spec itself"
        elif parent is not None and clash == parent:
            what = f"the parent spec {clash}"
        else:
            what = f"{clash}, a file the spec references"
        click.echo(f"smdl {command}: error: -o {output} is {what}: refusing to overwrite it", err=True)
        raise SystemExit(exit_codes.USAGE)


def deliver(command: str, text: str, output: str, check: bool, again: str) -> None:
    """Write ``text`` to ``output`` (``-``: stdout), or with ``check`` exit by whether it is current.

    ``again`` is the advice printed when ``--check`` finds the file out of date
    ("regenerate it", "convert it again").
    """
    if check:
        if output == "-":
            raise click.UsageError("--check needs -o FILE: the file to compare with")
        from smdl.cli.drift import check_file

        raise SystemExit(check_file(output, text.encode("utf-8"), again))
    if output == "-":
        click.echo(text, nl=False)
        return
    from smdl.fileio import write_atomic

    try:
        write_atomic(output, text)
    except OSError as exc:
        click.echo(f"smdl {command}: error: cannot write {output}: {exc.strerror or exc}", err=True)
        raise SystemExit(exit_codes.USAGE) from None
    click.echo(f"smdl: wrote {output}", err=True)


def refuse_state_module(command: str, output: str, machine, spec: str) -> None:
    """Exit 2 when ``output`` is the Python file of a state module the machine tree names.

    A module is looked for where the written file would import it from and where smdl
    reads it: the output's folder (``python FILE.py`` puts it first on ``sys.path``), the
    working directory, the spec's folder and the source roots of ``[tool.smdl] source``.
    """
    import os

    from smdl.fileio import same_file

    if output == "-":
        return
    folders = [os.path.dirname(os.path.abspath(output)), os.getcwd(), os.path.dirname(os.path.abspath(spec))]
    roots = None
    for module, state in _leaf_modules(machine):
        parts = module.split(".")
        if not all(part.isidentifier() for part in parts):
            continue
        candidates = [os.path.join(folder, *parts) + ".py" for folder in folders]
        candidates += [os.path.join(folder, *parts, "__init__.py") for folder in folders]
        if roots is None:
            roots = _configured_roots(spec)
        found = roots.find(module) if roots else None
        if found is not None:
            candidates.append(found.path)
        if same_file(output, candidates) is not None:
            click.echo(f"smdl {command}: error: -o {output} is `{module}`, the state module of state `{state}`: "
                       "refusing to overwrite it", err=True)
            raise SystemExit(exit_codes.USAGE)


def _leaf_modules(machine):
    """``(module, state name)`` of every leaf state in the tree of ``machine``, each module once."""
    from smdl.language.model import CONCURRENCE, LEAF, MACHINE

    seen_modules: set = set()
    seen_machines: set = set()
    work = [machine]
    while work:
        current = work.pop()
        if id(current) in seen_machines:
            continue
        seen_machines.add(id(current))
        states = list(current.descriptions.values())
        while states:
            state = states.pop()
            if state.kind == LEAF and state.module and state.module not in seen_modules:
                seen_modules.add(state.module)
                yield state.module, state.name
            elif state.kind == MACHINE and state.machine is not None:
                work.append(state.machine)
            elif state.kind == CONCURRENCE and state.concurrence is not None:
                states.extend(state.concurrence.branches.values())


def _configured_roots(spec: str):
    """The ``[tool.smdl] source`` roots near ``spec`` (False when there are none or they are unusable)."""
    from smdl.source.roots import SourceRoots
    from smdl.validate.config import source_roots

    try:
        roots = source_roots((), [spec])
    except click.UsageError:
        return False
    return SourceRoots(roots) if roots else False
