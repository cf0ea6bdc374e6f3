"""The work of ``smdl validate``, apart from parsing its options.

:func:`execute` takes an :class:`Options` and returns the exit code, so it can be
called from the click command, from the start-up fast path in :mod:`smdl.entry`, and
from tests, without click.
"""

from __future__ import annotations

import os
import sys

from smdl.pipeline import FileResult, validate_path, validate_text

EXIT_OK = 0
EXIT_FINDINGS = 1
EXIT_USAGE = 2

# Folders never searched when a directory is given.
_SKIP_DIRS = frozenset({".git", ".hg", ".svn", ".tox", ".nox", ".venv", "venv", "node_modules", "__pycache__", "build", "dist"})
_SPEC_MARKER = "state_descriptions"


class UsageError(Exception):
    """Bad options; the message is shown to the user and the exit code is 2."""


class Options:
    """Options of one validate run (defaults are those of the command line)."""

    def __init__(
        self,
        paths=(),
        format="text",
        select=(),
        ignore=(),
        strict=False,
        exit_zero=False,
        color="auto",
        stdin_filename=None,
        parent=None,
    ):
        self.paths = list(paths)
        self.format = format
        self.select = [s.strip().upper() for s in select if s.strip()]
        self.ignore = [s.strip().upper() for s in ignore if s.strip()]
        self.strict = strict
        self.exit_zero = exit_zero
        self.color = color
        self.stdin_filename = stdin_filename
        self.parent = parent  # a parent spec every file is merged over (smdl.resolve)


def execute(options: Options, stdin=None, stdout=None, stderr=None) -> int:
    """Validate every path of ``options``, print the report, return the exit code."""
    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    try:
        _check_selectors(options)
        from smdl.report import FORMATTERS

        if options.format not in FORMATTERS:
            raise UsageError(f"unknown format {options.format!r}; choose from {', '.join(FORMATTERS)}")
        if not options.paths:
            raise UsageError("no paths given; pass spec files, directories, or - for standard input")
    except UsageError as exc:
        stderr.write(f"smdl validate: error: {exc}\n")
        return EXIT_USAGE

    results, skipped, internal = collect(options, stdin)
    for result in results:
        result.diagnostics = [d for d in result.diagnostics if enabled(d.code, options)]

    from smdl.report import Summary, formatter

    summary = Summary(results, skipped)
    color = use_color(options.color, stdout) and options.format == "text"
    stdout.write(formatter(options.format)(results, summary, color))
    stdout.flush()
    if options.format == "text":
        stderr.write(summary.sentence() + "\n")
    if not results and not internal:
        stderr.write("smdl validate: error: no spec files found (a spec is a TOML file with `state_descriptions`)\n")
        return EXIT_USAGE
    for message in internal:
        stderr.write(message + "\n")
    return exit_code(results, options, internal)


def exit_code(results, options: Options, internal=()) -> int:
    if internal or any(r.io_error for r in results):
        return EXIT_USAGE
    if options.exit_zero:
        return EXIT_OK
    errors = any(r.errors for r in results)
    warnings = any(r.warnings for r in results)
    return EXIT_FINDINGS if errors or (options.strict and warnings) else EXIT_OK


def collect(options: Options, stdin=None):
    """Validate every spec the paths name: ``(results, skipped paths, internal error messages)``."""
    results, skipped, internal = [], [], []
    for path, explicit in discover(options.paths):
        try:
            if path == "-":
                result = _validate_stdin(options, stdin)
            else:
                result = _validate_file(path, explicit, options.parent)
        except Exception as exc:  # a bug in smdl: report it, go on with the next file
            internal.append(f"smdl: internal error while checking {path}: {exc.__class__.__name__}: {exc} (please report it)")
            continue
        if result is None:
            skipped.append(path)
        else:
            results.append(result)
    return results, skipped, internal


def _validate_file(path: str, explicit: bool, parent=None):
    """Validate a file; None when it was found in a directory and is not a spec."""
    if parent is not None:
        from smdl.resolve import validate_file

        return validate_file(path, parent)
    if explicit:
        return validate_path(path)
    from smdl.read import read_path

    source, diagnostics, io_error = read_path(path)
    if source is None:
        return FileResult(path, diagnostics, io_error=io_error)
    if _SPEC_MARKER not in source.text:
        return None
    return validate_text(source.text, path)


def _validate_stdin(options: Options, stdin):
    from smdl.read import read_stdin

    name = options.stdin_filename or "<stdin>"
    stream = stdin if stdin is not None else sys.stdin.buffer
    source, diagnostics, io_error = read_stdin(name, stream)
    if source is None:
        return FileResult(name, diagnostics, io_error=io_error)
    return validate_text(source.text, name)


def discover(paths):
    """``(path, explicit)`` for each file to check; directories are searched recursively."""
    from smdl.read import is_spec_candidate

    for path in paths:
        if path != "-" and os.path.isdir(path):
            for root, dirs, files in os.walk(path):
                dirs[:] = sorted(d for d in dirs if d not in _SKIP_DIRS and not d.startswith("."))
                for filename in sorted(files):
                    if is_spec_candidate(filename):
                        yield os.path.join(root, filename), False
        else:
            yield path, True


def enabled(code: str, options: Options) -> bool:
    """``--select`` / ``--ignore`` by code prefix (``SM1`` is every graph check); ``ALL`` is everything."""
    if options.select and not any(code.startswith(s) or s == "ALL" for s in options.select):
        return False
    return not any(code.startswith(i) or i == "ALL" for i in options.ignore)


def _check_selectors(options: Options):
    if not options.select and not options.ignore:
        return
    from smdl.rules import all_rules

    codes = [rule.code for rule in all_rules()]
    for selector in (*options.select, *options.ignore):
        if selector != "ALL" and not any(code.startswith(selector) for code in codes):
            raise UsageError(f"unknown rule selector {selector!r}; see `smdl rules`")


def use_color(choice: str, stream) -> bool:
    """``auto``: a terminal and ``NO_COLOR`` unset or empty; ``always`` / ``never`` as said."""
    if choice == "always":
        return True
    if choice == "never":
        return False
    if os.environ.get("NO_COLOR"):
        return False
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())
