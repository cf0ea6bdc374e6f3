"""Accuracy of the ``--source`` checks: patterns of real robot code the readers must follow.

Each case is a small hand-made source text, built after what the audit against the
real robot code found; the corpus checks at the end run the same on the real files.
"""

from __future__ import annotations

import textwrap

import pytest

from smdl.language.model import StateSpec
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


# --- 2. a state with a schema error keeps its module and class checks -------------------

STATES = """
import smach

class Go(smach.State):
    def __init__(self, **kwargs):
        smach.State.__init__(self, outcomes=['done'])

    def execute(self, userdata):
        return 'done'
"""

ONE_STATE = """
sm_id = "m"
states = ["A"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "{module}"
state_class_name = "{cls}"
transitions = {{ {transitions} }}
initial_state = true
{extra}
"""


def one_state(module="pkg.states", cls="Go", transitions='done = "DONE"', extra=""):
    return {"pkg/states.py": STATES, "m.toml": ONE_STATE.format(module=module, cls=cls, transitions=transitions, extra=extra)}


@pytest.mark.parametrize("extra", ["arguments = 3", "bogus = 1"])
def test_schema_error_elsewhere_keeps_sm201_and_sm202(tmp_path, extra):
    found = findings(tmp_path, one_state(module="pkg.nowhere", extra=extra))
    schema = "SM004" if "arguments" in extra else "SM005"
    assert {code: line for code, line, _ in found} == {"SM201": 7, schema: 11}
    found = findings(tmp_path, one_state(cls="Gone", extra=extra))
    assert {code: line for code, line, _ in found} == {"SM202": 8, schema: 11}


def test_schema_error_in_a_transition_keeps_the_lookup_but_not_the_outcome_checks(tmp_path):
    # `done = 3` is SM004; the class is found but not checked against a table that failed the schema
    # (no SM204 for `done`, which the broken transition meant to handle)
    found = findings(tmp_path, one_state(transitions='done = 3, extra = "DONE"'))
    assert {code for code, _, _ in found} == {"SM004"}
    found = findings(tmp_path, one_state(module="pkg.nowhere", transitions='done = 3, extra = "DONE"'))
    assert {code for code, _, _ in found} == {"SM004", "SM201"}


def test_broken_module_or_class_name_gives_no_source_finding(tmp_path):
    files = one_state()
    files["m.toml"] = files["m.toml"].replace('state_module_name = "pkg.states"', "state_module_name = 3")
    assert {code for code, _, _ in findings(tmp_path, files)} == {"SM004"}
    files = one_state()
    files["m.toml"] = files["m.toml"].replace('state_class_name = "Go"', "state_class_name = []")
    assert {code for code, _, _ in findings(tmp_path, files)} == {"SM004"}


def test_yaml_argument_without_name_keeps_sm201(tmp_path):
    spec = """
    sm_id: m
    states: [A]
    outcomes: [DONE]
    state_descriptions:
        - state:
            name: A
            state_module_name: pkg.nowhere
            state_class_name: Go
            transitions:
                - transition:
                    name: done
                    state: DONE
            arguments:
                - argument:
                    name:
                    value:
    """
    found = findings(tmp_path, {"pkg/states.py": STATES, "m.yaml": spec}, spec="m.yaml")
    assert [(code, line) for code, line, _ in found] == [("SM004", 16), ("SM201", 8)]


# --- on the real robot corpus -------------------------------------------------------------

MDR_TASKS = ("mas_domestic_robotics", "mdr_planning", "mdr_scenarios", "mdr_robocup_tasks")


def corpus_findings(corpus, *parts, **options):
    """``{(code, state or key): message}`` of one corpus spec validated with ``--source`` the corpus code."""
    from smdl.lint import Options, collect

    spec = corpus.joinpath(*parts)
    results, _, internal = collect(Options([str(spec)], source_roots=[str(corpus / "code")], **options))
    assert not internal
    return [(d.code, d.line, d.message) for r in results for d in r.diagnostics]


def test_corpus_take_out_garbage_check_bins_left_keeps_its_sm201(corpus_dir):
    # CHECK_BINS_LEFT has an argument without a name (SM004) and names a module that is not in the corpus code
    found = corpus_findings(corpus_dir, *MDR_TASKS, "mdr_take_out_garbage", "config", "take_out_garbage_sm.yaml")
    assert ("SM004", 227) in [(code, line) for code, line, _ in found]
    (sm201,) = [m for code, line, m in found if code == "SM201" and line == 216]
    assert sm201 == "Module `mdr_knowledge_behaviours.check_bins_left` of state `CHECK_BINS_LEFT` is not found under the source roots"


# --- 3. a stray `ros/src/__init__.py` ----------------------------------------------------------


