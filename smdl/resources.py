"""Where the shipped data folders (``schemas/``, ``templates/``) are at run time.

In a wheel they sit inside the package (``smdl/schemas``); in a source checkout or an
editable install they sit beside it at the project root. ``importlib.resources`` would
cost more start-up time than the whole validation of a small spec, so we look at the
two known places directly.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """Return the folder ``name`` (``"schemas"`` or ``"templates"``) shipped with smdl."""
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"smdl is installed without its {name!r} folder")


def schema_path(name: str = "smdl-spec.schema.json") -> Path:
    return data_dir("schemas") / name
