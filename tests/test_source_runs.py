"""`--source` over many specs and many runs of one process: what is read once per run gives the findings of a fresh read."""

from __future__ import annotations

import os
import textwrap

import pytest
from conftest import CORPUS

from smdl.lint import Options, collect
from smdl.source import Project

SPEC = """
sm_id = "{sm_id}"
states = ["A"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "{module}"
state_class_name = "{cls}"
transitions = {{ {transitions} }}
initial_state = true
"""

STATES = """
import smach

class Go(smach.State):
    def __init__(self, **kwargs):
        smach.State.__init__(self, outcomes=['done', 'lost'])
        self.speed = kwargs.get('speed', 1)

    def execute(self, userdata):
        return 'done'
"""


def workspace(tmp_path):
    pkg = tmp_path / "code" / "pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    (pkg / "states.py").write_text(textwrap.dedent(STATES), encoding="utf-8")
    return tmp_path / "code"


def spec(tmp_path, name, module="pkg.states", cls="Go", transitions='done = "DONE"'):
    path = tmp_path / f"{name}.toml"
    path.write_text(SPEC.format(sm_id=name, module=module, cls=cls, transitions=transitions), encoding="utf-8")
    return str(path)


def findings(paths, code):
    results, _, internal = collect(Options(list(paths), source_roots=[str(code)]))
    assert not internal
    return {r.path: [(d.code, d.line, d.column, d.message, d.related) for d in r.diagnostics] for r in results}


def bump(path):
    """Give ``path`` a modification time no earlier run saw (a coarse clock must not hide an edit)."""
    info = os.stat(path)
    os.utime(path, ns=(info.st_atime_ns, info.st_mtime_ns + 10_000_000_000))


@pytest.fixture(autouse=True)
def _cold():
    Project.forget()
    yield
    Project.forget()


def test_a_module_changed_between_two_runs_is_read_again(tmp_path):
    code = workspace(tmp_path)
    one = spec(tmp_path, "one")
    first = findings([one], code)
    assert [f[:2] for f in first[one]] == [("SM204", 6)]  # `lost` has no transition
    states = code / "pkg" / "states.py"
    states.write_text(textwrap.dedent(STATES).replace("'done', 'lost'", "'done'"), encoding="utf-8")
    bump(states)
    assert findings([one], code)[one] == []
    Project.forget()
    assert findings([one], code)[one] == []  # as a fresh read says


def test_an_edit_that_keeps_the_size_is_read_again(tmp_path):
    # the same size: the modification time alone tells the edit
    code = workspace(tmp_path)
    one = spec(tmp_path, "one")
    assert [f[0] for f in findings([one], code)[one]] == ["SM204"]
    states = code / "pkg" / "states.py"
    states.write_text(textwrap.dedent(STATES).replace("'lost'", "'done'"), encoding="utf-8")
    bump(states)
    assert findings([one], code)[one] == []


def test_a_module_added_between_two_runs_is_found(tmp_path):
    code = workspace(tmp_path)
    one = spec(tmp_path, "one", module="pkg.later")
    assert [f[0] for f in findings([one], code)[one]] == ["SM201"]
    (code / "pkg" / "later.py").write_text(textwrap.dedent(STATES), encoding="utf-8")
    bump(code / "pkg")
    assert [f[0] for f in findings([one], code)[one]] == ["SM204"]


def test_specs_sharing_a_module_get_the_findings_each_gets_alone(tmp_path):
    code = workspace(tmp_path)
    paths = [
        spec(tmp_path, "one"),
        spec(tmp_path, "two", transitions='done = "DONE", lost = "DONE", gone = "DONE"'),
        spec(tmp_path, "three", cls="Missing"),
        spec(tmp_path, "four", module="pkg.nowhere"),
        spec(tmp_path, "five"),
    ]
    together = findings(paths, code)
    alone = {}
    for path in paths:
        Project.forget()
        alone.update(findings([path], code))
    assert together == alone
    assert together == findings(paths, code)  # a later run reusing what the first one read
    assert [f[0] for f in together[paths[0]]] == [f[0] for f in together[paths[4]]] == ["SM204"]


def test_the_corpus_specs_together_get_the_findings_each_gets_alone(corpus_dir):
    specs = sorted(str(p) for p in (CORPUS / "ropod_experiment_executor" / "config" / "experiment_definitions").rglob("*.toml"))
    code = CORPUS / "code"
    together = findings(specs, code)
    assert findings(specs, code) == together  # warm: the parsed modules of the run before
    alone = {}
    for path in specs:
        Project.forget()
        alone.update(findings([path], code))
    assert alone == together
    assert sum(len(found) for found in together.values()) > 0
