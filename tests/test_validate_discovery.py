"""Which files `smdl validate` checks: spec detection, --specs-only, one visit per file, odd files."""

from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, ROOT, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.cli import cli

POSTER = EXAMPLES / "pick_and_place.toml"
UNDEFINED = EXAMPLES / "invalid" / "sm101_undefined_target.toml"
TRUNCATED = "".join(POSTER.read_text().splitlines(keepends=True)[:3])  # `head -3`

FOREIGN = {
    "pyproject.toml": '[project]\nname = "x"\n',
    "rustfmt.toml": 'edition = "2021"\nmax_width = 100\n',
    "book.toml": '[book]\ntitle = "A book"\n[output.html]\n',
    "Cargo.toml": '[package]\nname = "x"\nversion = "0.1.0"\n[dependencies]\n',
    "config.toml": '[build]\ntarget = "x86_64"\n',
}


def invoke(*args, input=None):
    return CliRunner().invoke(cli, ["validate", *map(str, args)], input=input, catch_exceptions=False)


def as_json(*args, input=None):
    result = invoke("--format", "json", *args, input=input)
    return result, json.loads(result.stdout)


def paths_of(document):
    return [f["path"] for f in document["files"]]


def smdl_process(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "smdl", *map(str, args)], capture_output=True, text=True, **kwargs)


# Spec detection --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "document, spec",
    [
        ({"sm_id": "x"}, True),
        ({"states": []}, True),
        ({"outcomes": ["DONE"]}, True),
        ({"state_descriptions": {}}, True),
        ({"sm_id": "x", "tool": {}}, True),
        ({}, False),
        ({"project": {"name": "x"}}, False),
        ({"tool": {"smdl": {"states": []}}}, False),  # nested keys do not count
        ({"edition": "2021"}, False),
        (["sm_id"], False),
    ],
)
@pytest.mark.parametrize("dialect", ["toml", "yaml"])
def test_is_spec_document(document, spec, dialect):
    from smdl.language.dialects import DIALECTS

    (chosen,) = [d for d in DIALECTS if d.name == dialect]
    assert chosen.is_spec(document) is spec


@pytest.mark.parametrize(
    "text, spec",
    [
        ('sm_id = "x\n', True),
        ('states = ["A",\n', True),
        ('  outcomes=["DONE"\n', True),
        ("[state_descriptions.A\n", True),
        ("[ state_descriptions ]\nx = \n", True),
        ('"sm_id" = "x\n', True),
        ("state_descriptions.A.state_class_name = \n", True),
        ('[tool\nname = "x"\n', False),
        ('description = "states = are fine here"\n[x\n', False),
        ("# sm_id = old\n[x\n", False),
        ("sm_identity = 1\n[x\n", False),
    ],
)
def test_broken_text_mentions_a_spec_key(text, spec):
    from smdl.language.detect import mentions_spec_key

    assert mentions_spec_key(text) is spec


def test_truncated_spec_in_a_directory_fails(tmp_path):
    (tmp_path / "specs").mkdir()
    (tmp_path / "specs" / "bad.toml").write_text(TRUNCATED)
    result, document = as_json(tmp_path / "specs")
    assert paths_of(document) == [str(tmp_path / "specs" / "bad.toml")]
    assert {d["code"] for d in document["files"][0]["diagnostics"]} == {"SM003"}
    assert document["summary"]["files_skipped"] == 0
    assert result.exit_code == 1


@pytest.mark.parametrize(
    "text",
    [
        'states = ["A"]\n',
        "[state_descriptions.A]\nstate_module_name = 'm'\n",
        'outcomes = ["DONE"]\n',
        'sm_id = "only"\n',
    ],
)
def test_any_top_level_key_makes_a_spec(tmp_path, text):
    (tmp_path / "part.toml").write_text(text)
    result, document = as_json(tmp_path)
    assert paths_of(document) == [str(tmp_path / "part.toml")]
    assert result.exit_code == 1


