"""The ``smdl`` console script.

``smdl validate [--specs-only] FILE...`` with no other options is what pre-commit and
CI run most, on every commit: that form goes straight to :func:`smdl.lint.execute`,
skipping the import of click (which alone costs three times Python's own start-up).
Every other command line, including ``--help`` and every other option, is parsed by
click. Ctrl-C before a command has its own handling ends with one line, exit 130.
"""

from __future__ import annotations

import sys

_FAST_FLAGS = ("--specs-only",)


def main(argv=None):
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        if _plain_validate(args):
            from smdl.lint import Options, execute

            paths = [a for a in args[1:] if a not in _FAST_FLAGS]
            sys.exit(execute(Options(paths=paths, specs_only="--specs-only" in args[1:])))
        from smdl.cli import cli

        cli.main(args=args, prog_name="smdl")
    except KeyboardInterrupt:
        from smdl.exit_codes import INTERRUPTED

        sys.stderr.write("smdl: interrupted\n")
        sys.exit(INTERRUPTED)


def _plain_validate(args) -> bool:
    if len(args) < 2 or args[0] != "validate":
        return False
    paths = [a for a in args[1:] if a not in _FAST_FLAGS]
    return bool(paths) and all(a == "-" or not a.startswith("-") for a in paths)
