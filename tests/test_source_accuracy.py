"""Accuracy of the ``--source`` checks: patterns of real robot code the readers must follow.

Each case is a small hand-made source text, built after what the audit against the
real robot code found; the corpus checks at the end run the same on the real files.
"""

from __future__ import annotations

import textwrap

import pytest

from smdl.model import StateSpec
from smdl.source import Lookup, Project, lookup


def facts_of(tmp_path, files, module="pkg.states", cls="S"):
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    found = lookup(Project([str(tmp_path)]), StateSpec("A", module, cls))
    assert found.status == Lookup.FOUND
    return found.facts


# --- 1. declared output keys passed through `x or []` and the like -----------------------

BASE = """
import smach

class Base(smach.State):
    def __init__(self, outcomes, input_keys=None, output_keys=None):
{body}

class S(Base):
    def __init__(self, **kwargs):
        Base.__init__(self, outcomes=['done']{child})

    def execute(self, userdata):
        return 'done'
"""

# (base constructor body, arguments the child passes, declared writes or None for "any")
OUTPUT_KEYS = {
    "or-empty": ("smach.State.__init__(self, outcomes, output_keys=output_keys or [])", "", set()),
    "or-empty-given": ("smach.State.__init__(self, outcomes, output_keys=output_keys or [])", ", output_keys=['k']", {"k"}),
    "if-else": ("smach.State.__init__(self, outcomes, output_keys=output_keys if output_keys else [])", "", set()),
    "if-else-given": ("smach.State.__init__(self, outcomes, output_keys=output_keys if output_keys else [])",
                      ", output_keys=['k']", {"k"}),
    "is-none": ("smach.State.__init__(self, outcomes, output_keys=[] if output_keys is None else output_keys)", "", set()),
    "is-not-none-given": ("smach.State.__init__(self, outcomes, output_keys=output_keys if output_keys is not None else [])",
                          ", output_keys=('k', 'j')", {"k", "j"}),
    "not": ("smach.State.__init__(self, outcomes, output_keys=[] if not output_keys else output_keys)", "", set()),
    "list-or-tuple": ("smach.State.__init__(self, outcomes, output_keys=list(output_keys or ()))", "", set()),
    "list-or-tuple-given": ("smach.State.__init__(self, outcomes, output_keys=list(output_keys or ()))",
                            ", output_keys=['k']", {"k"}),
    "and-falsy": ("smach.State.__init__(self, outcomes, output_keys=output_keys and list(output_keys) or [])", "", set()),
    "reassigned-first": ("output_keys = output_keys or []\n        smach.State.__init__(self, outcomes, output_keys=output_keys)",
                         "", set()),
    "reassigned-from-local": ("keys = ['fixed']\n        smach.State.__init__(self, outcomes, output_keys=keys + (output_keys or []))",
                              ", output_keys=['k']", {"fixed", "k"}),
    # dynamic: nothing can be said, the state may write any key
    "or-unknown": ("smach.State.__init__(self, outcomes, output_keys=output_keys or self.load())", "", None),
    "if-unknown-test": ("smach.State.__init__(self, outcomes, output_keys=[] if self.quiet else ['x'])", "", None),
    "is-between-lists": ("smach.State.__init__(self, outcomes, output_keys=[] if output_keys is [] else ['x'])",
                         ", output_keys=[]", None),
    "reassigned-in-branch": ("if input_keys:\n            output_keys = ['other']\n"
                             "        smach.State.__init__(self, outcomes, output_keys=output_keys or [])", "", None),
    "augmented": ("output_keys = ['a']\n        output_keys += self.more()\n"
                  "        smach.State.__init__(self, outcomes, output_keys=output_keys)", "", None),
    "reassigned-twice": ("output_keys = ['a']\n        for output_keys in self.many():\n            pass\n"
                         "        smach.State.__init__(self, outcomes, output_keys=output_keys)", "", None),
}


@pytest.mark.parametrize("case", sorted(OUTPUT_KEYS))
def test_declared_output_keys_through_defaults(tmp_path, case):
    body, child, writes = OUTPUT_KEYS[case]
    text = BASE.format(body="        " + body, child=child)
    facts = facts_of(tmp_path, {"pkg/states.py": text})
    assert facts.outcomes == {"done"}
    assert facts.userdata.writes == writes


def test_a_reassignment_after_the_call_does_not_change_it(tmp_path):
    body = "smach.State.__init__(self, outcomes, output_keys=output_keys or [])\n        output_keys = ['late']"
    facts = facts_of(tmp_path, {"pkg/states.py": BASE.format(body="        " + body, child="")})
    assert facts.userdata.writes == set()


def test_outcomes_computed_before_the_call_are_followed(tmp_path):
    # before, the parameter's default stood for the reassigned name: outcomes {done} only,
    # and a transition for `failed` would have been a false SM203
    text = """
    import smach
    class Base(smach.State):
        def __init__(self, outcomes=['done'], extra=None):
            outcomes = outcomes + ['failed'] + (extra or [])
            smach.State.__init__(self, outcomes)
    class S(Base):
        def __init__(self):
            Base.__init__(self, extra=['aborted'])
    """
    assert facts_of(tmp_path, {"pkg/states.py": text}).outcomes == {"done", "failed", "aborted"}


def findings(tmp_path, files, spec="m.toml", **options):
    """``(code, line, message)`` of every finding of ``spec`` validated with ``--source tmp_path``."""
    from smdl.lint import Options, collect

    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    results, _, internal = collect(Options([str(tmp_path / spec)], source_roots=[str(tmp_path)], **options))
    assert not internal
    return sorted((d.code, d.line, d.message) for r in results for d in r.diagnostics)


TWO_STATES = """
sm_id = "m"
states = ["A", "B"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "pkg.states"
state_class_name = "{first}"
transitions = {{ done = "B" }}
initial_state = true

[state_descriptions.B]
state_module_name = "pkg.states"
state_class_name = "{second}"
transitions = {{ done = "DONE" }}
"""

WRITER_READER = """
import smach

class Base(smach.State):
    def __init__(self, outcomes, input_keys=None, output_keys=None):
        smach.State.__init__(self, outcomes=outcomes, input_keys=input_keys or [], output_keys=output_keys or [])

class Writer(Base):
    def __init__(self, **kwargs):
        Base.__init__(self, outcomes=['done'], output_keys=['made'])

    def execute(self, userdata):
        return 'done'

class Quiet(Base):
    def __init__(self, **kwargs):
        Base.__init__(self, outcomes=['done'])

    def execute(self, userdata):
        return 'done'

class Reader(Base):
    def __init__(self, **kwargs):
        Base.__init__(self, outcomes=['done'])

    def execute(self, userdata):
        wanted = userdata.wanted
        made = userdata.made
        return 'done'
"""


def test_sm208_after_a_base_that_passes_output_keys_or_empty(tmp_path):
    files = {"pkg/states.py": WRITER_READER, "m.toml": TWO_STATES.format(first="Writer", second="Reader")}
    found = findings(tmp_path, files)
    assert [(code, line) for code, line, _ in found] == [("SM208", 12)]
    assert "reads userdata `wanted`" in found[0][2]
    files["m.toml"] = TWO_STATES.format(first="Quiet", second="Reader")
    ((code, line, message),) = findings(tmp_path, files)
    assert (code, line) == ("SM208", 12) and "reads userdata `made`, `wanted`" in message
