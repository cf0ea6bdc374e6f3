"""Fixes that findings carry, and applying them (``smdl validate --fix``): one small spec per case.

Each case is a text, the path it is read under (the dialect comes from its name) and the
text the fixes give: the safe ones only, or the unsafe ones too.
"""

from __future__ import annotations

import shutil

import pytest
from conftest import EXAMPLES

from smdl.rules.diagnostics import Diagnostic
from smdl.rules.fixes import SAFE, UNSAFE, Edit, Fix, apply, overlaps
from smdl.validate import Session, Source
from smdl.validate.fix import fix_text, validator

HEAD = 'sm_id = "m"\noutcomes = ["DONE", "FAILED"]\n'


def leaf(name, initial=False, **transitions):
    lines = [f"[state_descriptions.{name}]", 'state_module_name = "m.s"', f'state_class_name = "{name.title()}"']
    if initial:
        lines.append("initial_state = true")
    body = ", ".join(f'{k} = "{v}"' for k, v in transitions.items())
    lines.append(f"transitions = {{ {body} }}")
    return "\n".join(lines) + "\n"


def findings(text, path="spec.toml", roots=()):
    checked = Session(roots).validate(Source(path, text))
    return list(checked.result.diagnostics)


def fixed(text, path="spec.toml", unsafe=False, roots=()):
    return fix_text(text, validator(lambda: Session(roots), path), unsafe)


def only(text, path="spec.toml", roots=()):
    (diagnostic,) = findings(text, path, roots)
    return diagnostic


# -- SM101 -------------------------------------------------------------------------------

POSTERISH = HEAD.replace('"m"\n', '"m"\nstates = ["UNDOCK", "GO_TO_HOME"]\n') + leaf(
    "UNDOCK", True, done="GO_HOME", failed="FAILED"
) + leaf("GO_TO_HOME", done="DONE", failed="FAILED")


def test_sm101_target_is_renamed_in_its_quotes():
    diagnostic = only(POSTERISH)
    assert diagnostic.code == "SM101" and diagnostic.fix.safety == SAFE
    assert diagnostic.fix.message == "GO_HOME -> GO_TO_HOME"
    text, applied = fixed(POSTERISH)
    assert text == POSTERISH.replace('done = "GO_HOME"', 'done = "GO_TO_HOME"')
    assert [str(a) for a in applied] == [f"Fixed SM101 at {diagnostic.line}:{diagnostic.column}: GO_HOME -> GO_TO_HOME"]
    assert findings(text) == []


def test_sm101_literal_string_stays_literal():
    spec = POSTERISH.replace('done = "GO_HOME"', "done = 'GO_HOME'")
    text, _ = fixed(spec)
    assert text == POSTERISH.replace('done = "GO_HOME"', "done = 'GO_TO_HOME'")


def test_sm101_in_a_transitions_table_keeps_comments_and_spacing():
    spec = (
        'sm_id = "m"  # the id\nstates = ["A", "GO_TO_HOME"]\noutcomes = ["DONE"]\n'
        '[state_descriptions.A]\nstate_module_name = "m.a"\nstate_class_name = "A"\ninitial_state = true\n'
        '[state_descriptions.A.transitions]\ndone   =   "GO_HOME"   # typo here\n'
        '[state_descriptions.GO_TO_HOME]\nstate_module_name = "m.h"\nstate_class_name = "H"\n'
        'transitions = { done = "DONE" }\n'
    )
    text, _ = fixed(spec)
    assert text == spec.replace('"GO_HOME"   #', '"GO_TO_HOME"   #')


