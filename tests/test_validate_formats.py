"""Report formats stay valid whatever the file names: UTF-8, JSON, SARIF URIs, related locations."""

from __future__ import annotations

import json
import os
import string
import subprocess
import sys
from urllib.parse import unquote_to_bytes

import pytest
from conftest import EXAMPLES, SARIF_SCHEMA, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.report import Summary, formatter
from smdl.rules.diagnostics import Diagnostic
from smdl.validate.pipeline import FileResult

UNDEFINED = (EXAMPLES / "invalid" / "sm101_undefined_target.toml").read_bytes()
URI_CHARACTERS = set(string.ascii_letters + string.digits + "-._~:/?#[]@!$&'()*+,;=%")


def finding(related=()):
    return Diagnostic.make("SM101", "error", "Transition `done` of state `A` goes to `B`", ("state_descriptions", "A"),
                           position=(3, 5, 3, 9), related=related)


def render(fmt, results, skipped=()):
    return formatter(fmt)(results, Summary(results, list(skipped)), False)


def sarif_schema_validator():
    jsonschema = pytest.importorskip("jsonschema")
    if not SARIF_SCHEMA.is_file():
        pytest.skip("the SARIF 2.1.0 schema (../shared/reference) is not present in this checkout")
    return jsonschema.Draft7Validator(json.loads(SARIF_SCHEMA.read_text()))


def uris(document):
    run = document["runs"][0]
    for result in run["results"]:
        for location in result["locations"] + result.get("relatedLocations", []):
            yield location["physicalLocation"]["artifactLocation"]["uri"]


# Non-UTF-8 and odd file names, for real -------------------------------------------------------

needs_bytes_names = pytest.mark.skipif(sys.platform in ("win32", "darwin"), reason="file names must be free bytes")


@needs_bytes_names
@pytest.mark.parametrize("fmt", ["text", "json", "sarif", "github"])
def test_non_utf8_file_name_gives_valid_utf8_output(tmp_path, fmt):
    name = b"d\xe9mo spec.toml"
    (tmp_path / os.fsdecode(name)).write_bytes(UNDEFINED)
    result = subprocess.run(
        [sys.executable, "-m", "smdl", "validate", "--format", fmt, os.fsdecode(name)],
        capture_output=True, cwd=tmp_path, timeout=120,
    )
    assert result.returncode == 1, result.stderr
    out = result.stdout.decode("utf-8")  # strict: raises on invalid UTF-8
    result.stderr.decode("utf-8")
    assert "Traceback" not in result.stderr.decode()
    if fmt in ("text", "github"):
        assert "d\\xe9mo spec.toml:16:24:" in out or "file=d\\xe9mo spec.toml," in out
    else:
        document = json.loads(out)
        if fmt == "sarif":
            (uri,) = set(uris(document))
            assert uri == "d%E9mo%20spec.toml"
            assert unquote_to_bytes(uri) == name
        else:
            assert document["files"][0]["path"] == "d\\xe9mo spec.toml"


@pytest.mark.parametrize(
    "name, uri",
    [
        ("a b.toml", "a%20b.toml"),
        ("c#1.toml", "c%231.toml"),
        ("100%.toml", "100%25.toml"),
        ("démo.toml", "d%C3%A9mo.toml"),
        ("sub/x.toml", "sub/x.toml"),
        ("./sub/x.toml", "sub/x.toml"),
        ("a:b.toml", "a%3Ab.toml"),
        ("<stdin>", "%3Cstdin%3E"),
    ],
)
def test_relative_sarif_uris_are_percent_encoded(name, uri):
    from smdl.report.sarif import artifact_uri

    assert artifact_uri(name) == uri


def test_file_uris_outside_the_working_directory_are_percent_encoded(tmp_path, monkeypatch):
    from smdl.report.sarif import artifact_uri

    inside = tmp_path / "cwd"
    inside.mkdir()
    monkeypatch.chdir(inside)
    outside = str(tmp_path / "other dir" / "n#1 é%.toml")
    uri = artifact_uri(outside)
    assert uri.startswith("file:///")
    assert set(uri) <= URI_CHARACTERS and " " not in uri
    assert uri.endswith("/other%20dir/n%231%20%C3%A9%25.toml")
    assert unquote_to_bytes(uri[len("file://"):]) == os.fsencode(outside)
    assert artifact_uri(str(inside / "a b.toml")) == "a%20b.toml"