def catkin_workspace(tmp_path, stray=True):
    from smdl.source.roots import SourceRoots

    src = tmp_path / "ws" / "my_pkg" / "ros" / "src"
    (src / "my_pkg").mkdir(parents=True)
    (src / "my_pkg" / "__init__.py").write_text("", encoding="utf-8")
    (src / "my_pkg" / "states.py").write_text(textwrap.dedent(STATES), encoding="utf-8")
    if stray:
        (src / "__init__.py").write_text("", encoding="utf-8")
    lib = tmp_path / "ws" / "lib"
    lib.mkdir()
    (lib / "__init__.py").write_text("", encoding="utf-8")
    (lib / "helpers.py").write_text("X = 1\n", encoding="utf-8")
    return SourceRoots([str(tmp_path / "ws")])


@pytest.mark.parametrize("stray", [True, False])
def test_stray_init_in_ros_src_keeps_the_catkin_package(tmp_path, stray):
    roots = catkin_workspace(tmp_path, stray)
    found = roots.find("my_pkg.states")
    assert found is not None and found.root.endswith("src") and found.name == "my_pkg.states"
    assert roots.find("src.my_pkg.states") is not None  # the stray package itself, from `ros`
    assert roots.find("lib.helpers") is not None
    assert roots.find("helpers") is None  # inside a package that is not `src`: not a path entry


def test_stray_init_in_ros_src_checks_the_class(tmp_path):
    catkin_workspace(tmp_path)
    spec = tmp_path / "ws" / "m.toml"
    spec.write_text(ONE_STATE.format(module="my_pkg.states", cls="Go", transitions='done = "DONE", lost = "DONE"', extra=""),
                    encoding="utf-8")
    from smdl.lint import Options, collect

    results, _, _ = collect(Options([str(spec)], source_roots=[str(tmp_path / "ws")]))
    assert [(d.code, d.line) for r in results for d in r.diagnostics] == [("SM203", 9)]


# --- 6. the global SM205 beside a class that is certainly missing (SM202) ---------------------

GLOBAL_SPEC = """
sm_id = "m"
states = ["A", "B"]
outcomes = ["DONE"]

[arguments]
speed = 1
timeout = 2

[state_descriptions.A]
state_module_name = "pkg.states"
state_class_name = "Reads"
transitions = {{ done = "B" }}
initial_state = true

[state_descriptions.B]
state_module_name = "{module}"
state_class_name = "{cls}"
transitions = {{ done = "DONE" }}
"""

READS = STATES + """

class Reads(smach.State):
    def __init__(self, **kwargs):
        smach.State.__init__(self, outcomes=['done'])
        self.timeout = kwargs.get('timeout', 1)
"""


@pytest.mark.parametrize(("module", "cls", "expected"), [
    ("pkg.states", "Missing", [("SM202", 18), ("SM205", 7)]),  # the class certainly is not there: it reads nothing
    ("pkg.states", "Go", [("SM205", 7)]),
    ("pkg.nowhere", "Go", [("SM201", 17)]),  # may be installed elsewhere and read `speed`: no global SM205
    ("pkg.broken", "Go", [("SM209", 17)]),  # cannot be parsed: may read it
    ("pkg.dynamic", "Missing", []),  # not defined, but the module may create it at run time: unknown
])
def test_global_sm205_beside_a_missing_class(tmp_path, module, cls, expected):
    files = {"pkg/states.py": READS, "pkg/broken.py": "def (:\n", "m.toml": GLOBAL_SPEC.format(module=module, cls=cls),
             "pkg/dynamic.py": "def __getattr__(name):\n    return name\n"}
    found = findings(tmp_path, files)
    assert [(code, line) for code, line, _ in found] == expected
    for code, _, message in found:
        if code == "SM205":
            assert message.startswith("Global argument `speed` is read by no state's class")


# --- 5. did-you-mean by words, and for a missing module ----------------------------------------

GOTO = """
import smach

class GoTo(smach.State):
    def __init__(self, **kwargs):
        smach.State.__init__(self, outcomes=['done'])
        self.server = kwargs.get('goto_action_server_name', '/goto')
        self.progress = kwargs.get('go_to_progress_topic', '/goto/feedback')
        self.timeout = kwargs.get('timeout_s', 10)
"""


def test_sm205_hint_puts_keys_the_state_already_passes_last(tmp_path):
    files = {"pkg/states.py": GOTO,
             "m.toml": ONE_STATE.format(module="pkg.states", cls="GoTo", transitions='done = "DONE"',
                                        extra='[state_descriptions.A.arguments]\ngo_to_action_topic = "/x"\n'
                                              'go_to_progress_topic = "/y"')}
    ((code, _, message),) = findings(tmp_path, files)
    assert code == "SM205" and message.endswith(
        "did you mean one of the keys it reads: `goto_action_server_name`, `timeout_s`, `go_to_progress_topic`?")
    files["m.toml"] = files["m.toml"].replace('go_to_progress_topic = "/y"', "")
    ((_, _, message),) = findings(tmp_path, files)  # not given: the key that shares most words comes first
    assert message.endswith("it reads: `go_to_progress_topic`, `goto_action_server_name`, `timeout_s`?")


