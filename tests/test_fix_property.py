"""Property tests of fixes: a random valid spec with one injected typo (a transition target, a
`states` entry, an argument key of a nested machine) is restored byte for byte when the fix is
safe, left as it is by ``--fix`` when it is not; a fix changes nothing but the token it names;
fixing twice changes nothing more.
"""

from __future__ import annotations

import pytest
from conftest import examples
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from smdl.validate import Session, Source
from smdl.validate.fix import fix_text, validator

PARAMETERS = ("surface", "number_of_retries", "target_pose", "speed_limit")
PART = (
    'sm_id = "arm"\nstates = ["MOVE"]\noutcomes = ["MOVED", "STUCK"]\n[parameters]\n'
    + "".join(f'{p} = "x"\n' for p in PARAMETERS)
    + '[state_descriptions.MOVE]\nstate_module_name = "m.arm"\nstate_class_name = "Move"\ninitial_state = true\n'
    + 'transitions = { done = "MOVED", failed = "STUCK" }\n'
    + "arguments = { "
    + ", ".join(f'{p} = {{ param = "{p}" }}' for p in PARAMETERS)
    + " }\n"
)

NAMES = st.from_regex(r"[A-Z]{3,7}(_[A-Z]{3,7})?", fullmatch=True).filter(lambda n: n not in ("DONE", "FAILED"))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("fixprop")
    (root / "arm.toml").write_text(PART)
    return root


def spec_text(states, uses_arm):
    lines = ['sm_id = "m"  # a random machine', "states = [" + ", ".join(f'"{s}"' for s in states) + "]",
             'outcomes = ["DONE", "FAILED"]']
    for i, state in enumerate(states):
        following = states[i + 1] if i + 1 < len(states) else "DONE"
        lines.append(f"\n[state_descriptions.{state}]")
        if uses_arm and i == 0:
            lines.append('machine = "arm.toml"')
            lines.append("initial_state = true")
            lines.append(f"transitions = {{ MOVED = '{following}', STUCK = \"FAILED\" }}")
            lines.append("arguments = { " + ", ".join(f'{p} = "v{j}"' for j, p in enumerate(PARAMETERS[:2])) + " }")
            continue
        lines.append(f'state_module_name = "m.s{i}"')
        lines.append(f'state_class_name = "S{i}"')
        if i == 0:
            lines.append("initial_state = true")
        lines.append(f"transitions = {{ done = '{following}', failed = \"FAILED\" }}  # to {following}")
    return "\n".join(lines) + "\n"


@st.composite
def typo(draw, word):
    """``word`` one edit away: a character dropped, doubled or two swapped."""
    kind = draw(st.sampled_from(["drop", "double", "swap"]))
    at = draw(st.integers(0, len(word) - 2))
    if kind == "drop":
        return word[:at] + word[at + 1 :]
    if kind == "double":
        return word[: at + 1] + word[at] + word[at + 1 :]
    return word[:at] + word[at + 1] + word[at] + word[at + 2 :]


@st.composite
def broken_specs(draw):
    states = draw(st.lists(NAMES, min_size=2, max_size=6, unique=True))
    uses_arm = draw(st.booleans())
    text = spec_text(states, uses_arm)
    where = draw(st.sampled_from(["target", "states"] + (["argument"] if uses_arm else [])))
    if where == "argument":
        name = PARAMETERS[draw(st.integers(0, 1))]
        wrong = draw(typo(name))
        return text, text.replace(f"{name} = \"v", f"{wrong} = \"v", 1), name, wrong
    index = draw(st.integers(1, len(states) - 1))
    name = states[index]
    wrong = draw(typo(name))
    assume(wrong not in states and wrong not in ("DONE", "FAILED", "MOVED", "STUCK"))
    if where == "target":
        broken = text.replace(f"= '{name}',", f"= '{wrong}',", 1)
    else:
        broken = text.replace(f'"{name}"', f'"{wrong}"', 1)
    return text, broken, name, wrong


def findings(folder, text):
    return list(Session().validate(Source(str(folder / "spec.toml"), text)).result.diagnostics)


@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                            HealthCheck.filter_too_much])
@given(case=broken_specs())
def test_a_typo_is_restored_exactly_when_its_fix_is_safe(folder, case):
    original, broken, name, wrong = case
    assert findings(folder, original) == []
    found = findings(folder, broken)
    assert found, broken
    for diagnostic in found:
        for edit in diagnostic.fix.edits if diagnostic.fix else ():
            # a fix touches only the token that spells the wrong name
            assert broken[edit.start : edit.end].strip("\"'") == wrong
            assert edit.new.strip("\"'") == diagnostic.fix.message.split(" -> ")[1]
    check = validator(Session, str(folder / "spec.toml"))
    fixed, applied = fix_text(broken, check)
    safe = [d for d in found if d.fix and d.fix.safe]
    if safe:
        assert fixed == original, (broken, [d.message for d in found])
        assert applied
    else:
        assert fixed == broken and applied == []
    # every byte outside the edits is kept: the fixed text is the broken one with the tokens replaced
    unsafe_fixed, _ = fix_text(broken, check, unsafe=True)
    assert _outside_equal(broken, unsafe_fixed, wrong)
    # idempotent: a second run changes nothing
    assert fix_text(fixed, check) == (fixed, [])


def _outside_equal(before: str, after: str, wrong: str) -> bool:
    """Whether ``after`` is ``before`` with some occurrences of ``wrong`` replaced (nothing else changed)."""
    pieces = before.split(wrong)
    at = 0
    for i, piece in enumerate(pieces):
        found = after.find(piece, at)
        if found < 0 or (i == 0 and found != 0):
            return False
        at = found + len(piece)
    return at == len(after)