def test_foreign_toml_files_are_skipped_and_counted(tmp_path):
    for name, text in FOREIGN.items():
        (tmp_path / name).write_text(text)
    shutil.copy(POSTER, tmp_path / "machine.toml")
    result, document = as_json(tmp_path)
    assert paths_of(document) == [str(tmp_path / "machine.toml")]
    assert sorted(document["summary"]["skipped"]) == sorted(str(tmp_path / n) for n in FOREIGN)
    assert result.exit_code == 0
    text = invoke(tmp_path)
    assert text.stderr == f"All checks passed: 1 file checked ({len(FOREIGN)} other files skipped)\n"


def test_broken_files_in_a_directory(tmp_path):
    (tmp_path / "broken_spec.toml").write_text('sm_id = "x"\nstates = ["A",\n')
    (tmp_path / "broken_other.toml").write_text("[tool\nname = 1\n")
    (tmp_path / "latin1_spec.toml").write_bytes(b'sm_id = "d\xe9mo"\n')
    (tmp_path / "latin1_other.toml").write_bytes(b'title = "d\xe9mo"\n')
    result, document = as_json(tmp_path)
    found = {os.path.basename(f["path"]): [d["code"] for d in f["diagnostics"]] for f in document["files"]}
    assert found == {"broken_spec.toml": ["SM002"], "latin1_spec.toml": ["SM001"]}
    assert sorted(map(os.path.basename, document["summary"]["skipped"])) == ["broken_other.toml", "latin1_other.toml"]
    assert result.exit_code == 1


def test_directory_without_a_spec_prints_one_line(tmp_path):
    (tmp_path / "pyproject.toml").write_text(FOREIGN["pyproject.toml"])
    result = invoke(tmp_path)
    assert result.exit_code == 2
    assert result.stdout == ""
    assert result.stderr.count("\n") == 1
    assert "All checks passed" not in result.stderr
    assert result.stderr.startswith("smdl validate: error: no spec files found (1 other file skipped)")


def test_the_no_spec_line_says_yaml_specs_count_too(tmp_path):
    (tmp_path / "ci.yml").write_text("on: push\n")
    result = invoke(tmp_path)
    assert result.exit_code == 2
    assert "; a spec is a TOML or YAML file with any of `sm_id`, `states`" in result.stderr


def test_empty_directory_in_json_still_prints_a_document(tmp_path):
    result, document = as_json(tmp_path)
    assert result.exit_code == 2
    assert document["files"] == [] and document["summary"]["files_checked"] == 0


# --specs-only ----------------------------------------------------------------------------------


def test_named_foreign_files_fail_without_specs_only(tmp_path):
    path = tmp_path / "rustfmt.toml"
    path.write_text(FOREIGN["rustfmt.toml"])
    result = invoke(path)
    assert result.exit_code == 1 and "SM003" in result.stdout


def test_specs_only_skips_named_files_that_are_not_specs(tmp_path):
    names = []
    for name, text in FOREIGN.items():
        (tmp_path / name).write_text(text)
        names.append(tmp_path / name)
    (tmp_path / "broken.toml").write_text("[tool\n")
    (tmp_path / "ci.yml").write_text("on: push\n")
    shutil.copy(UNDEFINED, tmp_path / "spec.toml")
    result, document = as_json("--specs-only", *names, tmp_path / "broken.toml", tmp_path / "ci.yml", tmp_path / "spec.toml")
    assert paths_of(document) == [str(tmp_path / "spec.toml")]
    assert document["summary"]["files_skipped"] == len(FOREIGN) + 2
    assert result.exit_code == 1  # the spec's SM101


def test_specs_only_still_checks_broken_specs_and_missing_files(tmp_path):
    (tmp_path / "bad.toml").write_text(TRUNCATED)
    assert invoke("--specs-only", tmp_path / "bad.toml").exit_code == 1
    (tmp_path / "syntax.toml").write_text('states = ["A",\n')
    result = invoke("--specs-only", tmp_path / "syntax.toml")
    assert result.exit_code == 1 and "SM002" in result.stdout
    assert invoke("--specs-only", tmp_path / "missing.toml").exit_code == 2