def test_sarif_with_odd_names_validates_and_has_no_information_uri(tmp_path, monkeypatch):
    validator = sarif_schema_validator()
    monkeypatch.chdir(tmp_path)
    results = [FileResult(n, [finding()]) for n in ("a b.toml", "c#1.toml", "100%.toml", "démo.toml", "/elsewhere/x y.toml")]
    document = json.loads(render("sarif", results))
    validator.validate(document)
    assert "informationUri" not in document["runs"][0]["tool"]["driver"]
    for uri in uris(document):
        assert set(uri) <= URI_CHARACTERS, uri


# Related locations -----------------------------------------------------------------------------

RELATED = (("states/pick.py", 12, 5, "class `Pick` is defined here"), ("a b.toml", 2, 1, "and listed here"))


def test_related_locations_in_text():
    text = render("text", [FileResult("s.toml", [finding(RELATED)])])
    assert text.splitlines() == [
        "s.toml:3:5: SM101 Transition `done` of state `A` goes to `B`",
        "    states/pick.py:12:5: note: class `Pick` is defined here",
        "    a b.toml:2:1: note: and listed here",
    ]


def test_related_locations_in_json():
    document = json.loads(render("json", [FileResult("s.toml", [finding(RELATED)])]))
    assert document["files"][0]["diagnostics"][0]["related"] == [
        {"path": "states/pick.py", "line": 12, "column": 5, "message": "class `Pick` is defined here"},
        {"path": "a b.toml", "line": 2, "column": 1, "message": "and listed here"},
    ]


def test_related_locations_in_sarif():
    validator = sarif_schema_validator()
    document = json.loads(render("sarif", [FileResult("s.toml", [finding(RELATED)])]))
    validator.validate(document)
    related = document["runs"][0]["results"][0]["relatedLocations"]
    assert related == [
        {
            "id": 0,
            "physicalLocation": {"artifactLocation": {"uri": "states/pick.py"}, "region": {"startLine": 12, "startColumn": 5}},
            "message": {"text": "class `Pick` is defined here"},
        },
        {
            "id": 1,
            "physicalLocation": {"artifactLocation": {"uri": "a%20b.toml"}, "region": {"startLine": 2, "startColumn": 1}},
            "message": {"text": "and listed here"},
        },
    ]


def test_related_locations_in_github():
    line = render("github", [FileResult("s.toml", [finding(RELATED)])]).strip()
    assert line.endswith("goes to `B`%0Anote: states/pick.py:12:5: class `Pick` is defined here%0Anote: a b.toml:2:1: and listed here")


def test_no_related_means_no_related_locations():
    document = json.loads(render("sarif", [FileResult("s.toml", [finding()])]))
    assert "relatedLocations" not in document["runs"][0]["results"][0]
    assert len(render("text", [FileResult("s.toml", [finding()])]).splitlines()) == 1


# Hypothesis: any file name, any format ---------------------------------------------------------

name_bytes = st.lists(
    st.binary(min_size=1, max_size=12).map(lambda b: b.replace(b"/", b"_").replace(b"\x00", b"_")), min_size=1, max_size=3
).map(b"/".join)
messages = st.text(max_size=40)
related_entries = st.lists(st.tuples(name_bytes.map(os.fsdecode), st.integers(0, 99), st.integers(0, 99), messages), max_size=2)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(names=st.lists(name_bytes, min_size=1, max_size=3), message=messages, related=related_entries)
def test_any_file_name_gives_valid_output_in_every_format(names, message, related):
    paths = [os.fsdecode(n) for n in names]
    diagnostic = finding(tuple(related))._replace(message=message or "m")
    results = [FileResult(p, [diagnostic]) for p in paths]
    skipped = [p + ".skipped" for p in paths]
    for fmt in ("text", "json", "sarif", "github"):
        out = render(fmt, results, skipped)
        out.encode("utf-8")  # strict: every format writes valid UTF-8
        if fmt in ("json", "sarif"):
            document = json.loads(out)
            if fmt == "sarif":
                for uri in uris(document):
                    assert set(uri) <= URI_CHARACTERS, uri
        if fmt == "github":
            assert out.count("\n") == len(results)  # one annotation a finding: no raw line breaks
        if fmt == "text":
            assert out.count("\n") == len(results) * (1 + len(related))
    # Every URI decodes back to the file name's own bytes.
    document = json.loads(render("sarif", results))
    expected = [_without_dot_slash(n) for n in names] + [_without_dot_slash(os.fsencode(r[0])) for r in related] * len(names)
    assert sorted(unquote_to_bytes(u) for u in uris(document)) == sorted(expected)


