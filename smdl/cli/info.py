"""``smdl schema`` and ``smdl rules``: what the language and the checks are."""

from __future__ import annotations

import json

import click

from smdl.cli import CONTEXT


@click.command(context_settings=CONTEXT)
def schema():
    """Print the JSON Schema of the spec language (draft-07)."""
    from smdl.resources import schema_path

    click.echo(schema_path().read_text(encoding="utf-8"), nl=False)


@click.command(context_settings=CONTEXT)
@click.argument("code", required=False)
@click.option("-f", "--format", "format_", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="text: a table, or one rule explained; json: the same as a list of objects.")
def rules(code, format_):
    """List every diagnostic code, or explain one (`smdl rules SM108`)."""
    from smdl.rules import all_rules, explanation_sections

    known = all_rules()
    if code:
        chosen = [r for r in known if r.code == code.upper()]
        if not chosen:
            raise click.UsageError(f"unknown code {code!r}; `smdl rules` lists them all")
        known = chosen
    if format_ == "json":
        data = [
            {"code": r.code, "name": r.name, "severity": r.severity, "summary": r.summary, **explanation_sections(r)}
            for r in known
        ]
        click.echo(json.dumps(data, indent=2))
        return
    if not code:
        width = max(len(r.name) for r in known)
        for r in known:
            click.echo(f"{r.code}  {r.name:<{width}}  {r.severity:<7}  {r.summary}")
        return
    rule = known[0]
    parts = explanation_sections(rule)
    click.echo(f"{rule.code} {rule.name} ({rule.severity}): {rule.summary}\n")
    click.echo(parts["text"])
    for title in ("bad", "good"):
        if parts[title]:
            click.echo(f"\n{title.capitalize()}:\n")
            click.echo("\n".join("    " + line if line else "" for line in parts[title].splitlines()))