def test_sm101_every_transition_into_the_same_typo_is_renamed():
    spec = HEAD.replace('"m"\n', '"m"\nstates = ["A", "B", "GO_TO_HOME"]\n') + leaf("A", True, done="GO_HOME", failed="B") + leaf(
        "B", done="GO_HOME", failed="FAILED"
    ) + leaf("GO_TO_HOME", done="DONE", failed="FAILED")
    diagnostic = only(spec)
    assert len(diagnostic.fix.edits) == 2
    text, applied = fixed(spec)
    assert text == spec.replace('"GO_HOME"', '"GO_TO_HOME"') and len(applied) == 1
    assert findings(text) == []


def test_sm101_with_two_close_names_is_unsafe():
    spec = HEAD.replace('"m"\n', '"m"\nstates = ["A", "PICK_A", "PICK_B"]\n') + leaf("A", True, done="PICK_C", failed="PICK_B") + leaf(
        "PICK_A", done="DONE", failed="FAILED"
    ) + leaf("PICK_B", done="PICK_A", failed="FAILED")
    diagnostic = only(spec)
    assert diagnostic.fix.safety == UNSAFE
    assert fixed(spec) == (spec, [])  # --fix leaves it
    text, applied = fixed(spec, unsafe=True)  # --unsafe-fixes takes the did-you-mean
    meant = diagnostic.fix.edits[0].new.strip('"')
    assert text == spec.replace('"PICK_C"', f'"{meant}"') and len(applied) == 1


def test_sm101_without_a_did_you_mean_has_no_fix():
    spec = POSTERISH.replace('"GO_HOME"', '"XYZZY"')
    assert only(spec).fix == ()
    assert fixed(spec) == (spec, [])


def test_sm101_spelt_with_an_escape_gets_no_fix():
    spec = POSTERISH.replace('"GO_HOME"', '"GO\\u005FHOME"')
    diagnostic = only(spec)
    assert diagnostic.code == "SM101" and diagnostic.fix == ()


def test_sm101_name_that_needs_quotes_in_yaml():
    spec = (
        "sm_id: m\nstates: [A, 'GO HOME']\noutcomes: [DONE]\nstate_descriptions:\n"
        "    - state:\n        name: A\n        state_module_name: m.a\n        state_class_name: A\n"
        "        transitions:\n            - transition:\n                name: done\n                state: GO HOM\n"
        "    - state:\n        name: GO HOME\n        state_module_name: m.h\n        state_class_name: H\n"
        "        transitions:\n            - transition:\n                name: done\n                state: DONE\n"
    )
    diagnostic = only(spec, "spec.yaml")
    assert diagnostic.code == "SM101", diagnostic
    text, _ = fixed(spec, "spec.yaml")
    assert text == spec.replace("state: GO HOM\n", "state: GO HOME\n".replace("GO HOME", '"GO HOME"'))
    assert findings(text, "spec.yaml") == []


YAML = (
    "# legacy form\nsm_id: m\nstates: [GO_TO_TABLE, FIND]\noutcomes: [DONE, FAILED]\nstate_descriptions:\n"
    "    - state:\n        name: GO_TO_TABLE\n        state_module_name: m.go\n        state_class_name: Go\n"
    "        transitions:\n            - transition:\n                name: succeeded\n                state: FIND\n"
    "            - transition:\n                name: failed\n                state: FAILED\n"
    "    - state:\n        name: FIND\n        state_module_name: m.find\n        state_class_name: Find\n"
    "        transitions:\n            - transition:\n                name: succeeded\n                state: DONE\n"
    "            - transition:\n                name: failed\n                state: FAILED\n"
)


@pytest.mark.parametrize("spelt", ["FINDD", "'FINDD'", '"FINDD"'])
def test_sm101_in_yaml_keeps_the_quoting(spelt):
    spec = YAML.replace("state: FIND\n", f"state: {spelt}\n", 1)
    text, applied = fixed(spec, "spec.yaml")
    assert text == YAML.replace("state: FIND\n", f"state: {spelt.replace('FINDD', 'FIND')}\n", 1)
    assert [a.code for a in applied] == ["SM101"]


# -- SM104 / SM105 -----------------------------------------------------------------------


