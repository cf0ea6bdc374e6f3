"""The registry of diagnostic codes, at the bottom of smdl: it imports none of its users.

Every code smdl can emit is a :class:`Rule`, defined by the module that emits it (with
:func:`define`, or the ``@check`` decorator of a graph check). :data:`CATALOGUE` declares
those modules, in one place: :func:`get` and :func:`all_rules` load them by name when
a code is asked for, so no module imports another only to have its rules registered
(``tests/test_architecture.py`` keeps the catalogue complete). The same metadata feeds
``smdl rules``, the SARIF ``rules[]`` array and the code table in the docs
(:func:`markdown_table`).
"""

from __future__ import annotations

from contextvars import ContextVar

from smdl.rules.diagnostics import ERROR, KEY, SEVERITIES, Diagnostic

RULES: dict = {}

# Every module that defines codes, in code order of what it defines.
CATALOGUE = (
    "smdl.rules.gates",  # SM001-SM005: unreadable, syntax, schema
    "smdl.checks.transitions",
    "smdl.checks.initial",
    "smdl.checks.names",
    "smdl.checks.reachability",
    "smdl.checks.paths",
    "smdl.compose.references",  # SM113, SM114
    "smdl.language.inherit",  # SM115-SM117
    "smdl.checks.composition",
    "smdl.checks.concurrence",
    "smdl.checks.depth",  # SM129
    "smdl.source.check",  # the --source checks, SM2xx
    "smdl.source.check_args",
)


# Whether a finding of a code is shown in this run (``--select`` / ``--ignore``): a check
# that keeps quiet for a finding of another code speaks for itself when that finding is
# not shown (``smdl validate --ignore SM101`` reports the states the typo cut off as SM106).
SHOWN: ContextVar = ContextVar("smdl_shown_codes", default=None)


def shown(code: str) -> bool:
    """Whether findings of ``code`` are shown in this run (all are, outside ``smdl validate``)."""
    predicate = SHOWN.get()
    return predicate is None or predicate(code)


class Rule:
    """A diagnostic code: its slug, default severity, summary and explanation.

    The explanation is prose followed by ``Bad:`` and ``Good:`` example sections
    (see :func:`explanation_sections`).
    """

    __slots__ = ("code", "name", "severity", "summary", "explanation", "check", "needs", "silences")

    def __init__(self, code, name, severity, summary, explanation, check=None, needs=(), silences=()):
        if severity not in SEVERITIES:
            raise ValueError(f"unknown severity {severity!r}")
        self.code = code
        self.name = name
        self.severity = severity
        self.summary = summary
        self.explanation = _dedent(explanation or "")
        self.check = check
        self.needs = tuple(needs)
        self.silences = tuple(silences)

    def __repr__(self) -> str:
        return f"Rule({self.code} {self.name})"

    def __call__(self, message, key=(), anchor=KEY, position=None, subject=(), related=(), silenced=None, fix=()) -> Diagnostic:
        """Make a diagnostic of this rule; ``silenced`` defaults to the rule's ``silences``; ``fix``
        is the :class:`smdl.rules.fixes.Fix` that ends it."""
        silenced = self.silences if silenced is None else silenced
        return Diagnostic.make(self.code, self.severity, message, key, anchor, position, subject, related, silenced, fix)


def define(code, name, severity, summary, explanation="", check=None, needs=(), silences=()) -> Rule:
    if code in RULES:
        raise ValueError(f"rule {code} is defined twice")
    rule = Rule(code, name, severity, summary, explanation, check, needs, silences)
    RULES[code] = rule
    return rule


def check(code, name, severity=ERROR, summary="", needs=(), silences=()):
    """Register a graph check: ``fn(spec, facts) -> iterable of Diagnostic``.

    ``facts`` is a :class:`smdl.checks.graph.GraphFacts`: successors, reachable states,
    undefined targets with the names they probably meant, and what they cut off,
    computed once for all checks.

    ``needs`` names the parts of the model the check relies on (see
    :meth:`smdl.language.model.MachineSpec.sound`); when any is unsound because of an earlier
    finding the check is skipped, so one root cause gives one diagnostic.
    ``silences`` names the codes that a finding of this rule keeps quiet (SM102: no
    SM106/SM107 without an initial state); a check may say per finding instead
    (``rule(..., silenced=...)``). Selecting one of those codes shows the finding too, so
    a selection never turns a silenced file into a clean one.
    The function's docstring is the rule's explanation.
    """

    def register(fn):
        rule = define(code, name, severity, summary, fn.__doc__ or "", fn, needs, silences)
        fn.rule = rule
        return fn

    return register


def load_catalogue() -> None:
    """Import every module of :data:`CATALOGUE` (by name): each registers its codes."""
    import importlib

    for module in CATALOGUE:
        importlib.import_module(module)


def get(code: str) -> Rule:
    """The rule of ``code``, loading the catalogue when it is not registered yet; KeyError if unknown."""
    rule = RULES.get(code)
    if rule is None:
        load_catalogue()
        rule = RULES[code]
    return rule


def all_rules() -> list:
    """Every rule of the catalogue, sorted by code."""
    load_catalogue()
    return [RULES[code] for code in sorted(RULES)]


def markdown_table() -> str:
    """The code table of the docs (docs/commands/validate.md), made from the registry."""
    lines = ["| code | name | severity | summary |", "|---|---|---|---|"]
    for rule in all_rules():
        summary = rule.summary.replace("|", "\\|")
        lines.append(f"| {rule.code} | `{rule.name}` | {rule.severity} | {summary} |")
    return "\n".join(lines) + "\n"


def explanation_sections(rule: Rule) -> dict:
    """Split an explanation into ``{"text": ..., "bad": ..., "good": ...}``."""
    sections: dict[str, list[str]] = {"text": [], "bad": [], "good": []}
    current = "text"
    for line in rule.explanation.splitlines():
        marker = line.strip().lower()
        if marker in ("bad:", "good:"):
            current = marker[:-1]
            continue
        sections[current].append(line)
    return {k: _dedent("\n".join(v)).strip("\n") for k, v in sections.items()}


def _dedent(text: str) -> str:
    lines = text.splitlines()
    if not lines:
        return ""
    first, rest = lines[0].strip(), lines[1:]
    indents = [len(line) - len(line.lstrip()) for line in rest if line.strip()]
    cut = min(indents) if indents else 0
    body = [line[cut:] for line in rest]
    return "\n".join([first, *body]).strip("\n") if first else "\n".join(body).strip("\n")
