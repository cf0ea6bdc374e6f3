"""`--source` checks on the leaves of composed machines: many small cases, each a set of files.

Every case writes the state classes below into ``states/``, then its spec files; the
first is validated (through ``smdl.lint.execute``, as the command does) and the
findings of every file must be exactly the expected ``(file, code, line, column,
message part)``.
"""

from __future__ import annotations

import io
import json
import textwrap
from pathlib import Path

import pytest

from smdl.lint import Options, execute

CLASSES = '''
import smach


class Go(smach.State):
    def __init__(self, destination, **kwargs):
        smach.State.__init__(self, outcomes=['arrived', 'failed'])
        self.speed = kwargs.get('speed', 1.0)

    def execute(self, userdata):
        userdata.location = 'there'
        return 'arrived'


class Look(smach.State):
    def __init__(self, **kwargs):
        smach.State.__init__(self, outcomes=['seen', 'failed'])
        self.target = kwargs.get('target')

    def execute(self, userdata):
        where = userdata.location
        return 'seen'


class Wait(smach.State):
    def __init__(self, **kwargs):
        smach.State.__init__(self, outcomes=['done'])

    def execute(self, userdata):
        return 'timeout'
'''


def leaf(cls, transitions="", arguments="", extra=""):
    """The body of a leaf table: class, transitions (none for a branch), arguments."""
    lines = ['state_module_name = "states.nav"', f'state_class_name = "{cls}"']
    if transitions:
        lines.append(f"transitions = {{ {transitions} }}")
    if arguments:
        lines.append(f"arguments = {{ {arguments} }}")
    if extra:
        lines.append(extra)
    return "\n".join(lines)


def run(tmp_path, files, fmt="json", sources=True):
    (tmp_path / "states").mkdir(exist_ok=True)
    (tmp_path / "states" / "nav.py").write_text(textwrap.dedent(CLASSES), encoding="utf-8")
    paths = []
    for rel, text in files.items():
        path = tmp_path / rel
        path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
        paths.append(path)
    out, err = io.StringIO(), io.StringIO()
    roots = [str(tmp_path)] if sources else []
    code = execute(Options([str(paths[0])], format=fmt, source_roots=roots), stdout=out, stderr=err)
    return code, out.getvalue()


def findings(tmp_path, files, prefix="SM2") -> list:
    """The findings of the codes starting with ``prefix`` (the graph checks are tested elsewhere)."""
    _, out = run(tmp_path, files)
    found = []
    for entry in json.loads(out)["files"]:
        for d in entry["diagnostics"]:
            if not d["code"].startswith(prefix):
                continue
            related = [(Path(r["path"]).name, r["line"], r["column"], r["message"]) for r in d["related"]]
            found.append((Path(entry["path"]).name, d["code"], d["line"], d["column"], d["message"], related))
    return found


def assert_exactly(found, expected):
    got = sorted((f, c, ln, col) for f, c, ln, col, _, _ in found)
    assert got == sorted(e[:4] for e in expected), "\n".join(f"{f}:{ln}:{col} {c} {m}" for f, c, ln, col, m, _ in found)
    for file, code, line, column, part in expected:
        messages = [m for f, c, ln, col, m, _ in found if (f, c, ln, col) == (file, code, line, column)]
        assert any(part in m for m in messages), (part, messages)


# -- inline machines ---------------------------------------------------------------------

INLINE = """
sm_id = "root"
states = ["SUB"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.SUB]
initial_state = true
transitions = {{ OK = "DONE", FAIL = "FAILED" }}

[state_descriptions.SUB.machine]
states = ["LOOK"]
outcomes = ["OK", "FAIL"]

[state_descriptions.SUB.machine.state_descriptions.LOOK]
initial_state = true
{body}
"""