def test_specs_only_with_no_spec_passes_with_one_line(tmp_path):
    path = tmp_path / "book.toml"
    path.write_text(FOREIGN["book.toml"])
    result = invoke("--specs-only", path)
    assert result.exit_code == 0
    assert result.stdout == ""
    assert result.stderr == "No spec files to check (1 other file skipped)\n"


def test_specs_only_fast_path_matches_click(tmp_path, capsys):
    from smdl.entry import main

    (tmp_path / "rustfmt.toml").write_text(FOREIGN["rustfmt.toml"])
    args = ["--specs-only", str(tmp_path / "rustfmt.toml"), str(UNDEFINED)]
    with pytest.raises(SystemExit) as exit_info:
        main(["validate", *args])
    fast = capsys.readouterr()
    slow = invoke(*args)
    assert exit_info.value.code == slow.exit_code == 1
    assert (fast.out, fast.err) == (slow.stdout, slow.stderr)


# One result per real file ----------------------------------------------------------------------


def test_each_real_file_is_validated_once(tmp_path, monkeypatch):
    folder = tmp_path / "dd"
    folder.mkdir()
    shutil.copy(UNDEFINED, folder / "x.toml")
    os.symlink(folder / "x.toml", tmp_path / "link.toml")
    os.link(folder / "x.toml", tmp_path / "hard.toml")
    monkeypatch.chdir(tmp_path)
    for args in (
        ["dd", "dd/x.toml"],
        ["dd/x.toml", "./dd/x.toml", "dd/../dd/x.toml"],
        ["dd/x.toml", "link.toml"],
        ["link.toml", "dd"],
        ["hard.toml", "dd/x.toml"],
        [str(folder / "x.toml"), "dd/x.toml"],
    ):
        result, document = as_json(*args)
        assert len(document["files"]) == 1, args
        assert document["files"][0]["path"] in (args[0], os.path.join(args[0], "x.toml"))
        assert document["summary"]["errors"] == 1


def test_a_missing_file_named_twice_is_reported_once(tmp_path):
    result, document = as_json(tmp_path / "nope.toml", tmp_path / "." / "nope.toml")
    assert len(document["files"]) == 1 and result.exit_code == 2


def test_stdin_twice_is_read_once():
    result, document = as_json("-", "-", input=UNDEFINED.read_bytes())
    assert paths_of(document) == ["<stdin>"]
    assert [d["code"] for d in document["files"][0]["diagnostics"]] == ["SM101"]


# Files that are not regular --------------------------------------------------------------------

needs_fifo = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")


@needs_fifo
def test_named_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "spec.toml"
    os.mkfifo(fifo)
    result = smdl_process("validate", fifo, timeout=60)
    assert result.returncode == 2
    assert "SM001 Cannot read file: not a regular file but a named pipe (FIFO)" in result.stdout
    assert "Traceback" not in result.stderr


@needs_fifo
def test_fifo_in_a_directory_is_skipped_unopened(tmp_path):
    os.mkfifo(tmp_path / "pipe.toml")
    shutil.copy(POSTER, tmp_path / "a.toml")
    result = smdl_process("validate", "--format", "json", tmp_path, timeout=60)
    document = json.loads(result.stdout)
    assert paths_of(document) == [str(tmp_path / "a.toml")]
    assert document["summary"]["skipped"] == [str(tmp_path / "pipe.toml")]
    assert result.returncode == 0


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="no /dev/null")
def test_a_device_is_refused():
    result = invoke("/dev/null")
    assert result.exit_code == 2
    assert "not a regular file but a character device" in result.stdout


def test_other_commands_refuse_a_fifo_too(tmp_path):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs on this platform")
    os.mkfifo(tmp_path / "spec.toml")
    result = smdl_process("render", "diagram", tmp_path / "spec.toml", timeout=60)
    assert result.returncode == 2 and "not a regular file" in result.stderr


# Ctrl-C ----------------------------------------------------------------------------------------


