"""The ``smdl`` console script.

``smdl validate [--specs-only] FILE...`` with no other options is what pre-commit and
CI run most, on every commit: that form goes straight to :func:`smdl.lint.execute`,
skipping the import of click (which alone costs three times Python's own start-up).
It builds its options with the click command's own :func:`smdl.lint.options_for`
(``[tool.smdl] source`` included), so it is the same code with fewer imports; a bad
source root goes on to click, which says so as for any other form. ``smdl lsp`` (and
``smdl lsp --stdio``) start the language server without importing click either. Every other
command line, including ``--help`` and every other option, is parsed by click. Ctrl-C before a command has its own handling ends with one line, exit 130.
"""

from __future__ import annotations

import sys

_FAST_FLAGS = ("--specs-only",)


def main(argv=None):
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        options = _fast_options(args)
        if options is not None:
            from smdl.lint import execute

            sys.exit(execute(options))
        if args in (["lsp"], ["lsp", "--stdio"]) and _serve():
            return
        from smdl.cli import cli

        cli.main(args=args, prog_name="smdl")
    except KeyboardInterrupt:
        from smdl.exit_codes import INTERRUPTED

        sys.stderr.write("smdl: interrupted\n")
        sys.exit(INTERRUPTED)


def _serve() -> bool:
    """``smdl lsp``: the language server, without click (its import is a fifth of the time an
    editor waits for the server's first answer); False when pygls is missing, for click's
    command to say so."""
    try:
        from smdl.lsp.server import main as serve
    except ImportError:
        return False
    serve()
    return True


def _fast_options(args):
    """The options of a plain ``smdl validate [--specs-only] FILE...``; None for click to parse."""
    if not _plain_validate(args):
        return None
    from smdl.lint import options_for
    from smdl.validate.config import ConfigError

    paths = [a for a in args[1:] if a not in _FAST_FLAGS]
    try:
        return options_for(paths, specs_only="--specs-only" in args[1:])
    except ConfigError:
        return None  # click reports it, as for every other command line


def _plain_validate(args) -> bool:
    if len(args) < 2 or args[0] != "validate":
        return False
    paths = [a for a in args[1:] if a not in _FAST_FLAGS]
    return bool(paths) and all(a == "-" or not a.startswith("-") for a in paths)