def test_sm104_misspelt_states_entry_takes_the_described_name():
    spec = POSTERISH.replace('states = ["UNDOCK", "GO_TO_HOME"]', 'states = ["UNDOCK", "GO_TO_HOEM"]').replace(
        'done = "GO_HOME"', 'done = "GO_TO_HOME"'
    )
    diagnostic = only(spec)
    assert (diagnostic.code, diagnostic.fix.safety, diagnostic.fix.message) == ("SM104", SAFE, "GO_TO_HOEM -> GO_TO_HOME")
    text, _ = fixed(spec)
    assert text == spec.replace('"GO_TO_HOEM"', '"GO_TO_HOME"') and findings(text) == []


def test_sm104_in_yaml():
    spec = YAML.replace("states: [GO_TO_TABLE, FIND]", "states: [GO_TO_TABEL, FIND]")
    text, applied = fixed(spec, "spec.yaml")
    assert text == YAML and [a.code for a in applied] == ["SM104"]


def test_sm104_without_a_near_table_has_no_fix():
    spec = POSTERISH.replace('"GO_TO_HOME"]', '"GO_TO_HOME", "PLACE"]').replace('done = "GO_HOME"', 'done = "GO_TO_HOME"')
    assert only(spec).code == "SM104" and only(spec).fix == ()


def test_sm105_alone_has_no_fix():
    spec = POSTERISH.replace('"UNDOCK", "GO_TO_HOME"', '"UNDOCK"').replace('done = "GO_HOME"', 'done = "DONE"')
    assert [(d.code, d.fix) for d in findings(spec)] == [("SM105", ())]


# -- SM102 -------------------------------------------------------------------------------

NO_INITIAL = HEAD.replace('"m"\n', '"m"\nstates = ["A", "B"]\n') + (
    "[state_descriptions.A]  # first\n" 'state_module_name = "m.a"\nstate_class_name = "A"\ntransitions = { done = "B", failed = "FAILED" }\n'
) + leaf("B", done="DONE", failed="FAILED")


def test_sm102_marks_the_first_state_when_unsafe_fixes_are_on():
    diagnostic = only(NO_INITIAL)
    assert (diagnostic.code, diagnostic.fix.safety) == ("SM102", UNSAFE)
    assert fixed(NO_INITIAL) == (NO_INITIAL, [])
    text, applied = fixed(NO_INITIAL, unsafe=True)
    assert text == NO_INITIAL.replace("# first\n", "# first\ninitial_state = true\n")
    assert [str(a) for a in applied] == [f"Fixed SM102 at {diagnostic.line}:{diagnostic.column}: initial_state = true on A"]
    assert findings(text) == []


def test_sm102_keeps_crlf_line_ends():
    spec = NO_INITIAL.replace("\n", "\r\n")
    text, _ = fixed(spec, unsafe=True)
    assert text == spec.replace("# first\r\n", "# first\r\ninitial_state = true\r\n")


@pytest.mark.parametrize(
    "spec",
    [
        NO_INITIAL.replace('done = "DONE", failed = "FAILED"', 'done = "A", failed = "FAILED"'),  # something enters A
        NO_INITIAL.replace('states = ["A", "B"]', 'states = ["B", "A"]'),  # B is entered by A
        NO_INITIAL.replace("# first\n", "# first\ninitial_state = false\n"),  # set already, to false
    ],
    ids=["entered", "first-entered", "set-false"],
)
def test_sm102_has_no_fix_when_the_first_state_is_not_a_clear_start(spec):
    diagnostic = next(d for d in findings(spec) if d.code == "SM102")
    assert diagnostic.fix == ()


def test_sm102_without_a_table_header_has_no_fix():
    spec = HEAD.replace('"m"\n', '"m"\nstates = ["A"]\n') + (
        '[state_descriptions]\nA = { state_module_name = "m.a", state_class_name = "A", transitions = { done = "DONE" } }\n'
    )
    diagnostic = next(d for d in findings(spec) if d.code == "SM102")
    assert diagnostic.fix == ()


