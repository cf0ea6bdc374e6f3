"""The work of ``smdl validate``, apart from parsing its options.

:func:`execute` takes an :class:`Options` and returns the exit code, so it can be
called from the click command, from the start-up fast path in :mod:`smdl.entry`, and
from tests, without click. Which files are looked at is :mod:`smdl.validate.discover`; which
of them are specs is :mod:`smdl.language.detect`.
"""

from __future__ import annotations

import os
import sys

from smdl import exit_codes
from smdl.language.detect import SPEC_KEYS
from smdl.validate.discover import STDIN, discover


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
        specs_only=False,
        source_roots=(),
        parent=None,
        references_within=None,
    ):
        self.paths = list(paths)
        self.format = format
        self.select = [s.strip().upper() for s in select if s.strip()]
        self.ignore = [s.strip().upper() for s in ignore if s.strip()]
        self.strict = strict
        self.exit_zero = exit_zero
        self.color = color
        self.stdin_filename = stdin_filename
        self.specs_only = specs_only
        self.source_roots = list(source_roots)  # --source: check specs against the classes they name
        self.parent = parent  # a parent spec every file is merged over (smdl.validate.parent)
        self.references_within = references_within  # references may only name files below (None: the default)


def options_for(paths, sources=(), **settings) -> Options:
    """The :class:`Options` of a command line: ``--source`` roots, else ``[tool.smdl] source``.

    The click command and the start-up fast path (:mod:`smdl.entry`) both build their
    options here; a bad root raises :class:`smdl.validate.config.ConfigError`.
    """
    from smdl.validate.config import source_roots

    return Options(paths=paths, source_roots=source_roots(sources, paths), **settings)


def execute(options: Options, stdin=None, stdout=None, stderr=None) -> int:
    """Validate every path of ``options``, print the report, return the exit code."""
    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    try:
        return _execute(options, stdin, stdout, stderr)
    except KeyboardInterrupt:
        stderr.write("smdl validate: interrupted\n")
        return exit_codes.INTERRUPTED


def _execute(options: Options, stdin, stdout, stderr) -> int:
    try:
        _check_options(options)
    except UsageError as exc:
        stderr.write(f"smdl validate: error: {exc}\n")
        return exit_codes.USAGE

    from smdl.rules import RULES, SHOWN

    def code_shown(code):
        rule = RULES.get(code)
        return reported_code(code, rule.silences if rule is not None else (), options)

    token = SHOWN.set(code_shown if options.select or options.ignore else None)
    try:
        results, skipped, internal = collect(options, stdin)
    finally:
        SHOWN.reset(token)
    for result in results:
        result.diagnostics = [d for d in result.diagnostics if reported(d, options)]

    from smdl.report import Summary, formatter

    summary = Summary(results, skipped)
    color = use_color(options.color, stdout) and options.format == "text"
    if results or options.format != "text":
        stdout.write(formatter(options.format)(results, summary, color))
        stdout.flush()
    for message in internal:
        stderr.write(message + "\n")
    if not results and not internal:
        return _no_spec(summary, options, stderr)
    if options.format == "text":
        stderr.write(summary.sentence() + "\n")
    return exit_code(results, options, internal)


def _no_spec(summary, options: Options, stderr) -> int:
    """One line when nothing was a spec: fine with ``--specs-only``, else a usage error."""
    skipped = f" ({summary.skipped_phrase()})" if summary.skipped else ""
    if options.specs_only:
        if options.format == "text":
            stderr.write(f"No spec files to check{skipped}\n")
        return exit_codes.OK
    keys = ", ".join(f"`{k}`" for k in SPEC_KEYS)
    stderr.write(f"smdl validate: error: no spec files found{skipped}; a spec is a TOML or YAML file with any of {keys}\n")
    return exit_codes.USAGE


def exit_code(results, options: Options, internal=()) -> int:
    if internal or any(r.io_error for r in results):
        return exit_codes.USAGE
    if options.exit_zero:
        return exit_codes.OK
    errors = any(r.errors for r in results)
    warnings = any(r.warnings for r in results)
    return exit_codes.FINDINGS if errors or (options.strict and warnings) else exit_codes.OK


