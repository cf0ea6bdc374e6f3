"""The one jinja2 Environment every generator renders with (code, tests, DOT).

``StrictUndefined`` makes a misspelt template variable an error instead of empty
output. Values reach generated Python only through the ``py`` filter (``repr``), never
by pasting text between quotes.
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
    return environment().get_template(template_name).render(**context)