# -- SM005 -------------------------------------------------------------------------------


def test_sm005_unknown_key_becomes_the_known_one():
    spec = POSTERISH.replace('done = "GO_HOME"', 'done = "GO_TO_HOME"').replace("initial_state = true", "initial_sate = true")
    diagnostic = only(spec)
    assert (diagnostic.code, diagnostic.fix.safety, diagnostic.fix.message) == ("SM005", SAFE, "initial_sate -> initial_state")
    text, _ = fixed(spec)
    assert text == spec.replace("initial_sate", "initial_state") and findings(text) == []


def test_sm005_quoted_key_stays_quoted():
    spec = POSTERISH.replace('done = "GO_HOME"', 'done = "GO_TO_HOME"').replace("initial_state = true", '"initial_sate" = true')
    text, _ = fixed(spec)
    assert text == spec.replace('"initial_sate"', '"initial_state"')


def test_sm005_no_fix_when_the_known_key_is_there_already():
    spec = POSTERISH.replace('done = "GO_HOME"', 'done = "GO_TO_HOME"').replace(
        "initial_state = true", "initial_state = true\ninitial_sate = true"
    )
    assert only(spec).code == "SM005" and only(spec).fix == ()


def test_sm005_in_yaml():
    spec = YAML.replace("        state_class_name: Find\n", "        state_clas_name: Find\n")
    diagnostics = findings(spec, "spec.yaml")
    assert [d.code for d in diagnostics][:1] == ["SM005"]
    text, _ = fixed(spec, "spec.yaml")
    assert text == YAML


# -- SM121 / SM122 (composed specs) --------------------------------------------------------


@pytest.fixture
def parts(tmp_path):
    shutil.copytree(EXAMPLES / "invalid" / "parts", tmp_path / "parts")
    return tmp_path


def test_sm121_argument_key_becomes_the_parameter(parts):
    spec = (EXAMPLES / "invalid" / "sm121_not_a_parameter.toml").read_text()
    path = str(parts / "spec.toml")
    text, applied = fixed(spec, path)
    assert text == spec.replace("{ surfce =", "{ surface =")
    assert [a.code for a in applied] == ["SM121"] and findings(text, path) == []


PARAMS = (
    'sm_id = "m"\nstates = ["LOOK"]\noutcomes = ["DONE"]\n[parameters]\nsurface = "table"\n'
    '[state_descriptions.LOOK]\nstate_module_name = "m.look"\nstate_class_name = "Look"\ninitial_state = true\n'
    'transitions = { done = "DONE" }\narguments = { target = { param = "surface" } }\n'
)


def test_sm122_param_name_becomes_the_parameter():
    spec = PARAMS.replace('param = "surface"', 'param = "surfce"')
    diagnostic = only(spec)
    assert (diagnostic.code, diagnostic.fix.safety) == ("SM122", SAFE)
    text, _ = fixed(spec)
    assert text == PARAMS and findings(text) == []


def test_sm122_without_a_near_parameter_has_no_fix():
    spec = PARAMS.replace('param = "surface"', 'param = "height"')
    codes = {d.code: d.fix for d in findings(spec)}
    assert codes["SM122"] == ()


# -- SM203 / SM205 (--source) ----------------------------------------------------------------

SOURCE = EXAMPLES / "source"


def test_sm203_transition_key_becomes_the_class_outcome_unsafely():
    spec = (SOURCE / "fetch.toml").read_text()
    assert "arrived" in spec
    typo = spec.replace("arrived =", "arived =", 1)
    path = str(SOURCE / "typo.toml")
    diagnostic = next(d for d in findings(typo, path, [str(SOURCE)]) if d.code == "SM203")
    assert diagnostic.fix.safety == UNSAFE and diagnostic.fix.message == "arived -> arrived"
    assert fixed(typo, path, roots=[str(SOURCE)]) == (typo, [])
    text, _ = fixed(typo, path, unsafe=True, roots=[str(SOURCE)])
    assert text == spec