INLINE_CASES = {
    "good": (leaf("Look", 'seen = "OK", failed = "FAIL"', 'target = "cup"'), []),
    "sm201": (leaf("Look", 'seen = "OK", failed = "FAIL"').replace("states.nav", "states.navv"),
              [("root.toml", "SM201", 15, 21, "Module `states.navv` of state `LOOK` is not found")]),
    "sm202": (leaf("Lok", 'seen = "OK", failed = "FAIL"'),
              [("root.toml", "SM202", 16, 20, "did you mean the class `Look`?")]),
    "sm203": (leaf("Look", 'seen = "OK", failed = "FAIL", lost = "FAIL"'),
              [("root.toml", "SM203", 17, 47, "transition for `lost`, which class `Look` never declares")]),
    "sm204": (leaf("Look", 'seen = "OK"'),
              [("root.toml", "SM204", 13, 1, "Outcome `failed` of class `Look` has no transition in state `LOOK`")]),
    "sm205": (leaf("Look", 'seen = "OK", failed = "FAIL"', 'targt = "cup"'),
              [("root.toml", "SM205", 18, 15, "did you mean one of the keys it reads: `target`?")]),
    "sm206": (leaf("Go", 'arrived = "OK", failed = "FAIL"'),
              [("root.toml", "SM206", 13, 1, "needs constructor argument `destination`")]),
    "sm206-given": (leaf("Go", 'arrived = "OK", failed = "FAIL"', 'destination = "a"'), []),
    "sm207": (leaf("Wait", 'done = "OK"'),
              [("root.toml", "SM207", 13, 1, "returns `timeout`, which it does not declare")]),
    "sm208": (leaf("Look", 'seen = "OK", failed = "FAIL"'),
              [("root.toml", "SM208", 13, 1, "nothing writes before it on some path from the start of the run")]),
}


@pytest.mark.parametrize("case", sorted(INLINE_CASES))
def test_inline_machine(tmp_path, case):
    body, expected = INLINE_CASES[case]
    found = findings(tmp_path, {"root.toml": INLINE.format(body=body)})
    found = [f for f in found if f[1] != "SM208"] if case != "sm208" else found
    assert_exactly(found, expected)
    for *_, related in found:
        assert not any(message.startswith("used as") for *_, message in related)  # written where it is used


# -- named machines, used twice -----------------------------------------------------------

NAMED = """
sm_id = "root"
states = ["GO", "FIRST", "SECOND"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.GO]
{go}
initial_state = true

[state_descriptions.FIRST]
machine = "#look"
transitions = {{ OK = "SECOND", FAIL = "FAILED" }}
arguments = {{ args = {first} }}

[state_descriptions.SECOND]
machine = "#look"
transitions = {{ OK = "DONE", FAIL = "FAILED" }}
arguments = {{ args = {second} }}

[machines.look]
states = ["LOOK"]
outcomes = ["OK", "FAIL"]
parameters = {{ args = {{}} }}

[machines.look.state_descriptions.LOOK]
{body}
initial_state = true
arguments = {{ param = "args" }}
"""

GO_FIRST = leaf("Go", 'arrived = "FIRST", failed = "FAILED"', 'destination = "a"')


def named(body, first="{}", second="{}", go=GO_FIRST):
    return {"root.toml": NAMED.format(go=go, body=body, first=first, second=second)}


def test_named_machine_used_twice_is_reported_once_with_both_uses(tmp_path):
    found = findings(tmp_path, named(leaf("Look", 'seen = "OK", lost = "FAIL"')))
    assert_exactly(found, [
        ("root.toml", "SM203", 30, 30, "transition for `lost`"),
        ("root.toml", "SM204", 27, 1, "Outcome `failed`"),
    ])
    for *_, message, related in found:
        assert "other uses" not in message
        assert [r for r in related if r[3].startswith("used as")] == [
            ("root.toml", 13, 11, "used as `FIRST` here"), ("root.toml", 18, 11, "used as `SECOND` here")]


def test_named_machine_good(tmp_path):
    assert findings(tmp_path, named(leaf("Look", 'seen = "OK", failed = "FAIL"'))) == []


def test_bindings_differ_and_one_use_is_wrong(tmp_path):
    files = named(leaf("Look", 'seen = "OK", failed = "FAIL"'), first='{ target = "cup" }', second='{ targt = "cup" }')
    (found,) = findings(tmp_path, files)
    assert found[:4] == ("root.toml", "SM205", 32, 1)  # the table the parameter gives
    assert found[4].endswith("(when used as `SECOND`; its other uses are fine)")
    assert [r for r in found[5] if r[3].startswith("used as")] == [("root.toml", 18, 11, "used as `SECOND` here")]


def test_bindings_differ_and_both_uses_are_wrong(tmp_path):
    files = named(leaf("Look", 'seen = "OK", failed = "FAIL"'), first='{ targt = "cup" }', second='{ targt = "cup" }')
    (found,) = findings(tmp_path, files)
    assert "other uses" not in found[4] and len([r for r in found[5] if r[3].startswith("used as")]) == 2


