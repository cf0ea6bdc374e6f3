"""`smdl lsp` against a real LSP client (pytest-lsp) over stdio, the server a real `smdl lsp` process.

Diagnostics are the findings `smdl validate` prints for the same buffers, on the URI of the
file they land in; silent on TOML that is not a spec; columns in the client's units (UTF-16 by
default, UTF-8 or UTF-32 when the client offers it); document symbols, completion in a
half-typed inline table, hover on a finding, go-to-definition. Every wait is for a
notification about a given document version, never for a time.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import EXAMPLES, examples

pytest.importorskip("pygls")
pytest_lsp = pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from pygls.uris import from_fs_path  # noqa: E402
from pytest_lsp import ClientServerConfig, client_capabilities  # noqa: E402

CONFIG = ClientServerConfig(server_command=[sys.executable, "-m", "smdl", "lsp"])
WAIT = 120  # seconds: only a hung server takes this long, the answer comes as soon as it is ready
POSTER = EXAMPLES / "pick_and_place.toml"


@contextlib.asynccontextmanager
async def session(capabilities=None):
    client = await CONFIG.start()
    ended = False
    try:
        await client.initialize_session(types.InitializeParams(capabilities=capabilities or client_capabilities("neovim")))
        yield client
        await client.shutdown_session()
        ended = True
    finally:
        if not ended:
            kill(client)
        await client.stop()


def kill(client) -> None:
    """End the server of a session that failed before its shutdown: `stop()` waits for the
    process to exit, which a server never told to exit does not."""
    process = getattr(client, "_server", None)
    if process is not None and process.returncode is None:
        process.kill()


def uri_of(path) -> str:
    return from_fs_path(str(Path(path).resolve()))


async def published(client, uri: str, version: int | None = None):
    """The diagnostics of ``uri`` once the server has published them for ``version``."""

    async def wait():
        while True:
            seen = client.diagnostics.get(uri)
            if seen is not None and (version is None or client.versions.get(uri) == version):
                return list(seen)
            await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)

    return await asyncio.wait_for(wait(), WAIT)


def record_versions(client):
    """Keep the version of each publish beside pytest-lsp's `client.diagnostics`."""
    client.versions = {}
    original = client.protocol.fm.features[types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS]

    def keep(params):
        client.versions[params.uri] = params.version
        return original(params)

    client.protocol.fm.features[types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS] = keep


def open_doc(client, path, text, version=1, language="toml"):
    uri = uri_of(path)
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        text_document=types.TextDocumentItem(uri=uri, language_id=language, version=version, text=text)))
    return uri


def replace_all(client, uri, text, version):
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
        content_changes=[types.TextDocumentContentChangeWholeDocument(text=text)]))


def validate_json(path) -> dict:
    done = subprocess.run([sys.executable, "-m", "smdl", "validate", "--format", "json", str(path)],
                          capture_output=True, text=True, timeout=120)
    return {str(Path(f["path"]).resolve()): f["diagnostics"] for f in json.loads(done.stdout)["files"]}


def as_lsp(d: dict) -> tuple:
    """A `--format json` finding as the LSP one of an ASCII file must be (0-based)."""
    return (d["code"], d["message"], d["line"] - 1, d["column"] - 1, d["end_line"] - 1, d["end_column"] - 1)


def seen(d: types.Diagnostic) -> tuple:
    r = d.range
    return (d.code, d.message, r.start.line, r.start.character, r.end.line, r.end.character)


TYPO = POSTER.read_text(encoding="utf-8").replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1)


@pytest.mark.asyncio
async def test_a_typo_is_one_finding_at_its_range_and_the_fix_clears_it(tmp_path):
    async with session() as client:
        record_versions(client)
        spec = tmp_path / "pick_and_place.toml"
        spec.write_text(TYPO, encoding="utf-8")
        uri = open_doc(client, spec, TYPO)
        found = await published(client, uri, 1)
        assert [seen(d) for d in found] == [as_lsp(d) for d in validate_json(spec)[str(spec.resolve())]]
        assert [d.code for d in found] == ["SM101"]
        line = TYPO.split("\n")[found[0].range.start.line]
        assert line[found[0].range.start.character:found[0].range.end.character] == '"PIKC"'
        assert found[0].source == "smdl" and found[0].severity == types.DiagnosticSeverity.Error
        replace_all(client, uri, POSTER.read_text(encoding="utf-8"), 2)
        assert await published(client, uri, 2) == []


@pytest.mark.asyncio
@pytest.mark.slow  # every invalid example through the server; a smoke test of diagnostics stays in the default run
async def test_diagnostics_equal_smdl_validate_on_every_invalid_example():
    examples = sorted(p for p in (EXAMPLES / "invalid").iterdir() if p.suffix in (".toml", ".yaml"))
    examples = [p for p in examples if p.read_bytes().isascii()]
    assert len(examples) > 30
    async with session() as client:
        record_versions(client)
        for version, path in enumerate(examples, 1):
            expected = validate_json(path)
            uri = open_doc(client, path, path.read_text(encoding="utf-8"), version,
                           "yaml" if path.suffix == ".yaml" else "toml")
            got = await published(client, uri, version)
            assert sorted(map(seen, got)) == sorted(map(as_lsp, expected[str(path.resolve())])), path.name
            for d in got:
                assert d.source == "smdl" and d.code.startswith("SM")


