"""``smdl validate --fix`` / ``--diff``: fix the specs the paths name, then report what remains.

Each spec is fixed on its own (:func:`smdl.validate.fix.fix_text`, validated through the one
service after every round) and written atomically; the report of what remains is then the
ordinary ``smdl validate`` run (:func:`smdl.lint.execute`) over the same paths, so its
output, formats and exit code are those of a plain run. ``--diff`` writes nothing: it prints
a unified diff of each file that would change and exits 1 when one would. A spec read from
``-`` (standard input) is printed fixed on standard output, the report going to standard error.
"""

from __future__ import annotations

import sys

from smdl import exit_codes

_BOM = "\ufeff"


def execute(options, diff: bool = False, unsafe: bool = False, stdin=None, stdout=None, stderr=None) -> int:
    """Fix (or with ``diff`` show the fixes of) every spec of ``options``; the exit code."""
    from smdl import lint

    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    try:
        lint._check_options(options)
        if "-" in options.paths and len(options.paths) > 1:
            raise lint.UsageError("--fix and --diff read standard input (-) only on its own")
    except lint.UsageError as exc:
        stderr.write(f"smdl validate: error: {exc}\n")
        return exit_codes.USAGE
    try:
        if options.paths == ["-"]:
            return _stdin(options, diff, unsafe, stdin, stdout, stderr)
        return _files(options, diff, unsafe, stdout, stderr)
    except KeyboardInterrupt:
        stderr.write("smdl validate: interrupted\n")
        return exit_codes.INTERRUPTED


def _files(options, diff, unsafe, stdout, stderr) -> int:
    from smdl.fileio import write_atomic
    from smdl.language.read import read_path
    from smdl.report import display_path
    from smdl.validate.discover import discover

    # the fixed-findings lines go where the report goes, so a json or sarif document stays whole
    notes = stdout if options.format == "text" and not diff else stderr
    changed = 0
    fixed = 0
    for found in discover(options.paths, []):
        source, _, _ = read_path(found.path)
        if source is None:
            continue  # the report says why
        only_specs = not found.explicit or options.specs_only
        text, applied = _fix(options, found.path, source.text, unsafe, only_specs)
        if text == source.text:
            continue
        changed += 1
        fixed += len(applied)
        shown = display_path(found.path)
        if diff:
            stdout.write(unified(source.text, text, shown))
            continue
        try:
            write_atomic(found.path, (_BOM if _has_bom(found.path) else "") + text)
        except OSError as exc:
            stderr.write(f"smdl validate: error: cannot write {shown}: {exc.strerror or exc}\n")
            return exit_codes.USAGE
        for item in applied:
            notes.write(f"{shown}: {item}\n")
    stdout.flush()
    if diff:
        if changed:
            stderr.write(f"Would fix {_findings(fixed)} in {changed} {'file' if changed == 1 else 'files'}\n")
        else:
            stderr.write("No fixes to apply\n")
        return exit_codes.FINDINGS if changed else exit_codes.OK
    from smdl.lint import execute as report

    return report(options, stdout=stdout, stderr=stderr)


def _stdin(options, diff, unsafe, stdin, stdout, stderr) -> int:
    import io

    from smdl.language.read import decode
    from smdl.lint import execute as report

    name = options.stdin_filename or "<stdin>"
    stream = stdin if stdin is not None else sys.stdin.buffer
    try:
        data = stream.read()
    except OSError:
        data = None
    source = decode(name, data)[0] if data is not None else None
    if source is None:  # unreadable or not UTF-8: the plain report says so
        return report(options, stdin=io.BytesIO(data or b""), stdout=stderr, stderr=stderr)
    text, applied = _fix(options, name, source.text, unsafe, False)
    if diff:
        if text != source.text:
            stdout.write(unified(source.text, text, name))
            stdout.flush()
            stderr.write(f"Would fix {_findings(len(applied))} in 1 file\n")
            return exit_codes.FINDINGS
        stderr.write("No fixes to apply\n")
        return exit_codes.OK
    stdout.write(text)
    stdout.flush()
    for item in applied:
        stderr.write(f"{name}: {item}\n")
    fixed = text.encode("utf-8", errors="surrogatepass")
    return report(options, stdin=io.BytesIO(fixed), stdout=stderr, stderr=stderr)


def _fix(options, path, text, unsafe, only_specs):
    from smdl import lint
    from smdl.rules import RULES, SHOWN
    from smdl.validate import Session
    from smdl.validate.fix import fix_text, validator

    def code_shown(code):
        rule = RULES.get(code)
        return lint.reported_code(code, rule.silences if rule is not None else (), options)

    def session():
        return Session(options.source_roots, options.references_within)

    first = session().validate(_source(path, text), options.parent, only_specs=only_specs)
    if first is None:
        return text, []  # not a spec
    findings = validator(session, path, options.parent)

    def shown_findings(candidate):
        token = SHOWN.set(code_shown if options.select or options.ignore else None)
        try:
            return [d for d in findings(candidate) if lint.reported(d, options)]
        finally:
            SHOWN.reset(token)

    return fix_text(text, shown_findings, unsafe)


def _source(path, text):
    from smdl.validate import Source

    return Source(path, text)


def _has_bom(path) -> bool:
    try:
        with open(path, "rb") as handle:
            return handle.read(3) == _BOM.encode("utf-8")
    except OSError:
        return False


def _findings(count: int) -> str:
    return f"{count} finding" if count == 1 else f"{count} findings"


def unified(before: str, after: str, path: str) -> str:
    """A unified diff of one file, as ``diff -u`` and ``ruff --diff`` print it."""
    import difflib  # only for --diff

    lines = difflib.unified_diff(_lines(before), _lines(after), path, path)
    out = []
    for line in lines:
        out.append(line if line.endswith("\n") else line + "\n\\ No newline at end of file\n")
    return "".join(out)


def _lines(text: str) -> list:
    """Lines cut at newlines only (TOML and YAML know no other line break), each with its newline."""
    parts = text.split("\n")
    out = [part + "\n" for part in parts[:-1]]
    if parts[-1]:
        out.append(parts[-1])
    return out
