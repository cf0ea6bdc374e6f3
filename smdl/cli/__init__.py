"""The click command line. Each command lives in its own module, imported on use."""

from __future__ import annotations

import importlib

import click

from smdl import __version__


class LazyGroup(click.Group):
    """A group whose subcommands are ``"module:attribute"`` strings, imported when needed."""

    def __init__(self, *args, lazy_commands=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy_commands = dict(lazy_commands or {})

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(self.lazy_commands))

    def get_command(self, ctx, cmd_name):
        if cmd_name in self.lazy_commands:
            module, _, attr = self.lazy_commands[cmd_name].partition(":")
            return getattr(importlib.import_module(module), attr)
        return super().get_command(ctx, cmd_name)


CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


@click.group(
    cls=LazyGroup,
    context_settings=CONTEXT,
    lazy_commands={
        "validate": "smdl.cli.validate:validate",
        "schema": "smdl.cli.info:schema",
        "rules": "smdl.cli.info:rules",
        "run": "smdl.cli.run:run",
        "render": "smdl.cli.render:render",
        "generate": "smdl.cli.generate:generate",
        "convert": "smdl.cli.convert:convert",
        "export": "smdl.cli.export:export",
        "runs": "smdl.cli.runs:runs",
        "lsp": "smdl.cli.lsp:lsp",
        "monitor": "smdl.cli.monitor:monitor",
    },
)
@click.version_option(__version__, "-V", "--version", prog_name="smdl")
def cli():
    """smdl: validate, draw, compile and run TOML state machine specifications.

    Shell completion: eval "$(_SMDL_COMPLETE=bash_source smdl)" (zsh_source, fish_source).
    """