def test_sm205_argument_key_becomes_a_key_the_class_reads_unsafely():
    spec = (SOURCE / "invalid" / "sm205_unread_argument.toml").read_text()
    path = str(SOURCE / "invalid" / "typo.toml")
    diagnostic = next(d for d in findings(spec, path, [str(SOURCE)]) if d.fix)
    assert (diagnostic.code, diagnostic.fix.safety, diagnostic.fix.message) == ("SM205", UNSAFE, "destinaton -> destination")
    text, applied = fixed(spec, path, unsafe=True, roots=[str(SOURCE)])
    assert text == spec.replace("\ndestinaton =", "\ndestination =") and [a.code for a in applied] == ["SM205"]


# -- applying: rounds, overlaps, undo ----------------------------------------------------------


def made(code, start, end, new, line=1, key=("k",), safe=True):
    edit = Edit(start, end, new, line, start + 1, line, end + 1)
    fix = Fix(f"{code} fix", SAFE if safe else UNSAFE, (), (edit,))
    return Diagnostic.make(code, "error", "m", key + (code,), position=(line, start + 1, line, end + 1), fix=fix)


def test_overlapping_fixes_wait_for_the_next_round():
    rounds = []

    def findings_of(text):  # two fixes of one span, offered again on what is left
        rounds.append(text)
        found = []
        if text.startswith("ab"):
            found.append(made("SM901", 0, 2, "AB"))
            found.append(made("SM902", 1, 3, "XY"))
        elif text.startswith("AB") and text[2] == "c":
            found.append(made("SM902", 2, 3, "C"))
        return found

    text, applied = fix_text("abcd", findings_of)
    assert text == "ABCd" and [a.code for a in applied] == ["SM901", "SM902"]
    assert rounds == ["abcd", "ABcd", "ABCd"]


def test_a_fix_that_brings_a_new_finding_is_undone():
    def findings_of(text):
        found = []
        if "bad" in text:
            found.append(made("SM901", text.index("bad"), text.index("bad") + 3, "worse"))
        if "good" in text:
            found.append(made("SM902", text.index("good"), text.index("good") + 4, "fine"))
        if "worse" in text:
            found.append(made("SM903", 0, 0, "", key=("other",)))
        return found

    text, applied = fix_text("bad good", findings_of)
    assert text == "bad fine" and [a.code for a in applied] == ["SM902"]


def test_a_fix_that_does_not_end_its_finding_is_undone():
    def findings_of(text):
        return [made("SM901", 0, 1, text[0] + "x")]  # always there, whatever it becomes

    assert fix_text("ab", findings_of) == ("ab", [])


def test_rounds_stop_at_ten():
    def findings_of(text):  # twelve insertions at one point: one a round, the others wait
        return [made("SM901", 0, 0, "x", key=(f"{i:02}",)) for i in range(len(text), 12)]

    text, applied = fix_text("", findings_of)
    assert len(applied) == 10 and text == "x" * 10


def test_unsafe_fixes_only_when_asked():
    def findings_of(text):
        return [made("SM901", 0, 1, "B", safe=False)] if text == "a" else []

    assert fix_text("a", findings_of) == ("a", [])
    assert fix_text("a", findings_of, unsafe=True)[0] == "B"


def test_apply_and_overlaps():
    first, second = Edit(0, 2, "X", 1, 1, 1, 3), Edit(2, 2, "Y", 1, 3, 1, 3)
    assert not overlaps(first, second) and overlaps(second, Edit(2, 2, "Z", 1, 3, 1, 3))
    assert overlaps(first, Edit(1, 3, "", 1, 2, 1, 4))
    assert apply("abcd", [second, first]) == "XYcd"
