"""Definition, references, hover and rename against the real `smdl lsp` process (pytest-lsp).

The spec is the three files of tests/test_lsp_navigate.py (a child extending a parent whose
state uses a third file's machine). Only the child is open: the server finds the others.
A rename's WorkspaceEdit, applied in the client's units, gives a spec that validates and
whose diagram is the same graph; a taken or illegal name is a ResponseError with a message.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")
pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from pygls.exceptions import JsonRpcException  # noqa: E402
from pygls.uris import from_fs_path, to_fs_path  # noqa: E402
from pytest_lsp import ClientServerConfig, client_capabilities  # noqa: E402
from test_lsp_navigate import BASE, CLASSES, FILES, MAIN, cursor, findings, graph, write  # noqa: E402

from smdl.lsp.positions import from_client, to_client  # noqa: E402

WAIT = 60  # seconds: only a hung server takes this long
CONFIG = ClientServerConfig(server_command=[sys.executable, "-m", "smdl", "lsp"])


@contextlib.asynccontextmanager
async def session():
    capabilities = client_capabilities("neovim")
    capabilities.general = None  # no positionEncodings offered: UTF-16, the protocol's default
    client = await CONFIG.start()
    try:
        await client.initialize_session(types.InitializeParams(capabilities=capabilities))
        yield client
    finally:  # shut down even when the test failed, or stopping waits for a server still serving
        with contextlib.suppress(Exception):
            await asyncio.wait_for(client.shutdown_session(), WAIT)
        await client.stop()


def uri_of(path) -> str:
    return from_fs_path(str(Path(path).resolve()))


def open_doc(client, path, text) -> str:
    uri = uri_of(path)
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        text_document=types.TextDocumentItem(uri=uri, language_id="toml", version=1, text=text)))
    return uri


def at(text: str, needle: str, nth: int = 0, inside: int = 1) -> types.Position:
    """The LSP position (UTF-16) of ``inside`` characters into the ``nth`` ``needle``."""
    line, column = cursor(text, needle, nth, inside)
    return types.Position(line=line, character=to_client(text.split("\n")[line], column))


def covered(text: str, where: types.Range) -> str:
    lines = text.split("\n")
    assert where.start.line == where.end.line
    row = lines[where.start.line]
    return row[from_client(row, where.start.character):from_client(row, where.end.character)]


def apply(text: str, edits) -> str:
    """``edits`` (LSP TextEdits, UTF-16 columns) applied to ``text``."""
    lines = text.split("\n")
    starts = [0]
    for row in lines:
        starts.append(starts[-1] + len(row) + 1)

    def offset(position):
        return starts[position.line] + from_client(lines[position.line], position.character)

    for edit in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character), reverse=True):
        text = text[:offset(edit.range.start)] + edit.new_text + text[offset(edit.range.end):]
    return text


def apply_edit(edit: types.WorkspaceEdit) -> None:
    for uri, edits in edit.changes.items():
        path = Path(to_fs_path(uri))
        path.write_text(apply(path.read_text(encoding="utf-8"), edits), encoding="utf-8")


def text_of(uri: str) -> str:
    return Path(to_fs_path(uri)).read_text(encoding="utf-8")


@pytest.mark.asyncio
async def test_rename_a_state_across_three_files_validates_and_draws_the_same_graph(tmp_path):
    paths = write(tmp_path)
    before = graph(paths["main.toml"])
    async with session() as client:
        uri = open_doc(client, paths["main.toml"], MAIN)
        doc = types.TextDocumentIdentifier(uri=uri)
        position = at(MAIN, '"PICK_UP"')
        prepared = await client.text_document_prepare_rename_async(types.PrepareRenameParams(text_document=doc, position=position))
        assert prepared.placeholder == "PICK_UP" and covered(MAIN, prepared.range) == "PICK_UP"
        edit = await client.text_document_rename_async(types.RenameParams(text_document=doc, position=position, new_name="LIFT"))
        assert sorted(edit.changes) == sorted([uri_of(paths["base.toml"]), uri])
        assert [covered(text_of(u), e.range) for u in sorted(edit.changes) for e in edit.changes[u]] == ["PICK_UP"] * 6
    apply_edit(edit)
    assert findings(paths["main.toml"]) == []
    assert graph(paths["main.toml"]) == before.replace("PICK_UP", "LIFT")
    assert "PICK_UP" not in text_of(uri_of(paths["base.toml"])) + text_of(uri_of(paths["main.toml"]))


REFUSED = [
    ("APPROACH", "`APPROACH` is already a state of this machine"),
    ("DONE", "`DONE` is already an outcome of this machine"),
    ("", "`` is not a legal state name"),
    ("A/B", "`A/B` is not a legal state name in a composed spec"),
]


@pytest.mark.asyncio
async def test_a_taken_or_illegal_name_is_refused_with_a_message(tmp_path):
    paths = write(tmp_path)
    async with session() as client:
        uri = open_doc(client, paths["main.toml"], MAIN)
        for new, message in REFUSED:
            with pytest.raises(JsonRpcException) as refused:
                await client.text_document_rename_async(types.RenameParams(
                    text_document=types.TextDocumentIdentifier(uri=uri), position=at(MAIN, '"PICK_UP"'), new_name=new))
            assert refused.value.message.startswith(message), new
            assert refused.value.code == types.LSPErrorCodes.RequestFailed
        # the server still answers after refusing
        prepared = await client.text_document_prepare_rename_async(types.PrepareRenameParams(
            text_document=types.TextDocumentIdentifier(uri=uri), position=at(MAIN, '"PICK_UP"')))
        assert prepared.placeholder == "PICK_UP"
    assert {name: Path(p).read_text(encoding="utf-8") for name, p in paths.items()} == FILES


@pytest.mark.asyncio
async def test_references_across_files_and_definition_into_another_file(tmp_path):
    paths = write(tmp_path)
    async with session() as client:
        uri = open_doc(client, paths["main.toml"], MAIN)
        doc = types.TextDocumentIdentifier(uri=uri)
        found = await client.text_document_references_async(types.ReferenceParams(
            text_document=doc, position=at(MAIN, '"PICK_UP"'), context=types.ReferenceContext(include_declaration=True)))
        places = sorted((Path(to_fs_path(r.uri)).name, r.range.start.line, covered(text_of(r.uri), r.range)) for r in found)
        assert places == [("base.toml", 1, '"PICK_UP"'), ("base.toml", 8, '"PICK_UP"'), ("base.toml", 10, "PICK_UP"),
                          ("base.toml", 21, '"PICK_UP"'), ("main.toml", 4, "PICK_UP"), ("main.toml", 10, '"PICK_UP"')]
        went = await client.text_document_definition_async(types.DefinitionParams(text_document=doc, position=at(MAIN, '"PICK_UP"')))
        assert went.uri == uri_of(paths["base.toml"])
        assert covered(BASE, went.range) == "[state_descriptions.PICK_UP]"
        went = await client.text_document_definition_async(types.DefinitionParams(text_document=doc, position=at(MAIN, "GOT_IT")))
        assert went.uri == uri_of(paths["pick.toml"]) and covered(FILES["pick.toml"], went.range) == '"GOT_IT"'


@pytest.mark.asyncio
async def test_hover_on_a_state_and_on_a_class(tmp_path, monkeypatch):
    paths = write(tmp_path)
    (tmp_path / "pyproject.toml").write_text('[tool.smdl]\nsource = ["src"]\n', encoding="utf-8")
    (tmp_path / "src" / "arm").mkdir(parents=True)
    (tmp_path / "src" / "arm" / "__init__.py").write_text("", encoding="utf-8")
    (tmp_path / "src" / "arm" / "grasp.py").write_text(CLASSES, encoding="utf-8")
    pick = FILES["pick.toml"]
    async with session() as client:
        uri = open_doc(client, paths["pick.toml"], pick)
        doc = types.TextDocumentIdentifier(uri=uri)
        hover = await client.text_document_hover_async(types.HoverParams(text_document=doc, position=at(pick, "GRASP]")))
        assert hover.contents.value.startswith("**GRASP**: `arm.grasp.Grasp`")
        assert "- `succeeded` → `GOT_IT`" in hover.contents.value
        hover = await client.text_document_hover_async(types.HoverParams(text_document=doc, position=at(pick, '"Grasp"')))
        assert "class Grasp(smach.State)" in hover.contents.value and "outcomes: `failed`, `succeeded`" in hover.contents.value
        went = await client.text_document_definition_async(types.DefinitionParams(text_document=doc, position=at(pick, '"Grasp"')))
        assert Path(to_fs_path(went.uri)) == (tmp_path / "src" / "arm" / "grasp.py").resolve()
        assert went.range.start.line == 3


EMOJI_MAIN = MAIN.replace('transitions = { succeeded = "STOW", failed = "PICK_UP" }',
                          'transitions = { "\U0001F600\U0001F600ok" = "STOW", failed = "PICK_UP" }')


@pytest.mark.asyncio
async def test_rename_ranges_are_in_utf16_units_after_an_emoji(tmp_path):
    paths = write(tmp_path, dict(FILES, **{"main.toml": EMOJI_MAIN}))
    assert findings(paths["main.toml"]) == []
    async with session() as client:
        uri = open_doc(client, paths["main.toml"], EMOJI_MAIN)
        doc = types.TextDocumentIdentifier(uri=uri)
        line = EMOJI_MAIN.split("\n")[10]
        position = at(EMOJI_MAIN, '"PICK_UP"')
        assert position.character == line.index('"PICK_UP"') + 1 + 2  # two emoji, one extra UTF-16 unit each
        prepared = await client.text_document_prepare_rename_async(types.PrepareRenameParams(text_document=doc, position=position))
        assert (prepared.range.start.character, prepared.range.end.character) == (position.character, position.character + 7)
        edit = await client.text_document_rename_async(types.RenameParams(text_document=doc, position=position, new_name="LIFT"))
    apply_edit(edit)
    renamed = text_of(uri)
    assert renamed == EMOJI_MAIN.replace("PICK_UP", "LIFT")
    assert findings(paths["main.toml"]) == []