def collect(options: Options, stdin=None):
    """Validate every spec the paths name: ``(results, skipped paths, internal error messages)``.

    Each spec goes through one :class:`smdl.validate.Session` (the service every command
    uses), so each file a composed spec references is read and reported once per run.
    """
    from smdl.report import display_path
    from smdl.validate import Session, Source

    results: list = []
    skipped: list = []
    internal: list = []
    session = Session(options.source_roots, options.references_within)
    for found in discover(options.paths, skipped):
        try:
            if found.path != STDIN and session.has_reported(found.path):
                continue  # already validated as a file another spec references
            if found.path == STDIN:
                checked = _validate_stdin(options, stdin, session)
            else:
                must_check = found.explicit and not options.specs_only
                checked = session.validate(Source(found.path), options.parent, only_specs=not must_check)
        except Exception as exc:  # a bug in smdl: report it, go on with the next file
            where = display_path(found.path)
            internal.append(f"smdl: internal error while checking {where}: {exc.__class__.__name__}: {exc} (please report it)")
            continue
        if checked is None:
            skipped.append(found.path)
        else:
            results.extend(checked.results)  # the files a composed spec references, each once per run
    return results, skipped, internal


def _validate_stdin(options: Options, stdin, session):
    from smdl.language.read import read_stdin
    from smdl.validate import Checked, Source
    from smdl.validate.pipeline import FileResult

    name = options.stdin_filename or "<stdin>"
    stream = stdin if stdin is not None else sys.stdin.buffer
    source, diagnostics, io_error = read_stdin(name, stream)
    if source is None:
        return Checked(FileResult(name, diagnostics, io_error=io_error), [], [])
    return session.validate(Source(name, source.text))


def is_gate(code: str) -> bool:
    """Findings that make later checks skip: the file cannot be read, is not TOML or breaks the schema.

    These are SM001-SM099; hiding one by ``--select``/``--ignore`` would turn a file whose graph
    was never checked into "All checks passed", so they are always reported.
    """
    return code.startswith("SM0")


def reported(diagnostic, options: Options) -> bool:
    """Whether a finding is shown: always for gate findings, else by ``--select`` / ``--ignore``.

    A finding that kept a check quiet (``Diagnostic.silenced``: an SM101 for the states it
    cuts off, SM102, SM104, SM111) is shown whenever that check is selected, so
    ``--select SM106`` on a file with a typo reports the typo instead of "All checks passed".
    An ignored code is never shown; the SM106/SM107 findings an ignored SM101 held back are
    then reported as themselves (:data:`smdl.rules.SHOWN`).
    """
    return reported_code(diagnostic.code, diagnostic.silenced, options)


def reported_code(code: str, silenced, options: Options) -> bool:
    """:func:`reported` for a finding of ``code`` that keeps the codes ``silenced`` quiet."""
    if is_gate(code) or enabled(code, options):
        return True
    if ignored(code, options):
        return False
    return any(enabled(other, options) for other in silenced)


def ignored(code: str, options: Options) -> bool:
    """Whether ``--ignore`` names ``code`` (by prefix, or ``ALL``)."""
    return any(code.startswith(i) or i == "ALL" for i in options.ignore)


def enabled(code: str, options: Options) -> bool:
    """``--select`` / ``--ignore`` by code prefix (``SM1`` is every graph check); ``ALL`` is everything."""
    if options.select and not any(code.startswith(s) or s == "ALL" for s in options.select):
        return False
    return not ignored(code, options)


def _check_options(options: Options):
    from smdl.report import FORMATTERS

    if options.format not in FORMATTERS:
        raise UsageError(f"unknown format `{options.format}`; choose from {', '.join(FORMATTERS)}")
    if not options.paths:
        raise UsageError("no paths given; pass spec files, directories, or - for standard input")
    if options.select or options.ignore:
        _check_selectors(options)


def _check_selectors(options: Options):
    from smdl.rules import all_rules

    codes = [rule.code for rule in all_rules()]
    for selector in (*options.select, *options.ignore):
        if selector != "ALL" and not any(code.startswith(selector) for code in codes):
            raise UsageError(f"unknown rule selector `{selector}`; see `smdl rules`")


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
