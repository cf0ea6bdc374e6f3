"""Bad input gets a clear diagnostic or usage error, never a traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import EXAMPLES, ROOT, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.language.read import decode
from smdl.rules import all_rules
from smdl.validate.pipeline import validate_text

KNOWN_CODES = {rule.code for rule in all_rules()}
POSTER = (EXAMPLES / "pick_and_place.toml").read_text()


def smdl(*args, input=None):
    """Run the real console entry point in a subprocess, as a user would."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "smdl", *args], input=input, capture_output=True, env=env)


def codes(text):
    return [d.code for d in validate_text(text).diagnostics]


def test_bom_is_accepted():
    source, diagnostics = decode("x.toml", b"\xef\xbb\xbf" + POSTER.encode())
    assert not diagnostics and validate_text(source.text).diagnostics == []


def test_empty_file_lacks_the_required_keys():
    assert codes("") == ["SM003"] * 4


@pytest.mark.parametrize("data", [os.urandom(256) + b"\xff", b"\x00\x01\x02\xfe", b"sm_id = \"caf\xe9\"\n"])
def test_binary_or_latin1_is_sm001(tmp_path, data):
    path = tmp_path / "x.toml"
    path.write_bytes(data)
    result = smdl("validate", "--format", "json", str(path))
    assert result.returncode == 1, result.stderr
    assert b"Traceback" not in result.stderr
    document = json.loads(result.stdout)
    assert document["files"][0]["diagnostics"][0]["code"] == "SM001"


def test_nul_character_is_a_syntax_error():
    assert codes('sm_id = "a\x00b"\n') == ["SM002"]


def test_deep_nesting(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "[" * 10_000 + "]" * 10_000 + "\n")
    result = smdl("validate", str(path))
    assert result.returncode == 1
    assert b"SM002" in result.stdout and b"nested too deeply" in result.stdout
    assert b"Traceback" not in result.stderr


def test_duplicate_keys_are_a_syntax_error():
    assert codes('sm_id = "a"\nsm_id = "b"\n') == ["SM002"]


def test_wrong_types_everywhere():
    text = '''sm_id = 5
states = "A"
outcomes = {a = 1}
success_outcomes = [1]
arguments = []
state_descriptions = 3
'''
    found = validate_text(text).diagnostics
    assert [d.code for d in found] == ["SM004"] * 6
    assert [d.line for d in found] == [1, 2, 3, 4, 5, 6]


def test_missing_file_and_empty_directory_are_usage_errors(tmp_path):
    assert smdl("validate", str(tmp_path / "missing.toml")).returncode == 2
    result = smdl("validate", str(tmp_path))
    assert result.returncode == 2
    assert b"no spec files found" in result.stderr


@pytest.mark.slow  # a file of several megabytes through the command
def test_large_file(tmp_path):
    """About 50 MB: validates without error, within memory, no traceback."""
    lines = ['sm_id = "big"', 'outcomes = ["DONE"]']
    n = 150_000
    lines.append("states = [" + ",".join(f'"S{i}"' for i in range(n)) + "]")
    pad = "x" * 200
    for i in range(n):
        nxt = f"S{i + 1}" if i + 1 < n else "DONE"
        lines.append(f'[state_descriptions.S{i}]\nstate_module_name = "m"\nstate_class_name = "C"\n')
        lines.append(("initial_state = true\n" if i == 0 else "") + f'transitions = {{ ok = "{nxt}" }}\narguments = {{ pad = "{pad}" }}')
    path = tmp_path / "big.toml"
    path.write_text("\n".join(lines) + "\n")
    assert path.stat().st_size > 45_000_000
    result = smdl("validate", str(path))
    assert result.returncode == 0, result.stdout[:500]
    assert b"All checks passed" in result.stderr


HOSTILE = ['q"uote', "new\nline", "ünï©ødé", "x" * 10_000, "back\\slash", "<b>{|}", "tab\there", "#hash", "'''", "{{ x }}"]


def _toml_string(text):
    return json.dumps(text, ensure_ascii=False)


def test_hostile_names_get_readable_messages():
    lines = [f"sm_id = {_toml_string(HOSTILE[0])}", "states = [" + ", ".join(map(_toml_string, HOSTILE)) + "]", 'outcomes = ["DONE"]']
    for i, state in enumerate(HOSTILE):
        nxt = HOSTILE[i + 1] if i + 1 < len(HOSTILE) else "DONE"
        lines += [f"[state_descriptions.{_toml_string(state)}]", 'state_module_name = "m"', 'state_class_name = "C"']
        lines += ["initial_state = true"] if i == 0 else []
        lines += [f"[state_descriptions.{_toml_string(state)}.transitions]", f"{_toml_string('go ' + state)} = {_toml_string(nxt)}"]
    text = "\n".join(lines) + "\n"
    assert validate_text(text).diagnostics == []
    broken = text.replace('= "DONE"', '= "DON\\nE"')
    found = validate_text(broken).diagnostics
    assert sorted(d.code for d in found) == ["SM101"]  # which says that DONE is no longer reached
    for diagnostic in found:
        assert "\n" not in diagnostic.message and len(diagnostic.message) < 400
    assert "`DON\\nE`" in next(d.message for d in found if d.code == "SM101")


def _check_result(text):
    result = validate_text(text)
    lines = text.split("\n")
    for d in result.diagnostics:
        assert d.code in KNOWN_CODES
        assert 1 <= d.line <= len(lines), d
        assert 1 <= d.column <= len(lines[d.line - 1]) + 1, d
        assert (d.end_line, d.end_column) >= (d.line, d.column), d
        assert d.end_line <= len(lines), d
        assert d.message and "\n" not in d.message


@settings(max_examples=examples(300), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=300))
def test_random_text_never_escapes(text):
    _check_result(text)


@st.composite
def mutated_specs(draw):
    """A poster example with a few random edits: deleted, inserted or duplicated pieces."""
    text = POSTER
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(text)))
        kind = draw(st.sampled_from(["delete", "insert", "duplicate_line", "swap_lines"]))
        if kind == "delete":
            text = text[:at] + text[at + draw(st.integers(1, 30)) :]
        elif kind == "insert":
            text = text[:at] + draw(st.sampled_from(['"', "[", "]", "=", "\n", "#", "{", "true", "x = 1\n", "é", "\\"])) + text[at:]
        else:
            lines = text.split("\n")
            i = draw(st.integers(0, len(lines) - 1))
            j = draw(st.integers(0, len(lines) - 1))
            if kind == "duplicate_line":
                lines.insert(j, lines[i])
            else:
                lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
    return text


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_specs())
def test_mutated_specs_never_escape(text):
    _check_result(text)