@pytest.mark.parametrize(("module", "hint"), [
    ("pkg.stats", "; did you mean `pkg.states`?"),
    ("pkx.states", "; did you mean `pkg.states`?"),
    ("pkg.x.states", ""),  # not the same dotted path: one part more than `pkg.states`
    ("pkg.other", ""),  # not similar enough
])
def test_sm201_names_the_module_that_was_probably_meant(tmp_path, module, hint):
    ((code, line, message),) = findings(tmp_path, one_state(module=module))
    assert (code, line) == ("SM201", 7)
    assert message == f"Module `{module}` of state `A` is not found under the source roots{hint}"


def test_sm201_does_not_name_a_module_without_the_class(tmp_path):
    ((_, _, message),) = findings(tmp_path, one_state(module="pkg.stats", cls="Elsewhere"))
    assert message.endswith("is not found under the source roots")


def test_corpus_misspelt_targets_name_the_state_near_the_mistake(corpus_dir):
    found = corpus_findings(corpus_dir, *MDR_TASKS, "mdr_take_out_garbage", "config", "take_out_garbage_sm.yaml")
    hints = [m for code, _, m in found if code == "SM101" and "`PERCEIVE_TABLE`" in m]
    # FIND_COLLECTION_ZONE.succeeded and PERCEIVE_COLLECTION_ZONE.failed (its retry) lead to `PERCEIVE_TABLE`:
    # one finding for the one undefined name, naming both
    (hint,) = hints
    assert "`FIND_COLLECTION_ZONE`" in hint and "`PERCEIVE_COLLECTION_ZONE`)" in hint
    assert hint.endswith("did you mean `PERCEIVE_COLLECTION_ZONE`?")
    # the listed `PICK_OBJECT` has no table and the described `PICK_GARBAGE_BAG` is not listed, at the same place
    assert any(code == "SM104" and "`PICK_OBJECT`" in m and "`[state_descriptions.PICK_GARBAGE_BAG]`" in m for code, _, m in found)


def test_corpus_misspelt_arguments_name_the_key_that_was_meant(corpus_dir):
    ropod = ("ropod_experiment_executor", "config", "experiment_definitions")
    for spec in ("agaplesion/area_navigation.toml", "agaplesion/path_planner_area_navigation.toml"):
        found = corpus_findings(corpus_dir, *ropod, *spec.split("/"))
        (go_to,) = [m for code, _, m in found if "`go_to_action_topic`" in m]
        assert "did you mean one of the keys it reads: `goto_action_server_name`, " in go_to
    found = corpus_findings(corpus_dir, *ropod, "dock_and_enter_elevator.toml")
    (dock,) = [m for _, _, m in found]
    assert "did you mean one of the keys it reads: `dock_action_server_name`, " in dock


def test_corpus_misspelt_module_prefix_is_named(corpus_dir):
    found = corpus_findings(corpus_dir, *MDR_TASKS, "mdr_store_groceries", "config", "store_groceries_plan_sm.yaml")
    modules = [m for code, _, m in found if code == "SM201"]
    assert len(modules) == 2
    assert all(m.endswith("did you mean `mdr_store_groceries.scenario_states.goal_selector`?") for m in modules)


# --- 7. the parsed modules of one run are reused by the next, unless something changed -------


def test_a_second_run_parses_nothing_again(tmp_path, monkeypatch):
    import smdl.source.project as project_module

    files = one_state(cls="Gone")
    first = findings(tmp_path, files)
    parsed = []
    real = project_module.read_module
    monkeypatch.setattr(project_module, "read_module", lambda file: parsed.append(file.path) or real(file))
    assert findings(tmp_path, {}) == first and parsed == []
    project_module.Project.forget()
    assert findings(tmp_path, {}) == first and parsed == [str(tmp_path / "pkg" / "states.py")]


def test_a_changed_module_is_read_again(tmp_path):
    files = one_state(cls="Later")
    assert [code for code, _, _ in findings(tmp_path, files)] == ["SM202"]
    text = STATES.replace("class Go(", "class Later(")
    (tmp_path / "pkg" / "states.py").write_text(textwrap.dedent(text) + "\n# longer\n", encoding="utf-8")
    assert findings(tmp_path, {}) == []


def test_an_added_or_removed_module_is_seen(tmp_path):
    import os

    files = one_state(module="pkg.extra")
    assert [code for code, _, _ in findings(tmp_path, files)] == ["SM201"]
    (tmp_path / "pkg" / "extra.py").write_text(textwrap.dedent(STATES), encoding="utf-8")
    assert findings(tmp_path, {}) == []
    os.remove(tmp_path / "pkg" / "extra.py")
    assert [code for code, _, _ in findings(tmp_path, {})] == ["SM201"]


def test_projects_are_kept_per_working_directory_and_roots(tmp_path, monkeypatch):
    from smdl.source.project import _KEPT, Project

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    here = Project.reuse(["."])
    assert Project.reuse(["."]) is here
    monkeypatch.chdir(tmp_path / "b")
    assert Project.reuse(["."]) is not here  # `.` is another folder now
    for n in range(_KEPT + 1):
        Project.reuse([str(tmp_path / f"r{n}")])
    monkeypatch.chdir(tmp_path / "a")
    assert Project.reuse(["."]) is not here  # only the last few are kept
