"""The registry of diagnostic codes.

Every code smdl can emit is a :class:`Rule` registered here, by the stage that emits
it (read, parse, schema) or by the ``@check`` decorator on a graph check. The same
metadata feeds ``smdl rules``, the SARIF ``rules[]`` array and the docs.
"""

from __future__ import annotations

from contextvars import ContextVar

from smdl.diagnostics import ERROR, KEY, SEVERITIES, Diagnostic

RULES: dict = {}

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

    def __call__(self, message, key=(), anchor=KEY, position=None, subject=(), related=(), silenced=None) -> Diagnostic:
        """Make a diagnostic of this rule; ``silenced`` defaults to the rule's ``silences``."""
        silenced = self.silences if silenced is None else silenced
        return Diagnostic.make(self.code, self.severity, message, key, anchor, position, subject, related, silenced)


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
    :meth:`smdl.model.MachineSpec.sound`); when any is unsound because of an earlier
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


def all_rules() -> list:
    """Every registered rule, sorted by code (imports every stage that defines rules)."""
    import smdl.checks  # noqa: F401  (registers the graph checks)
    import smdl.checks.code  # noqa: F401  (the --source checks)
    import smdl.compose.references  # noqa: F401  (references: SM113, SM114)
    import smdl.inherit  # noqa: F401  (inheritance: SM115-SM117)
    import smdl.parse  # noqa: F401
    import smdl.read  # noqa: F401
    import smdl.schema  # noqa: F401

    return [RULES[code] for code in sorted(RULES)]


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
