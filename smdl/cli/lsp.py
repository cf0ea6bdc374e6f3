"""``smdl lsp``: the language server, on standard input and output."""

from __future__ import annotations

import click

from smdl.cli import CONTEXT


@click.command(context_settings=CONTEXT)
@click.option("--stdio", is_flag=True, help="Talk over standard input and output (the default and only transport).")
def lsp(stdio):
    """Run the language server: findings as you type, outline, completion, hover, go to definition.

    Needs the extra `smdl-robot[lsp]` (pygls). See docs/commands/lsp.md.
    """
    try:
        from smdl.lsp.server import main
    except ImportError as exc:
        from smdl.exit_codes import USAGE

        click.echo(f"smdl lsp: error: the language server needs pygls ({exc}); install smdl's extra "
                   "`lsp` (smdl-robot[lsp]), or pip install 'pygls>=2.1,<4'", err=True)
        raise SystemExit(USAGE) from None
    main()