@pytest.mark.asyncio
async def test_a_finding_in_a_referenced_file_is_published_on_that_file(tmp_path):
    (tmp_path / "lib.toml").write_text(
        'sm_id = "lib"\nstates = ["GRASP"]\noutcomes = ["PICKED"]\n\n[state_descriptions.GRASP]\n'
        'state_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\n'
        'transitions = { succeeded = "PICKDE" }\n', encoding="utf-8")
    main = tmp_path / "main.toml"
    text = ('sm_id = "main"\nstates = ["PICK"]\noutcomes = ["DONE"]\n\n[state_descriptions.PICK]\n'
            'machine = "lib.toml"\ninitial_state = true\ntransitions = { PICKED = "DONE" }\n')
    main.write_text(text, encoding="utf-8")
    expected = validate_json(main)
    async with session() as client:
        record_versions(client)
        uri = open_doc(client, main, text)
        await published(client, uri, 1)
        lib = uri_of(tmp_path / "lib.toml")
        got = await published(client, lib)
        assert [seen(d) for d in got] == [as_lsp(d) for d in expected[str((tmp_path / "lib.toml").resolve())]]
        assert "SM101" in [d.code for d in got]
        client.text_document_did_close(types.DidCloseTextDocumentParams(
            text_document=types.TextDocumentIdentifier(uri=uri)))
        while client.diagnostics.get(lib):
            await asyncio.wait_for(client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS), WAIT)


@pytest.mark.asyncio
async def test_toml_that_is_not_a_spec_is_silent(tmp_path):
    async with session() as client:
        record_versions(client)
        text = '[project]\nname = "x"\nstates = 3\n[tool.ruff]\nline-length = "no"\n'
        text = text.replace("states = 3\n", "")  # a pyproject.toml: no spec key at all
        uri = open_doc(client, tmp_path / "pyproject.toml", text)
        assert await published(client, uri, 1) == []
        replace_all(client, uri, text + "[broken\n", 2)
        assert await published(client, uri, 2) == []


EMOJI = (
    'sm_id = "emoji"\nstates = ["A"]\noutcomes = ["DONE"]\n\n[state_descriptions.A]\n'
    'state_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\n'
    'transitions = { "ok\U0001F600" = "DOEN" }\n'
)


@pytest.mark.parametrize("offered, chosen, extra", [(None, "utf-16", 1), pytest.param(["utf-32"], "utf-32", 0, marks=pytest.mark.slow),
                                                    pytest.param(["utf-8", "utf-16"], "utf-8", 3, marks=pytest.mark.slow)])
@pytest.mark.asyncio
async def test_columns_are_in_the_negotiated_units_after_an_emoji(tmp_path, offered, chosen, extra):
    capabilities = client_capabilities("neovim")
    capabilities.general = types.GeneralClientCapabilities(position_encodings=offered) if offered else None
    client = await CONFIG.start()
    try:
        result = await client.initialize_session(types.InitializeParams(capabilities=capabilities))
        record_versions(client)
        assert str(getattr(result.capabilities.position_encoding, "value", result.capabilities.position_encoding)) == chosen
        spec = tmp_path / "emoji.toml"
        spec.write_text(EMOJI, encoding="utf-8")
        expected = validate_json(spec)[str(spec.resolve())]
        assert [d["code"] for d in expected] == ["SM101"]
        uri = open_doc(client, spec, EMOJI)
        (found,) = await published(client, uri, 1)
        column = expected[0]["column"] - 1  # code points, 0-based
        assert (found.range.start.character, found.range.end.character) == (column + extra, column + extra + len('"DOEN"'))
        # and inwards: a hover at the client's column of the finding explains SM101
        hover = await client.text_document_hover_async(types.HoverParams(
            text_document=types.TextDocumentIdentifier(uri=uri), position=found.range.start))
        assert hover is not None and "SM101" in hover.contents.value
        before = types.Position(line=found.range.start.line, character=found.range.start.character - 1 - extra)
        hover = await client.text_document_hover_async(types.HoverParams(
            text_document=types.TextDocumentIdentifier(uri=uri), position=before))
        assert hover is None  # the `=` before it, counted in code points, is outside the finding
        await client.shutdown_session()
    finally:
        await client.stop()