def test_userdata_written_before_one_use_only(tmp_path):
    go = leaf("Look", 'seen = "FIRST", failed = "FAILED"')  # writes nothing: FIRST's LOOK has nothing to read
    files = named(leaf("Look", 'seen = "OK", failed = "FAIL"'), go=go)
    found = findings(tmp_path, files)
    assert [(f[1], f[2]) for f in found] == [("SM208", 5), ("SM208", 26)]
    assert "other uses" not in found[1][4]
    fine = findings(tmp_path, named(leaf("Look", 'seen = "OK", failed = "FAIL"')))  # GO writes `location`
    assert fine == []


BETWEEN = """
sm_id = "root"
states = ["FIRST", "GO", "SECOND"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.FIRST]
machine = "#look"
initial_state = true
transitions = { OK = "GO", FAIL = "FAILED" }

[state_descriptions.GO]
state_module_name = "states.nav"
state_class_name = "Go"
transitions = { arrived = "SECOND", failed = "FAILED" }
arguments = { destination = "a" }

[state_descriptions.SECOND]
machine = "#look"
transitions = { OK = "DONE", FAIL = "FAILED" }

[machines.look]
states = ["LOOK"]
outcomes = ["OK", "FAIL"]

[machines.look.state_descriptions.LOOK]
state_module_name = "states.nav"
state_class_name = "Look"
initial_state = true
transitions = { seen = "OK", failed = "FAIL" }
"""


def test_userdata_written_between_the_uses(tmp_path):
    """FIRST runs before anything writes `location`; SECOND after GO wrote it."""
    (found,) = findings(tmp_path, {"root.toml": BETWEEN})
    assert found[1:4] == ("SM208", 24, 1)
    assert found[4].endswith("(when used as `FIRST`; its other uses are fine)")
    assert [r for r in found[5] if r[3].startswith("used as")] == [("root.toml", 6, 11, "used as `FIRST` here")]


# -- another file ---------------------------------------------------------------------------

SUB = """
sm_id = "sub"
states = ["LOOK", "WAIT"]
outcomes = ["OK", "FAIL"]

[state_descriptions.LOOK]
{look}
initial_state = true

[state_descriptions.WAIT]
{wait}
"""

USER = """
sm_id = "root"
states = ["GO", "SUB"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.GO]
state_module_name = "states.nav"
state_class_name = "Go"
initial_state = true
transitions = { arrived = "SUB", failed = "FAILED" }
arguments = { destination = "a" }

[state_descriptions.SUB]
machine = "sub.toml"
transitions = { OK = "DONE", FAIL = "FAILED" }
"""