def _without_dot_slash(name: bytes) -> bytes:
    while name.startswith(b"./"):
        name = name[2:]
    return name


@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(selection=st.lists(st.sampled_from(["SM0", "SM00", "SM001", "SM002", "SM004", "SM1", "SM10", "SM101", "SM106", "SM11", "ALL"]), max_size=3),
       ignore=st.lists(st.sampled_from(["SM0", "SM004", "SM1", "SM101", "SM106", "ALL"]), max_size=3),
       fmt=st.sampled_from(["text", "json", "sarif", "github"]))
def test_any_selection_never_hides_a_gate(tmp_path_factory, selection, ignore, fmt):
    from io import StringIO

    from smdl.lint import Options, execute

    folder = tmp_path_factory.mktemp("sel")
    gate = folder / "gate.toml"
    gate.write_text((EXAMPLES / "pick_and_place.toml").read_text().replace("initial_state = true", 'initial_state = "yes"', 1))
    graph = folder / "graph.toml"
    graph.write_bytes(UNDEFINED)
    out, err = StringIO(), StringIO()
    code = execute(Options(paths=[str(gate), str(graph)], format=fmt, select=selection, ignore=ignore), stdout=out, stderr=err)
    assert code == 1  # the gate file always fails
    assert "SM004" in out.getvalue()
    if fmt in ("json", "sarif"):
        json.loads(out.getvalue())


@needs_bytes_names
@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(name=st.binary(min_size=1, max_size=20).filter(lambda b: b"/" not in b and b"\x00" not in b),
       fmt=st.sampled_from(["text", "json", "sarif", "github"]))
def test_real_files_with_any_name_in_a_directory(tmp_path_factory, name, fmt):
    from io import StringIO

    from smdl.lint import Options, execute

    folder = tmp_path_factory.mktemp("names")
    with open(os.path.join(os.fsencode(folder), name + b".toml"), "wb") as handle:
        handle.write(UNDEFINED)
    out, err = StringIO(), StringIO()
    assert execute(Options(paths=[str(folder)], format=fmt), stdout=out, stderr=err) == 1
    out.getvalue().encode("utf-8")
    err.getvalue().encode("utf-8")
    if fmt in ("json", "sarif"):
        document = json.loads(out.getvalue())
        assert "SM101" in out.getvalue() and document


# A path outside the working directory written relative (`../x.toml`) -------------------------


@pytest.mark.parametrize("name", ["../x.toml", "../../up/x.toml", "sub/../../x.toml", "..", "./../x.toml"])
def test_a_relative_path_out_of_the_working_directory_is_a_file_uri(tmp_path, monkeypatch, name):
    from smdl.report.sarif import artifact_uri

    inside = tmp_path / "a" / "b" / "repo"
    inside.mkdir(parents=True)
    monkeypatch.chdir(inside)
    uri = artifact_uri(name)
    assert uri.startswith("file:///")
    assert unquote_to_bytes(uri[len("file://"):]) == os.fsencode(os.path.normpath(inside / name))


@pytest.mark.parametrize(("name", "uri"), [("sub/../x.toml", "x.toml"), ("a/b/../c.toml", "a/c.toml"), ("..x.toml", "..x.toml"), ("x..toml", "x..toml")])
def test_a_relative_path_that_stays_inside_stays_relative(name, uri):
    from smdl.report.sarif import artifact_uri

    assert artifact_uri(name) == uri


def test_sarif_of_a_spec_beside_the_repository_validates_with_a_file_uri(tmp_path):
    validator = sarif_schema_validator()
    repo = tmp_path / "repo"
    repo.mkdir()
    (tmp_path / "x.toml").write_bytes(UNDEFINED)
    (repo / "in.toml").write_bytes(UNDEFINED)
    result = subprocess.run(
        [sys.executable, "-m", "smdl", "validate", "--format", "sarif", "../x.toml", "in.toml"],
        capture_output=True, cwd=repo, timeout=120, text=True,
    )
    assert result.returncode == 1, result.stderr
    document = json.loads(result.stdout)
    validator.validate(document)
    assert set(uris(document)) == {(tmp_path / "x.toml").as_uri(), "in.toml"}
