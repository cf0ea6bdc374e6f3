"""`smdl render diagram` through click: formats, output files, --check, missing Graphviz."""

from __future__ import annotations

import shutil

import pytest
from click.testing import CliRunner
from golden_support import read as read_golden

from smdl.cli import cli
from tests.testgen_support.specs import POSTERS, spec_toml

PICK = str(POSTERS[0])
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz `dot` is not installed (apt-get install graphviz)")


def invoke(*args, **kwargs):
    return CliRunner().invoke(cli, ["render", "diagram", *args], catch_exceptions=False, **kwargs)


def test_dot_to_stdout_by_default():
    result = invoke(PICK)
    assert result.exit_code == 0
    assert result.stdout == read_golden("diagrams/pick_and_place.dot")
    assert result.stderr == ""


@pytest.mark.parametrize(("suffix", "golden"), [(".dot", "pick_and_place.dot"), (".gv", "pick_and_place.dot"), (".mmd", "pick_and_place.mmd"), (".md", "pick_and_place.md")])
def test_format_follows_the_extension(tmp_path, suffix, golden):
    out = tmp_path / f"diagram{suffix}"
    result = invoke(PICK, "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert out.read_text() == read_golden(f"diagrams/{golden}")
    assert result.stdout == "" and f"wrote {out}" in result.stderr


def test_format_option_wins_over_extension(tmp_path):
    out = tmp_path / "diagram.txt"
    assert invoke(PICK, "-o", str(out), "--format", "mermaid").exit_code == 0
    assert out.read_text() == read_golden("diagrams/pick_and_place.mmd")


def test_rankdir_and_markdown_to_stdout():
    assert invoke(PICK, "--rankdir", "TB").stdout == read_golden("diagrams/pick_and_place.tb.dot")
    assert invoke(PICK, "-f", "markdown", "-o", "-").stdout == read_golden("diagrams/pick_and_place.md")


def test_unknown_extension_is_a_usage_error(tmp_path):
    result = invoke(PICK, "-o", str(tmp_path / "d.txt"))
    assert result.exit_code == 2
    assert "cannot tell the format" in result.stderr and "--format" in result.stderr
    assert not (tmp_path / "d.txt").exists()


@needs_dot
@pytest.mark.parametrize(("fmt", "magic"), [("svg", b"<?xml"), ("png", b"\x89PNG"), ("pdf", b"%PDF")])
def test_graphviz_formats(tmp_path, fmt, magic):
    out = tmp_path / f"d.{fmt}"
    result = invoke(PICK, "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert out.read_bytes().startswith(magic)
    assert invoke(PICK, "-o", str(out), "--check").exit_code == 0  # same spec, same bytes


@needs_dot
def test_svg_to_stdout():
    result = invoke(PICK, "-f", "svg")
    assert result.exit_code == 0 and "</svg>" in result.stdout


def test_missing_dot_says_how_to_install_it(tmp_path):
    out = tmp_path / "d.svg"
    result = invoke(PICK, "-o", str(out), env={"PATH": str(tmp_path)})
    assert result.exit_code == 2
    assert "Graphviz `dot` program is needed" in result.stderr and "apt-get install graphviz" in result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert not out.exists()
    assert invoke(PICK, "-o", str(tmp_path / "d.dot"), env={"PATH": str(tmp_path)}).exit_code == 0  # DOT needs no Graphviz


def test_check_reports_drift_and_writes_nothing(tmp_path):
    out = tmp_path / "d.dot"
    missing = invoke(PICK, "-o", str(out), "--check")
    assert missing.exit_code == 1 and "would be created" in missing.stderr and not out.exists()
    invoke(PICK, "-o", str(out))
    up_to_date = invoke(PICK, "-o", str(out), "--check")
    assert up_to_date.exit_code == 0 and "up to date" in up_to_date.stderr
    out.write_text(out.read_text().replace("PICK", "PIKC"))
    before = out.read_text()
    drift = invoke(PICK, "-o", str(out), "--check")
    assert drift.exit_code == 1
    assert f"{out}: out of date" in drift.stderr and '+  s2 [label="PICK", id="state-PICK"];' in drift.stderr
    assert out.read_text() == before
    assert invoke(PICK, "-o", str(out), "--check", "--rankdir", "TB").exit_code == 1


def test_check_needs_a_file():
    result = invoke(PICK, "--check")
    assert result.exit_code == 2 and "-o FILE" in result.stderr


def test_spec_with_errors_is_drawn_with_its_problems(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(spec_toml("bad", ["A"], ["DONE"], {"A": {"done": "DONNE"}}))
    result = invoke(str(spec))
    assert result.exit_code == 0
    assert "SM101" in result.stderr and "did you mean `DONE`" in result.stderr
    assert 'label="DONNE\\n(undefined)"' in result.stdout and "undefined target (SM101)" in result.stdout
    plain = invoke(str(spec), "--no-lint")
    assert "SM101" not in plain.stdout and "(undefined)" not in plain.stdout


def test_unparsable_spec_cannot_be_drawn(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text("this is = = not toml\n")
    result = invoke(str(spec))
    assert result.exit_code == 2
    assert "SM002" in result.stderr and "cannot be drawn" in result.stderr and result.stdout == ""
    assert invoke(str(tmp_path / "nope.toml")).exit_code == 2


def test_unwritable_output_is_reported(tmp_path):
    result = invoke(PICK, "-o", str(tmp_path / "no" / "such" / "d.dot"))
    assert result.exit_code == 2 and "cannot write" in result.stderr


def test_pdf_dates_are_normalised():
    from smdl.generate.diagram.graphviz import normalise_pdf

    made = b"<< /Producer (cairo)\n   /CreationDate (D:20261215032947Z)\n   /ModDate (D:20261215032948+01'00') >>"
    assert normalise_pdf(made) == b"<< /Producer (cairo)\n   /CreationDate (D:19700101000000Z)\n   /ModDate (D:19700101000000+01'00') >>"
    assert normalise_pdf(b"%PDF no dates") == b"%PDF no dates"


@needs_dot
def test_pdf_check_does_not_depend_on_the_second_it_was_drawn(tmp_path, monkeypatch):
    """The clock is faked: every `dot` run stamps its PDF one second later than the one before."""
    import re
    import subprocess

    from smdl.generate.diagram import graphviz

    real_run = subprocess.run
    seconds = iter(range(10, 60))

    def later_each_time(*args, **kwargs):
        done = real_run(*args, **kwargs)
        stamp = b"D:20260101000%03d" % next(seconds)
        done.stdout = re.sub(rb"D:\d{14}", stamp, done.stdout)
        return done

    monkeypatch.setattr(graphviz.subprocess, "run", later_each_time)
    out = tmp_path / "d.pdf"
    assert invoke(PICK, "-o", str(out)).exit_code == 0
    assert re.findall(rb"/CreationDate \(D:(\d{14})", out.read_bytes()) == [b"19700101000000"]
    check = invoke(PICK, "-o", str(out), "--check")
    assert check.exit_code == 0 and "up to date" in check.stderr, check.stderr


@pytest.mark.parametrize("fmt", ["dot", "mermaid"])
def test_output_equal_to_the_spec_is_refused(tmp_path, fmt):
    spec = tmp_path / "s.toml"
    spec.write_text(POSTERS[0].read_text())
    before = spec.read_bytes()
    (tmp_path / "link.toml").symlink_to(spec)
    for target in (str(spec), str(tmp_path / "." / "s.toml"), str(tmp_path / "link.toml")):
        result = invoke(str(spec), "-f", fmt, "-o", target)
        assert result.exit_code == 2 and "refusing to write the diagram over its spec" in result.stderr
        assert spec.read_bytes() == before
    assert invoke(str(spec), "-f", fmt, "-o", str(spec), "--check").exit_code == 1  # comparing writes nothing


@pytest.mark.parametrize("length", [242, 250, 255])
def test_longest_file_names_can_be_written(tmp_path, length):
    out = tmp_path / ("d" * (length - 4) + ".dot")
    assert len(out.name.encode()) == length
    result = invoke(PICK, "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert out.read_text() == read_golden("diagrams/pick_and_place.dot")
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary file left


def test_write_atomic_writes_bytes_as_they_are(tmp_path):
    from smdl.fileio import write_atomic

    data = bytes(range(256))
    write_atomic(tmp_path / "b.bin", data)
    assert (tmp_path / "b.bin").read_bytes() == data
    write_atomic(tmp_path / "t.txt", "ü\r\n")
    assert (tmp_path / "t.txt").read_bytes() == "ü\r\n".encode()


def test_engine_option_forces_a_layout():
    assert invoke(PICK, "--engine", "dot").stdout == read_golden("diagrams/pick_and_place.dot")
    forced = invoke(PICK, "--engine", "sfdp")
    assert forced.exit_code == 0 and 'layout="sfdp"' in forced.stdout and 'overlap="prism"' in forced.stdout
    bad = invoke(PICK, "--engine", "neato")
    assert bad.exit_code == 2 and "--engine" in bad.stderr
