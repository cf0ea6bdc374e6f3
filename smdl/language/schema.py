"""Check the parsed (neutral) document against the JSON Schema in ``schemas/`` (before the model is built).

Two validators read the same schema. A compiled one answers "valid or not" fast,
which is all a clean file needs: it is generated from the schema by fastjsonschema
into :mod:`smdl.language._schema_validator` and shipped, so start-up neither imports
fastjsonschema nor compiles (``python -m smdl.language.schema_compile`` after editing the
schema; a test keeps the two in sync). Only when it says no does the full jsonschema
validator run to list every problem, which is translated here into SM003 (missing
key), SM004 (wrong type or form) and SM005 (unknown key), worded in the dialect's
terms (:class:`smdl.language.dialects.Words`: table, key, array for TOML) rather than JSON
Schema terms.
"""

from __future__ import annotations

from contextvars import ContextVar

from smdl.rules.diagnostics import KEY, TABLE, VALUE, name
from smdl.rules.fixes import rename
from smdl.rules.gates import MISSING_KEY, UNKNOWN_KEY, WRONG_TYPE  # noqa: F401  (SM003-SM005, also for the schema's users)
from smdl.rules.suggest import closest

_WORDS: ContextVar = ContextVar("smdl_schema_words", default=None)


def current_words():
    """How the messages being made name things: the checked dialect's :class:`~smdl.language.dialects.Words`."""
    chosen = _WORDS.get()
    if chosen is None:
        from smdl.language.dialects.base import TOML_WORDS

        return TOML_WORDS
    return chosen


class _TypeNames:
    """JSON Schema type -> how a message names it, in the current dialect's words."""

    _FIXED = {
        "string": "a string",
        "boolean": "a boolean (`true` or `false`)",
        "integer": "an integer",
        "number": "a number",
    }

    def get(self, kind, default=None):
        if kind == "array":
            return current_words().a(current_words().array)
        if kind == "object":
            return current_words().a(current_words().table)
        return self._FIXED.get(kind, default)


_TYPE_NAMES = _TypeNames()

# Forms the schema's `pattern`s stand for, by the key they apply to.
_FORMS = {
    "state_module_name": "a dotted Python module name such as `pkg.module` (no spaces or line breaks)",
    "state_class_name": "a Python class name such as `MoveBase`",
}

_schema_cache: dict = {}


def load_schema() -> dict:
    """The spec schema as a dict (read once per process)."""
    if "schema" not in _schema_cache:
        import json

        from smdl.resources import schema_path

        with open(schema_path(), encoding="utf-8") as handle:
            _schema_cache["schema"] = json.load(handle)
    return _schema_cache["schema"]


def _fast_validator():
    """The shipped compiled validator and the exception it raises for invalid documents."""
    if "fast" not in _schema_cache:
        from smdl.language import _schema_validator as compiled

        _schema_cache["fast"] = (compiled.validate, compiled.JsonSchemaValueException)
    return _schema_cache["fast"]


def is_valid(document) -> bool:
    """Whether ``document`` satisfies the schema (fast path, no details)."""
    validate, failure = _fast_validator()
    try:
        validate(document)
    except failure:
        return False
    except (RecursionError, TypeError, ValueError):
        return False
    return True


def check(document, words=None) -> list:
    """Schema diagnostics for a parsed document (``[]`` when it is valid), in ``words``."""
    if is_valid(document):
        return []
    return explain(document, words)


# Keys of composition (nested machines, concurrences, machine inheritance): only a dialect
# whose `composes` is true may use them (the composition session reads TOML files only).
COMPOSITION_TOP = ("extends", "machines", "parameters")
COMPOSITION_STATE = ("machine", "concurrence")


def composition_keys(document, words) -> list:
    """SM005 for each composition key of ``document``, read in a dialect that does not compose.

    Without it such a spec passed validation and then `run`, `generate` and `export`
    had no machine to use.
    """
    if not isinstance(document, dict):
        return []
    found: list = [((key,), "at the top level") for key in COMPOSITION_TOP if key in document]
    states = document.get("state_descriptions")
    if isinstance(states, dict):
        for state, body in states.items():
            if isinstance(body, dict):
                where = f"in {words.table} `{words.format_key(('state_descriptions', state))}`"
                found.extend((("state_descriptions", state, key), where) for key in COMPOSITION_STATE if key in body)
    return [
        UNKNOWN_KEY(f"Unknown key {name(path[-1])} {where}: {words.language} specs do not compose: nested "
                    "machines, concurrences, `extends`, `machines` and `parameters` need a TOML spec (`smdl convert` writes one)", path)
        for path, where in found
    ]


def explain(document, words=None) -> list:
    """Every schema problem of ``document``, as diagnostics (the slow, complete path)."""
    import jsonschema  # type: ignore[import-untyped]

    validator = jsonschema.Draft7Validator(load_schema())
    diagnostics = []
    token = _WORDS.set(words)
    try:
        for error in validator.iter_errors(document):
            diagnostics.extend(_translate(error))
    finally:
        _WORDS.reset(token)
    return _unique(diagnostics)