@pytest.mark.asyncio
async def test_document_symbols_name_states_with_their_kind_machines_and_parameters():
    path = EXAMPLES / "composition" / "nested_concurrence.toml"
    async with session() as client:
        record_versions(client)
        uri = open_doc(client, path, path.read_text(encoding="utf-8"))
        await published(client, uri, 1)
        got = await client.text_document_document_symbol_async(types.DocumentSymbolParams(
            text_document=types.TextDocumentIdentifier(uri=uri)))
        names = {s.name: s for s in got}
        assert list(names) == ["APPROACH_AND_WATCH", "PICK", "BACK_OFF"]
        assert names["APPROACH_AND_WATCH"].kind == types.SymbolKind.Struct  # a concurrence
        assert names["PICK"].kind == types.SymbolKind.Module and names["PICK"].detail == "machine pick.toml"
        assert names["BACK_OFF"].kind == types.SymbolKind.Class
        assert names["BACK_OFF"].detail == "mdr_navigation_behaviours.back_off.BackOff"
        lines = path.read_text(encoding="utf-8").split("\n")
        assert lines[names["BACK_OFF"].range.start.line].strip() == "[state_descriptions.BACK_OFF]"


@pytest.mark.asyncio
async def test_completion_in_a_half_typed_inline_table_offers_states_and_outcomes(tmp_path):
    text = POSTER.read_text(encoding="utf-8")
    async with session() as client:
        record_versions(client)
        spec = tmp_path / "pick_and_place.toml"
        spec.write_text(text, encoding="utf-8")
        uri = open_doc(client, spec, text)
        await published(client, uri, 1)
        half = text.replace('[state_descriptions.PLACE.transitions]\n        succeeded = "DONE"',
                            'transitions = { succeeded = "PL', 1)
        replace_all(client, uri, half, 2)
        found = await published(client, uri, 2)
        assert [d.code for d in found] == ["SM002"]  # it does not parse
        line = next(i for i, row in enumerate(half.split("\n")) if row.endswith('{ succeeded = "PL'))
        answer = await client.text_document_completion_async(types.CompletionParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            position=types.Position(line=line, character=len(half.split("\n")[line]))))
        labels = [item.label for item in answer.items]
        assert labels[0] == "PLACE"
        assert set(labels) == {"GO_TO_TABLE", "SCAN_TABLE", "PICK", "PLACE", "DONE", "FAILED"}
        place = answer.items[0]
        assert place.text_edit.new_text == "PLACE"
        assert place.text_edit.range.start.character == len(half.split("\n")[line]) - 2


@pytest.mark.asyncio
async def test_definition_of_a_target_and_a_states_entry_is_the_state_table():
    text = POSTER.read_text(encoding="utf-8")
    lines = text.split("\n")
    async with session() as client:
        record_versions(client)
        uri = open_doc(client, POSTER, text)
        await published(client, uri, 1)
        header = next(i for i, row in enumerate(lines) if row.strip() == "[state_descriptions.PICK]")
        target = next(i for i, row in enumerate(lines) if row.strip() == 'succeeded = "PICK"')
        for line, character in ((target, lines[target].index("PICK") + 2), (1, lines[1].index('"PICK"') + 1)):
            got = await client.text_document_definition_async(types.DefinitionParams(
                text_document=types.TextDocumentIdentifier(uri=uri), position=types.Position(line=line, character=character)))
            assert got.uri == uri and got.range.start.line == header, (line, character)


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

POSITION = st.builds(types.Position, line=st.integers(0, 60), character=st.integers(0, 60))
CHANGE = st.tuples(POSITION, POSITION, st.text(alphabet='abPLACE_ "=[]{}.,#\n\\\u00e9\U0001F600', max_size=10))


async def edit_and_ask(path, changes, asks):
    text = path.read_text(encoding="utf-8")
    async with session() as client:
        record_versions(client)
        uri = open_doc(client, path, text)
        doc = types.TextDocumentIdentifier(uri=uri)
        for version, (start, end, insert) in enumerate(changes, 2):
            start, end = sorted((start, end), key=lambda p: (p.line, p.character))
            client.text_document_did_change(types.DidChangeTextDocumentParams(
                text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
                content_changes=[types.TextDocumentContentChangePartial(range=types.Range(start=start, end=end), text=insert)]))
        for position in asks:
            await client.text_document_completion_async(types.CompletionParams(text_document=doc, position=position))
            await client.text_document_hover_async(types.HoverParams(text_document=doc, position=position))
            await client.text_document_definition_async(types.DefinitionParams(text_document=doc, position=position))
        await client.text_document_document_symbol_async(types.DocumentSymbolParams(text_document=doc))
        await published(client, uri, len(changes) + 1)  # the last version was validated
        assert client.error is None
        assert [m.message for m in client.log_messages if m.type == types.MessageType.Error] == []


@settings(max_examples=examples(4), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(CHANGE, min_size=1, max_size=12), st.lists(POSITION, min_size=1, max_size=4))
def test_random_edits_never_stop_the_server_answering(tmp_path, changes, asks):
    spec = tmp_path / "pick_and_place.toml"
    spec.write_text(POSTER.read_text(encoding="utf-8"), encoding="utf-8")
    asyncio.run(edit_and_ask(spec, changes, asks))
