"""The one jinja2 Environment every generator renders with (code, tests, DOT).

``StrictUndefined`` makes a misspelt template variable an error instead of empty
output. Autoescaping is off: no template is HTML. So every value a user wrote reaches
the output in one of two ways, never by pasting its text between quotes:

- in a template, through the ``py`` filter (``repr``: strings, names, lists of names);
- as text the caller made safe for its target before rendering: Python expressions
  from :func:`smdl.generate.codegen.literal.python_literal` (every value of the executor, and
  the argument values of state tests, which ``repr`` cannot always write), names in
  generated comments from ``smdl.generate.testgen.files.shown`` (``repr`` when odd), and DOT and
  Mermaid statements escaped by :mod:`smdl.generate.diagram.text`. The executor also receives
  smdl's own runtime source, copied in by AST.
"""

from __future__ import annotations

_environment = None


def environment():
    """The shared Environment, loading from the shipped ``templates/`` folder."""
    global _environment
    if _environment is None:
        import jinja2

        from smdl.resources import data_dir

        _environment = jinja2.Environment(
            loader=jinja2.FileSystemLoader(str(data_dir("templates"))),
            undefined=jinja2.StrictUndefined,
            trim_blocks=True,
            lstrip_blocks=True,
            keep_trailing_newline=True,
            autoescape=False,
        )
        _environment.filters["py"] = repr
    return _environment


def render(template_name: str, **context) -> str:
    """The text of ``templates/<template_name>`` with ``context``."""
    return environment().get_template(template_name).render(**context)