def _translate(error):
    path = tuple(error.absolute_path)
    kind = error.validator
    if "propertyNames" in error.relative_schema_path:
        yield _bad_key(path, error)
    elif kind == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        for key in sorted(set(error.instance) - set(allowed)):
            yield _unknown_key(path, key, allowed, error.instance)
    elif kind == "required":
        # A conditional branch (`if`/`else`) names no properties: judge against every key of the language.
        unknown = set(error.instance) - set(error.schema.get("properties") or _every_key())
        for key in error.validator_value:
            # A misspelt required key (`trasitions`) is one finding: SM005 says what was meant.
            if key not in error.instance and not _misspelt(key, unknown):
                # The key path names the missing key; its TABLE anchor falls back to the table.
                yield MISSING_KEY(_missing_message(path, key), path + (key,), TABLE)
    elif kind == "type":
        expected = error.validator_value
        expected = expected if isinstance(expected, str) else expected[0]
        message = f"{_where(path)} must be {_TYPE_NAMES.get(expected, expected)}, not {_describe(error.instance)}"
        yield WRONG_TYPE(message, path, VALUE)
    elif kind == "minLength":
        yield WRONG_TYPE(f"{_where(path)} must not be empty", path, VALUE)
    elif kind == "pattern":
        field = next((part for part in reversed(path) if isinstance(part, str)), "")
        form = _FORMS.get(field, f"of the form `{error.validator_value}`")
        yield WRONG_TYPE(f"{_where(path)} must be {form}, not {name(error.instance)}", path, VALUE)
    elif kind == "enum":
        choices = ", ".join(f"`{_literal(v)}`" for v in error.validator_value)
        only = "can only be" if len(error.validator_value) == 1 else "must be one of"
        # `false` where only `true` may stand is named as it is written: "not a boolean" would contradict it
        given = f"`{_literal(error.instance)}`" if isinstance(error.instance, bool) else _describe(error.instance)
        yield WRONG_TYPE(f"{_where(path)} {only} {choices}, not {given}", path, VALUE)
    else:  # a keyword this translation does not know yet: still a finding, worded by jsonschema
        yield WRONG_TYPE(f"{_where(path)}: {error.message}", path, VALUE)


def _literal(value) -> str:
    return "true" if value is True else "false" if value is False else str(value)


def _every_key() -> frozenset:
    """Every property name the schema defines anywhere (cached)."""
    if "keys" not in _schema_cache:
        keys: set = set()
        stack = [load_schema()]
        while stack:
            node = stack.pop()
            if isinstance(node, dict):
                if isinstance(node.get("properties"), dict):
                    keys.update(node["properties"])
                stack.extend(node.values())
            elif isinstance(node, list):
                stack.extend(node)
        _schema_cache["keys"] = frozenset(keys)
    return _schema_cache["keys"]


# What the keys of a table name, for messages about a key of the wrong form.
_KEY_MEANS = {"transitions": "an outcome name", "state_descriptions": "a state name"}


def _bad_key(path, error):
    """A key of the wrong form (``propertyNames``): the error's instance is the key itself."""
    key = error.instance
    words = current_words()
    what = _KEY_MEANS.get(path[-1] if path else "", "a key")
    if error.validator == "minLength":
        message = f"Empty key in {words.table} `{words.format_key(path)}`: {what} must not be empty"
    else:
        message = f"Key {name(key)} in {words.table} `{words.format_key(path)}` is not {what}: {error.message}"
    return WRONG_TYPE(message, path + (key,), KEY)


def _unknown_key(path, key, allowed, present=()):
    where = f"in {current_words().table} `{current_words().format_key(path)}`" if path else "at the top level"
    meant = closest(key, allowed)
    hint = f"; did you mean {name(meant)}?" if meant is not None else ""
    message = f"Unknown key {name(key)} {where}{hint}"
    if not hint and path and path[0] == "state_descriptions" and len(path) == 2:
        message += _arguments_hint(path)
    fix = rename(key, meant) if meant is not None and meant not in present else ()
    return UNKNOWN_KEY(message, path + (key,), fix=fix)


def _arguments_hint(path) -> str:
    """Where a state's arguments belong, in the dialect's own form."""
    words = current_words()
    if words.language == "TOML":
        return f"; arguments of a state go in `[{words.format_key(path + ('arguments',))}]`"
    return f"; arguments of a state go in its `arguments` {words.array}"


def _missing_message(path, key):
    where = f"{current_words().table} `{current_words().format_key(path)}`" if path else "the top level of the file"
    return f"Missing required key `{key}` in {where}"


def _misspelt(key, unknown) -> bool:
    """Whether one of the ``unknown`` keys of a table is a close misspelling of ``key``."""
    import difflib

    return any(difflib.get_close_matches(candidate, [key], n=1, cutoff=0.6) for candidate in unknown)


def _unique(diagnostics):
    seen = set()
    out = []
    for diagnostic in diagnostics:
        marker = (diagnostic.code, diagnostic.key, diagnostic.message)
        if marker not in seen:
            seen.add(marker)
            out.append(diagnostic)
    return out


def _where(path) -> str:
    return f"`{current_words().format_key(path)}`" if path else "The file"


def _describe(value) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"the string {name(value)}" if len(value) <= 40 else "a string"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, dict):
        return current_words().a(current_words().table)
    if isinstance(value, list):
        return current_words().a(current_words().array)
    return f"a {type(value).__name__.replace('datetime', 'date-time')}"