def test_interrupt_during_validate_is_one_line_and_exit_130():
    from io import StringIO

    from smdl.lint import Options, execute

    class Interrupting:
        def read(self):
            raise KeyboardInterrupt

    out, err = StringIO(), StringIO()
    assert execute(Options(paths=["-"]), stdin=Interrupting(), stdout=out, stderr=err) == 130
    assert err.getvalue() == "smdl validate: interrupted\n"


READ_SYSCALL = {"x86_64": "0", "amd64": "0", "aarch64": "63", "arm64": "63"}.get(platform.machine().lower())


def blocked_reading_stdin(pid: int) -> bool:
    """Whether process ``pid`` sleeps in a read of its standard input (a pipe), from Linux's /proc."""
    try:
        with open(f"/proc/{pid}/wchan", encoding="ascii") as stream:
            if "pipe_read" in stream.read():
                return True
        with open(f"/proc/{pid}/syscall", encoding="ascii") as stream:
            fields = stream.read().split()
    except OSError:
        return False
    return len(fields) > 1 and fields[0] == READ_SYSCALL and fields[1] == "0x0"


def default_sigint():
    """In the child before it runs Python: Ctrl-C acts as it does in a terminal. A suite started in the
    background by a shell without job control (`pytest &` in a script, nohup) ignores SIGINT, every
    child inherits that, and Python then never raises KeyboardInterrupt (as a background job should)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.skipif(not os.path.isdir("/proc/self") or READ_SYSCALL is None,
                    reason="needs Linux's /proc to know when the child waits on its standard input")
@pytest.mark.parametrize("args", [["validate", "-"], ["validate", "--format", "json", "-"]])
def test_ctrl_c_on_a_real_process(args):
    """Ctrl-C while validate waits for its standard input: one line, exit 130. The signal is sent once
    the child is seen blocked in that read (never after a guessed start-up time)."""
    process = subprocess.Popen(
        [sys.executable, "-m", "smdl", *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, cwd=ROOT, preexec_fn=default_sigint,
    )
    try:
        deadline = time.monotonic() + 120
        while not blocked_reading_stdin(process.pid):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "smdl never started reading its standard input"
            time.sleep(0.01)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 130, err
    assert out == ""
    assert err == "smdl validate: interrupted\n"


# YAML ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["machine.yaml", "machine.YML"])
def test_a_yaml_spec_is_read_as_the_legacy_dialect(tmp_path, name):
    path = tmp_path / name
    path.write_text("sm_id: demo\nstates: [A]\n")
    result = invoke(path)
    assert result.exit_code == 1
    assert "SM002" not in result.stdout and "SM001" not in result.stdout
    assert "SM003" in result.stdout  # a YAML spec missing `outcomes` and `state_descriptions`


def test_broken_yaml_in_a_directory_is_a_spec_when_a_line_starts_with_a_key(tmp_path):
    (tmp_path / "ci.yaml").write_text("jobs: [\n")
    (tmp_path / "spec.yaml").write_text("sm_id: demo\nstates: [\n")
    result = invoke(tmp_path)
    assert "spec.yaml" in result.stdout and "SM002" in result.stdout
    assert "ci.yaml" not in result.stdout


# Hypothesis: detection agrees with its rule on any text ---------------------------------------

toml_like = st.lists(
    st.sampled_from(['sm_id = "x"', 'states = ["A"]', "outcomes = []", "[state_descriptions.A]", "[tool]", 'name = "x"',
                     "edition = 1", "[", '"', "x = ", "# states = 1", "  states=[", "\t[[outcomes]]"]),
    max_size=6,
).map("\n".join)


@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=st.one_of(toml_like, st.text(max_size=80)))
def test_detection_follows_its_rule(text):
    import tomli

    from smdl.language.detect import SPEC_KEYS, mentions_spec_key
    from smdl.validate.pipeline import validate_text

    result = validate_text(text, "x.toml", only_specs=True)
    try:
        document = tomli.loads(text)
        expected = any(key in document for key in SPEC_KEYS)
    except tomli.TOMLDecodeError:
        expected = mentions_spec_key(text)
    except RecursionError:
        return
    assert (result is not None) == expected
    if result is not None:
        assert validate_text(text, "x.toml").diagnostics == result.diagnostics