FILE_CASES = {
    "good": (leaf("Look", 'seen = "WAIT", failed = "FAIL"'), leaf("Go", 'arrived = "OK", failed = "FAIL"', 'destination = "b"'), []),
    "sm203-sm206": (leaf("Look", 'seen = "WAIT", failed = "FAIL", gone = "FAIL"'), leaf("Go", 'arrived = "OK", failed = "FAIL"'),
                    [("sub.toml", "SM203", 8, 49, "`gone`"), ("sub.toml", "SM206", 11, 1, "`destination`")]),
    "sm205": (leaf("Look", 'seen = "WAIT", failed = "FAIL"', "speed = 2"), leaf("Wait", 'done = "OK"'),
              [("sub.toml", "SM205", 9, 15, "Argument `speed` of state `LOOK`"), ("sub.toml", "SM207", 12, 1, "`timeout`")]),
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
def test_machine_of_another_file(tmp_path, case):
    look, wait, expected = FILE_CASES[case]
    found = findings(tmp_path, {"root.toml": USER, "sub.toml": SUB.format(look=look, wait=wait)})
    assert_exactly(found, expected)
    for *_, related in found:
        assert ("root.toml", 13, 11, "used as `SUB` here") in related


def test_modules_of_another_file_are_found_under_the_same_roots(tmp_path):
    """As `smdl run` imports every leaf from one path (the root spec's folder): not relative to sub/."""
    (tmp_path / "sub").mkdir()
    look = leaf("Look", 'seen = "WAIT", failed = "FAIL"')
    files = {"root.toml": USER.replace('"sub.toml"', '"sub/sub.toml"'), "sub/sub.toml": SUB.format(look=look, wait=leaf("Wait", 'done = "OK"'))}
    found = findings(tmp_path, files)
    assert [(f[0], f[1]) for f in found] == [("sub.toml", "SM207")]


def test_inherited_leaf_goes_to_the_parent(tmp_path):
    child = 'extends = "sub.toml"\nsm_id = "child"\n[state_descriptions.WAIT]\narguments = { speed = 1 }\n'
    files = {"root.toml": USER.replace('"sub.toml"', '"child.toml"'), "child.toml": child,
             "sub.toml": SUB.format(look=leaf("Look", 'seen = "WAIT", lost = "FAIL"'), wait=leaf("Wait", 'done = "OK"'))}
    found = findings(tmp_path, files)
    assert_exactly(found, [
        ("sub.toml", "SM203", 8, 32, "`lost`"), ("sub.toml", "SM204", 5, 1, "`failed`"),
        ("child.toml", "SM207", 3, 1, "`timeout`"), ("child.toml", "SM205", 4, 15, "`speed`"),
    ])
    lost = next(f for f in found if f[1] == "SM203")
    assert ("child.toml", 1, 11, "inherited by `child.toml`") in lost[5]


# -- concurrence branches -------------------------------------------------------------------

CONC = """
sm_id = "root"
states = ["GO", "BOTH"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.GO]
state_module_name = "states.nav"
state_class_name = "{first}"
initial_state = true
transitions = {{ {go} }}
arguments = {{ destination = "a" }}

[state_descriptions.BOTH]
transitions = {{ found = "DONE", failed = "FAILED" }}

[state_descriptions.BOTH.concurrence]
default_outcome = "failed"

[state_descriptions.BOTH.concurrence.branches.MOVE]
{move}

[state_descriptions.BOTH.concurrence.branches.SEE]
{see}

[state_descriptions.BOTH.concurrence.outcome_map]
found = {{ SEE = {asked}, MOVE = ["arrived", "failed"] }}

[arguments]
{globals}
"""

MOVE = leaf("Go", arguments='destination = "b"')
SEE = leaf("Look")

CONC_CASES = {
    "good": ({}, []),
    "unnamed outcome is the default path": ({"asked": '"seen"'}, []),
    "asked outcome never declared": ({"asked": '"found"'},
                                     [("root.toml", "SM203", 28, 17, "Entry `found` of the outcome map asks branch `SEE` for `found`")]),
    "asked in an array": ({"asked": '["seen", "gone"]'},
                          [("root.toml", "SM203", 28, 26, "asks branch `SEE` for `gone`, which class `Look` never declares")]),
    "machine branch is not a leaf": ({"see": 'machine = "#m"', "asked": '"GONE"'}, None),
    "sm205 on a branch": ({"see": leaf("Look", arguments='targt = "x"')},
                          [("root.toml", "SM205", 26, 15, "Argument `targt` of branch `SEE` of concurrence `BOTH`")]),
    "sm206 on a branch": ({"move": leaf("Go")}, [("root.toml", "SM206", 18, 1, "`destination`")]),
    "sm206 given by the globals": ({"move": leaf("Go"), "globals": 'destination = "c"'}, []),
    "global read by a branch only": ({"globals": 'target = "cup"'}, []),
    "global read by nothing": ({"globals": 'targte = "cup"'}, [("root.toml", "SM205", 31, 1, "Global argument `targte`")]),
    "sm207 on a branch": ({"see": leaf("Wait"), "asked": '"done"'}, [("root.toml", "SM207", 23, 1, "`timeout`")]),
    "sm201 on a branch": ({"see": SEE.replace("states.nav", "states.nope")}, [("root.toml", "SM201", 24, 21, "of branch `SEE`")]),
    "sm208 a sibling writes": ({"first": "Look", "go": 'seen = "BOTH", failed = "FAILED"'},
                               [("root.toml", "SM208", 5, 1, "it is the initial state"),
                                ("root.toml", "SM205", 10, 15, "Argument `destination` of state `GO`"),
                                ("root.toml", "SM208", 23, 1, "which nothing writes before the concurrence starts")]),
}


@pytest.mark.parametrize("case", sorted(CONC_CASES))
def test_concurrence_branch(tmp_path, case):
    values = {"first": "Go", "go": 'arrived = "BOTH", failed = "FAILED"', "move": MOVE, "see": SEE, "asked": '"seen"', "globals": ""}
    changes, expected = CONC_CASES[case]
    values.update(changes)
    files = {"root.toml": CONC.format(**values)}
    if case == "machine branch is not a leaf":
        files["root.toml"] += '[machines.m]\nstates = ["L"]\noutcomes = ["SEEN"]\n[machines.m.state_descriptions.L]\n'
        files["root.toml"] += leaf("Look", 'seen = "SEEN", failed = "SEEN"') + "\ninitial_state = true\n"
        found = findings(tmp_path, files, prefix="SM")
        assert {f[1] for f in found} == {"SM126"}  # the machine's outcomes are known: SM126, not SM203
        return
    assert_exactly(findings(tmp_path, files), expected)


# -- reports ---------------------------------------------------------------------------------


def test_sarif_points_into_the_declaring_file_with_related_uses(tmp_path):
    look = leaf("Look", 'seen = "WAIT", failed = "FAIL", gone = "FAIL"')
    code, out = run(tmp_path, {"root.toml": USER, "sub.toml": SUB.format(look=look, wait=leaf("Wait", 'done = "OK"'))}, fmt="sarif")
    assert code == 1
    results = json.loads(out)["runs"][0]["results"]
    by_rule = {r["ruleId"]: r for r in results}
    assert set(by_rule) == {"SM203", "SM207"}
    location = by_rule["SM203"]["locations"][0]["physicalLocation"]
    assert location["artifactLocation"]["uri"].endswith("sub.toml") and location["region"]["startLine"] == 8
    notes = [(r["physicalLocation"]["artifactLocation"]["uri"].rsplit("/", 1)[-1], r["message"]["text"]) for r in by_rule["SM203"]["relatedLocations"]]
    assert ("root.toml", "used as `SUB` here") in notes and ("nav.py", "class `Look` is defined here") in notes


def test_without_source_a_composed_spec_is_clean(tmp_path):
    look = leaf("Look", 'seen = "WAIT", failed = "FAIL", gone = "FAIL"')
    code, out = run(tmp_path, {"root.toml": USER, "sub.toml": SUB.format(look=look, wait=leaf("Wait", 'done = "OK"'))}, sources=False)
    assert code == 0 and json.loads(out)["summary"]["errors"] == 0


def test_a_file_used_by_two_specs_is_told_once(tmp_path):
    look = leaf("Look", 'seen = "WAIT", failed = "FAIL", gone = "FAIL"')
    (tmp_path / "states").mkdir()
    (tmp_path / "states" / "nav.py").write_text(textwrap.dedent(CLASSES), encoding="utf-8")
    (tmp_path / "a.toml").write_text(textwrap.dedent(USER), encoding="utf-8")
    (tmp_path / "b.toml").write_text(textwrap.dedent(USER).replace('"root"', '"other"'), encoding="utf-8")
    (tmp_path / "sub.toml").write_text(textwrap.dedent(SUB.format(look=look, wait=leaf("Wait", 'done = "OK"'))), encoding="utf-8")
    out = io.StringIO()
    paths = [str(tmp_path / n) for n in ("a.toml", "b.toml", "sub.toml")]
    execute(Options(paths, format="json", source_roots=[str(tmp_path)]), stdout=out, stderr=io.StringIO())
    files = {Path(f["path"]).name: [d["code"] for d in f["diagnostics"]] for f in json.loads(out.getvalue())["files"]}
    assert files == {"a.toml": [], "b.toml": [], "sub.toml": ["SM203", "SM207"]}


def test_add_findings_without_the_session_loads_the_tree_again(tmp_path):
    from smdl.source import Project
    from smdl.source.check import add_findings
    from smdl.validate.pipeline import validate_path

    look = leaf("Look", 'seen = "WAIT", failed = "FAIL", gone = "FAIL"')
    run(tmp_path, {"root.toml": USER, "sub.toml": SUB.format(look=look, wait=leaf("Wait", 'done = "OK"'))})
    result = validate_path(str(tmp_path / "root.toml"))
    add_findings(result, Project([str(tmp_path)]))
    (sub,) = result.others
    assert [d.code for d in result.diagnostics] == [] and [d.code for d in sub.diagnostics] == ["SM203", "SM207"]
