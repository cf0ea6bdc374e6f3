"""The ``smdl`` console script.

``smdl validate FILE...`` with no options is what pre-commit and CI run most, on
every commit: that one form goes straight to :func:`smdl.lint.execute`, skipping the
import of click (which alone costs three times Python's own start-up). Every other
command line, including ``--help`` and every option, is parsed by click.
"""

from __future__ import annotations

import sys


def main(argv=None):
    args = sys.argv[1:] if argv is None else list(argv)
    if _plain_validate(args):
        from smdl.lint import Options, execute

        sys.exit(execute(Options(paths=args[1:])))
    from smdl.cli import cli

    cli.main(args=args, prog_name="smdl")


def _plain_validate(args) -> bool:
    return len(args) > 1 and args[0] == "validate" and all(a == "-" or not a.startswith("-") for a in args[1:])
