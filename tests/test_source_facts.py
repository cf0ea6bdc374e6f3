"""Facts read from small state classes: each case is a source text and what must (or must not) be known."""

from __future__ import annotations

import textwrap

import pytest
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.language.model import StateSpec
from smdl.source import Lookup, Project, lookup


def facts_of(tmp_path, files, module="pkg.states", cls="S"):
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    return lookup(Project([str(tmp_path)]), StateSpec("A", module, cls))


SMACH_BASE = """
import smach

class S(smach.State):
    def __init__(self, name, experiment_server, **kwargs):
        smach.State.__init__(self, outcomes=['done', 'failed'], input_keys=['x'], output_keys=['y'])
        self.speed = kwargs.get('speed', 1.0)
        self.topic = kwargs['topic']
        self.n = kwargs.pop('n', 0)
        if 'flag' in kwargs:
            pass

    def execute(self, userdata):
        a = userdata.x
        userdata.y = 1
        return 'done'
"""

CASES = {
    "smach-direct": (SMACH_BASE, {"done", "failed"}, {"name", "experiment_server", "speed", "topic", "n", "flag"}),
    "super-chain": (
        """
        from smach import State
        class Base(State):
            def __init__(self, name, outcomes, input_keys=list()):
                super(Base, self).__init__(outcomes=outcomes, input_keys=input_keys)
        class S(Base):
            def __init__(self, name, **kwargs):
                super().__init__(name, outcomes=['a', 'b'])
                self.k = kwargs.get('k')
        """,
        {"a", "b"},
        {"name", "k"},
    ),
    "stored-kwargs": (
        """
        import smach
        class S(smach.State):
            def __init__(self, **kwargs):
                smach.State.__init__(self, outcomes=['ok'])
                self.kwargs = kwargs
            def execute(self, userdata):
                return self.kwargs.get('later', 'ok')
        """,
        {"ok"},
        {"later"},
    ),
    "kwargs-passed-to-unknown": (
        """
        import smach, rospy
        class S(smach.State):
            def __init__(self, **kwargs):
                smach.State.__init__(self, outcomes=['ok'])
                rospy.init(**kwargs)
        """,
        {"ok"},
        None,
    ),
    "kwargs-iterated": (
        """
        import smach
        class S(smach.State):
            def __init__(self, **kwargs):
                smach.State.__init__(self, outcomes=['ok'])
                for key, value in kwargs.items():
                    setattr(self, key, value)
        """,
        {"ok"},
        None,
    ),
    "computed-outcomes": (
        """
        import smach
        class S(smach.State):
            def __init__(self, choices, **kwargs):
                smach.State.__init__(self, outcomes=[c.upper() for c in choices])
        """,
        None,
        {"choices"},
    ),
    "unknown-base": (
        """
        from somewhere_else import Base
        class S(Base):
            def __init__(self, **kwargs):
                super().__init__(outcomes=['x'], **kwargs)
        """,
        None,
        None,
    ),
    "register-outcomes": (
        """
        import smach
        class S(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])
                self.register_outcomes(['b'])
        """,
        {"a", "b"},
        set(),
    ),
    "register-outcomes-in-a-base-method": (
        """
        import smach
        class Base(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])

            @staticmethod
            def ready():
                pass

            def setup(self):
                self.register_outcomes(['b'])
        class S(Base):
            def execute(self, ud):
                return 'a'
        """,
        {"a", "b"},
        set(),
    ),
    "outcomes-set-by-hand-in-a-method": (
        """
        import smach
        class S(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])

            def reset(self):
                self._outcomes = set()
        """,
        None,
        set(),
    ),
    # a line the parser counts as one and splitlines as two (a form feed): the method is still read
    "register-outcomes-after-a-form-feed": (
        """
        import smach
        X = 1  \f# a form feed
        class S(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])

            def setup(self):
                self.register_outcomes(['b'])
        """,
        {"a", "b"},
        set(),
    ),
    # a name spelt with a character that NFKC folds to ASCII: the method is still read
    "register-outcomes-spelt-in-full-width": (
        """
        import smach
        class S(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])

            def setup(self):
                self.register_\uff4futcomes(['b'])
        """,
        {"a", "b"},
        set(),
    ),
    "smdl-class-attribute": (
        """
        import smdl
        class S(smdl.State):
            outcomes = ('yes', 'no')
            def __init__(self, level=1, sm_id='', state_name=''):
                super().__init__(sm_id=sm_id, state_name=state_name)
        """,
        {"yes", "no"},
        {"level", "sm_id", "state_name"},
    ),
    "smdl-forwarding": (
        """
        import smdl
        class S(smdl.State):
            def __init__(self, retries=3, **kwargs):
                super().__init__(outcomes=['ok', 'failed'], **kwargs)
        """,
        {"ok", "failed"},
        {"retries", "sm_id", "state_name"},
    ),
    "decorated": (
        """
        import smach, functools
        @functools.total_ordering
        class S(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])
        """,
        None,
        None,
    ),
    "several-bases": (
        """
        import smach
        class Mixin: pass
        class S(Mixin, smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])
        """,
        None,
        set(),
    ),
    "outcomes-assigned": (
        """
        import smach
        class S(smach.State):
            def __init__(self):
                smach.State.__init__(self, outcomes=['a'])
                self._outcomes = set(load())
        """,
        None,
        set(),
    ),
    "no-base-duck": (
        """
        class S:
            outcomes = ['go']
            def execute(self, userdata):
                return 'go'
        """,
        {"go"},
        set(),
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_facts(tmp_path, case):
    text, outcomes, accepted = CASES[case]
    found = facts_of(tmp_path, {"pkg/__init__.py": "", "pkg/states.py": text})
    assert found.status == Lookup.FOUND
    assert found.facts.outcomes == (frozenset(outcomes) if outcomes is not None else None)
    assert found.facts.accepted == (frozenset(accepted) if accepted is not None else None)


def test_userdata_reads_writes_and_guards(tmp_path):
    text = """
    import smach
    class S(smach.State):
        def __init__(self):
            smach.State.__init__(self, outcomes=['done'], output_keys=['declared'])
        def execute(self, ud):
            if 'maybe' in ud.keys() and ud.maybe:
                pass
            first = ud.first
            other = ud['second']
            opt = ud.get('optional')
            ud.result = first
            ud['other_result'] = other
            if first:
                branch = ud.in_branch
            return 'done'
    """
    facts = facts_of(tmp_path, {"pkg/states.py": text}).facts.userdata
    assert facts.certain == {"first", "second"}
    assert {"maybe", "optional"} <= facts.guarded
    assert facts.writes == {"result", "other_result", "declared"}
    assert "in_branch" in facts.reads and "in_branch" not in facts.certain


def test_userdata_escaping_means_any_write(tmp_path):
    text = """
    import smach
    class S(smach.State):
        def __init__(self):
            smach.State.__init__(self, outcomes=['done'])
        def execute(self, userdata):
            helper(userdata)
            return 'done'
    """
    assert facts_of(tmp_path, {"pkg/states.py": text}).facts.userdata.writes is None


def test_userdata_followed_into_own_helper(tmp_path):
    text = """
    import smach
    class S(smach.State):
        def __init__(self):
            smach.State.__init__(self, outcomes=['done'])
        def execute(self, userdata):
            self.store(userdata)
            return 'done'
        def store(self, data):
            data.stored = 1
    """
    assert facts_of(tmp_path, {"pkg/states.py": text}).facts.userdata.writes == {"stored"}


RESOLUTION = {
    "re-export": ({"pkg/__init__.py": "from .impl import S\n", "pkg/impl.py": "class S:\n    pass\n"}, "pkg", Lookup.FOUND),
    "star-all": (
        {"pkg/__init__.py": "from pkg.impl import *\n", "pkg/impl.py": "__all__ = ['T']\nclass S: pass\nclass T: pass\n"},
        "pkg",
        Lookup.NO_CLASS,
    ),
    "star-outside-roots": ({"pkg/__init__.py": "from elsewhere import *\n"}, "pkg", Lookup.UNKNOWN),
    "module-getattr": ({"pkg/__init__.py": "def __getattr__(name):\n    return 1\n"}, "pkg", Lookup.UNKNOWN),
    "missing": ({"pkg/__init__.py": "class T: pass\n"}, "pkg", Lookup.NO_CLASS),
    "no-module": ({"pkg/__init__.py": ""}, "pkg.nothing", Lookup.NO_MODULE),
    "ros-layout": ({"my_pkg/ros/src/my_pkg/__init__.py": "", "my_pkg/ros/src/my_pkg/s.py": "class S: pass\n"}, "my_pkg.s", Lookup.FOUND),
    "syntax-error": ({"pkg/__init__.py": "class S(:\n"}, "pkg", Lookup.UNPARSED),
    "alias": ({"pkg/__init__.py": "from pkg.impl import T as S\n", "pkg/impl.py": "class T: pass\n"}, "pkg", Lookup.FOUND),
}


@pytest.mark.parametrize("case", sorted(RESOLUTION))
def test_class_resolution(tmp_path, case):
    files, module, status = RESOLUTION[case]
    assert facts_of(tmp_path, files, module=module).status == status


def test_required_parameters(tmp_path):
    text = """
    class S:
        def __init__(self, name, table, *, speed, limit=1, **kwargs):
            pass
    """
    signature = facts_of(tmp_path, {"pkg/states.py": text}).facts.signature
    assert [p.name for p in signature.required()] == ["name", "table", "speed"]


_PIECES = st.sampled_from(
    [
        "import smach\n", "from smach import State\n", "from . import x\n", "from .. import *\n", "class S(smach.State):\n",
        "class S(S):\n", "class S(State, object):\n", "    def __init__(self, *a, **kw):\n", "    def execute(self, ud):\n",
        "        super().__init__(outcomes=kw)\n", "        smach.State.__init__(self, outcomes=['a'])\n",
        "        super(S, self).__init__(*a, **kw)\n", "        self.kw = kw\n", "        return 'a'\n", "        ud.x = ud['y']\n",
        "        self.register_outcomes(kw)\n", "        kw.get(1)\n", "        return self.kw.get('k')\n", "    pass\n",
        "__all__ = ['S']\n", "S = S\n", "def __getattr__(n): pass\n", "        ud[ud] = ud\n", "        self.helper(ud)\n",
        "    def helper(self):\n", "        if 'k' in ud: return\n", "\t  x = (\n", "print 'x'\n",
    ]
)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(_PIECES, max_size=14), st.text(max_size=30))
def test_random_sources_never_raise(tmp_path_factory, pieces, noise):
    root = tmp_path_factory.mktemp("fuzz")
    (root / "pkg").mkdir()
    (root / "pkg" / "__init__.py").write_text("".join(pieces) + noise, encoding="utf-8", errors="replace")
    (root / "pkg" / "states.py").write_text("from pkg import *\n" + "".join(reversed(pieces)), encoding="utf-8")
    project = Project([str(root)])
    for module in ("pkg", "pkg.states"):
        found = lookup(project, StateSpec("A", module, "S"))
        assert found.status in (Lookup.FOUND, Lookup.NO_CLASS, Lookup.UNKNOWN, Lookup.UNPARSED)
        if found.status == Lookup.UNPARSED:
            assert found.facts is None
