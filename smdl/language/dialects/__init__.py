"""Input languages ("dialects") behind one small interface, chosen by file name.

The pipeline reads bytes, decodes them (:mod:`smdl.language.read`), then hands the text to a
:class:`Dialect`: it parses the text into the NEUTRAL document (the TOML-shaped dict
the schema and the model read), says whether a document is a spec, locates key paths
for the findings that need a position, and says how messages name its structures.
Nothing after parsing knows which dialect wrote the spec. A second input language is
one more module here, registered in ``_REGISTRY`` with its claim by file name.
"""

from __future__ import annotations

import os

from smdl.language.dialects.base import TOML_WORDS, Words, claims_toml, claims_yaml

TYPE_CHECKING = False  # not typing's: importing typing costs start-up time
if TYPE_CHECKING:
    from smdl.language.dialects._protocols import Dialect, Locator

__all__ = ["DIALECTS", "TOML_WORDS", "Dialect", "Locator", "Words", "choose", "default", "for_path"]


# Every dialect, in the order they are asked: (module, attribute, its claim by file name).
# A dialect is imported only when a file it claims is read: a TOML spec never loads PyYAML.
_REGISTRY = (
    ("smdl.language.dialects.toml", "TOML", claims_toml),
    ("smdl.language.dialects.yaml", "DIALECT", claims_yaml),
)


def _load(module: str, attribute: str):
    import importlib

    return getattr(importlib.import_module(module), attribute)


def __getattr__(name: str):
    if name in ("Dialect", "Locator"):
        from smdl.language.dialects import _protocols

        return getattr(_protocols, name)
    if name == "DIALECTS":  # every dialect, loaded
        return [_load(module, attribute) for module, attribute, _ in _REGISTRY]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def for_path(path: str):
    """The dialect that claims ``path`` by its file name, or None."""
    base = os.path.basename(path)
    for module, attribute, claims in _REGISTRY:
        if claims(base):
            return _load(module, attribute)
    return None


def default():
    """The dialect of text whose name claims none (stdin, ``<string>``): TOML."""
    return _load(*_REGISTRY[0][:2])


def choose(path: str, dialect=None):
    """``dialect`` if given, else the one ``path`` names, else the default."""
    return dialect or for_path(path) or default()
