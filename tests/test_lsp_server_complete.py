"""Completion of every kind, and re-validation of the specs using a changed file, through a real `smdl lsp` (pytest-lsp).

One session opens a project (examples/source with `[tool.smdl] source`, and the composed
examples), lets each file parse once, then breaks it at the cursor and asks: the answer comes
from the last good parse, in the client's units, replacing just what is typed. A file that a
spec references, changed on disk (`workspace/didChangeWatchedFiles`) or in its open buffer,
gets the spec validated again. Every wait is for a notification, never for a time.
"""

from __future__ import annotations

import asyncio
import shutil

import pytest
from conftest import EXAMPLES

pytest.importorskip("pygls")
pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from test_lsp_server import WAIT, open_doc, replace_all, session, uri_of, validate_json  # noqa: E402

CURSOR = "\u2038"

# (file, old, new with the cursor, the labels first offered, the text of the first item)
CASES = [
    ("project/fetch.toml", '[state_descriptions.PLACE.transitions]\nsucceeded = "DONE"',
     f'transitions = {{ succeeded = "D{CURSOR}', ["DONE"], "DONE"),
    ("project/fetch.toml", 'succeeded = "GO_TO_SHELF"\nfailed = "PICK"\nfailed_after_retrying = "FAILED"',
     f'failed = "PICK"\n{CURSOR}', ["failed_after_retrying", "succeeded"], "failed_after_retrying"),
    ("project/fetch.toml", '[state_descriptions.GO_TO_TABLE.transitions]\narrived = "PICK"\nfailed = "FAILED"',
     f'transitions = {{ arrived = "PICK", {CURSOR}', ["failed"], "failed"),
    ("project/fetch.toml", 'states = ["GO_TO_TABLE", "PICK", "GO_TO_SHELF", "PLACE"]',
     f'states = ["GO_TO_TABLE", "PICK", {CURSOR}', ["GO_TO_SHELF", "PLACE"], '"GO_TO_SHELF"'),
    ("project/fetch.toml", '[state_descriptions.GO_TO_TABLE.arguments]\ndestination = "table"',
     f'[state_descriptions.GO_TO_TABLE.arguments]\n{CURSOR}\ndestination = "tab', ["timeout_s"], "timeout_s"),
    ("project/fetch.toml", 'state_class_name = "Pick"', f'state_class_name = "Pl{CURSOR}', ["Place", "Pick"], "Place"),
    ("pick_and_place.toml", 'machine = "pick.toml"', f'machine = "pick_b{CURSOR}',
     ["pick_bottle.toml", "pick_bottle_lucy.toml"], "pick_bottle.toml"),
    ("pick.toml", 'arguments = { target = { param = "surface" } }', f'arguments = {{ target = {{ param = "s{CURSOR}',
     ["surface", "number_of_retries"], "surface"),
    ("pick_and_place.toml", 'arguments = { surface = "table", number_of_retries = 5 }',
     f'arguments = {{ surface = "table", {CURSOR}', ["number_of_retries"], "number_of_retries"),
]


def watch(client):
    """Keep the last diagnostics published on each URI in `client.seen`, and set `client.changed`
    once they are kept (pytest-lsp's own `diagnostics` may be updated after the notification's
    future resolves, so a loop on `wait_for_notification` can miss the last one)."""
    client.seen = {}
    client.versions_seen = {}  # (uri, version) -> codes, of each publication that names a version
    client.changed = asyncio.Event()
    original = client.protocol.fm.features[types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS]

    async def keep(params):
        result = original(params)
        if asyncio.iscoroutine(result):
            await result
        client.seen[params.uri] = [d.code for d in params.diagnostics]
        if params.version is not None:
            client.versions_seen[(params.uri, params.version)] = client.seen[params.uri]
        client.changed.set()

    client.protocol.fm.features[types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS] = keep


async def codes_of(client, uri, want):
    """Wait (for publications, no time) until the codes published last on ``uri`` are ``want``."""
    while client.seen.get(uri) is None or sorted(client.seen[uri]) != want:
        client.changed.clear()
        await asyncio.wait_for(client.changed.wait(), WAIT)


async def version_of(client, uri, version):
    """The codes published on ``uri`` for its ``version``, once they are (other files' validations
    publish on it too, with no version: those do not count)."""
    while (uri, version) not in client.versions_seen:
        client.changed.clear()
        await asyncio.wait_for(client.changed.wait(), WAIT)
    return client.versions_seen[(uri, version)]


@pytest.fixture
def folder(tmp_path):
    """The composed examples, and beside them `project/`: fetch.toml under `[tool.smdl] source`."""
    project = tmp_path / "project"
    project.mkdir()
    shutil.copy(EXAMPLES / "source" / "fetch.toml", project / "fetch.toml")
    shutil.copytree(EXAMPLES / "source" / "fetch_states", project / "fetch_states")
    (project / "pyproject.toml").write_text('[tool.smdl]\nsource = ["."]\n', encoding="utf-8")
    for path in (EXAMPLES / "composition").glob("*.toml"):
        shutil.copy(path, tmp_path / path.name)
    return tmp_path


@pytest.mark.asyncio
async def test_every_kind_of_completion_answers_from_the_last_good_parse(folder):
    async with session() as client:
        watch(client)
        opened: dict = {}
        for name, old, new, first, text in CASES:
            path = folder / name
            original = path.read_text(encoding="utf-8")
            if name not in opened:
                opened[name] = [open_doc(client, path, original), 1]
                assert await version_of(client, opened[name][0], 1) == []
            uri, version = opened[name]
            version += 1
            opened[name][1] = version
            assert old in original
            edited = original.replace(old, new, 1)
            index = edited.index(CURSOR)
            edited = edited.replace(CURSOR, "", 1)
            line = edited.count("\n", 0, index)
            character = index - (edited.rfind("\n", 0, index) + 1)  # ASCII: code points are UTF-16 units
            replace_all(client, uri, edited, version)
            await version_of(client, uri, version)
            answer = await client.text_document_completion_async(types.CompletionParams(
                text_document=types.TextDocumentIdentifier(uri=uri),
                position=types.Position(line=line, character=character)))
            assert answer is not None, new
            got = [item.label for item in answer.items]
            assert got[:len(first)] == first, (new, got)
            item = answer.items[0]
            assert item.text_edit.new_text == text, new
            assert item.text_edit.range.end == types.Position(line=line, character=character)
            typed = edited.split("\n")[line][item.text_edit.range.start.character:character]
            assert text.strip('"').startswith(typed.strip('"')), (new, typed)
            replace_all(client, uri, original, version + 1)  # back to the good text for the next case
            opened[name][1] = version + 1
            assert await version_of(client, uri, version + 1) == []
        assert [m.message for m in client.log_messages if m.type == types.MessageType.Error] == []


# --- a referenced file changed: the specs that use it are validated again -------------------

LIB = ('sm_id = "lib"\nstates = ["GRASP"]\noutcomes = ["PICKED"]\n\n[state_descriptions.GRASP]\n'
       'state_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\n'
       'transitions = { succeeded = "PICKED" }\n')
MAIN = ('sm_id = "main"\nstates = ["PICK"]\noutcomes = ["DONE"]\n\n[state_descriptions.PICK]\n'
        'machine = "{ref}"\ninitial_state = true\ntransitions = {{ PICKED = "DONE" }}\n')
MIDDLE = 'extends = "lib.toml"\nsm_id = "middle"\n'


@pytest.mark.parametrize("ref", ["lib.toml", "middle.toml"])  # directly, and through an `extends` chain
@pytest.mark.asyncio
async def test_a_referenced_file_changed_on_disk_or_in_its_buffer_revalidates_the_specs_using_it(tmp_path, ref):
    (tmp_path / "lib.toml").write_text(LIB, encoding="utf-8")
    (tmp_path / "middle.toml").write_text(MIDDLE, encoding="utf-8")
    main = tmp_path / "main.toml"
    main.write_text(MAIN.format(ref=ref), encoding="utf-8")
    renamed = LIB.replace("PICKED", "GOT")
    async with session() as client:
        watch(client)
        uri = open_doc(client, main, main.read_text(encoding="utf-8"))
        await codes_of(client, uri, [])
        # on disk: the client says the file changed
        (tmp_path / "lib.toml").write_text(renamed, encoding="utf-8")
        client.workspace_did_change_watched_files(types.DidChangeWatchedFilesParams(changes=[
            types.FileEvent(uri=uri_of(tmp_path / "lib.toml"), type=types.FileChangeType.Changed)]))
        expected = sorted(d["code"] for d in validate_json(main)[str(main.resolve())])
        assert expected  # what smdl validate says of it now: the outcome PICKED is gone, GOT is unmapped
        await codes_of(client, uri, expected)
        # in a buffer: the edited, unsaved text of lib.toml is what main reads
        lib = open_doc(client, tmp_path / "lib.toml", renamed)
        await codes_of(client, lib, [])
        replace_all(client, lib, LIB, 2)
        await codes_of(client, uri, [])
        assert (tmp_path / "lib.toml").read_text(encoding="utf-8") == renamed  # unsaved: only the buffer changed
        # closed unsaved: main reads the disk again
        client.text_document_did_close(types.DidCloseTextDocumentParams(text_document=types.TextDocumentIdentifier(uri=lib)))
        await codes_of(client, uri, expected)
        assert [m.message for m in client.log_messages if m.type == types.MessageType.Error] == []


# --- legacy YAML specs ------------------------------------------------------------------------


@pytest.mark.asyncio
async def test_a_yaml_spec_has_document_symbols_and_target_completion_while_it_does_not_parse():
    path = EXAMPLES / "yaml" / "pick_bottle.yaml"
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    async with session() as client:
        watch(client)
        uri = open_doc(client, path, text, language="yaml")
        await codes_of(client, uri, [])
        got = await client.text_document_document_symbol_async(types.DocumentSymbolParams(
            text_document=types.TextDocumentIdentifier(uri=uri)))
        assert [s.name for s in got] == ["GO_TO_TABLE", "FIND_OBJECT", "GRASP_OBJECT"]
        assert all(s.kind == types.SymbolKind.Class for s in got)
        assert got[0].detail == "mdr_navigation_behaviours.move_base.MoveBase"
        for symbol in got:  # each at its `- state:` entry, before its `name:`
            here = lines[symbol.range.start.line:symbol.range.end.line + 1]
            assert any(f"name: {symbol.name}" in row for row in here), (symbol.name, here)
        target = next(i for i, row in enumerate(lines) if row.strip() == "state: FIND_OBJECT")
        broken = lines[:target] + [lines[target].replace("FIND_OBJECT", "FI"), "  : [unclosed"] + lines[target + 1:]
        replace_all(client, uri, "\n".join(broken), 2)
        await codes_of(client, uri, ["SM002"])
        answer = await client.text_document_completion_async(types.CompletionParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            position=types.Position(line=target, character=len(broken[target]))))
        assert [i.label for i in answer.items][0] == "FIND_OBJECT"
        assert {i.label for i in answer.items} == {"GO_TO_TABLE", "FIND_OBJECT", "GRASP_OBJECT", "DONE", "FAILED"}
        assert answer.items[0].text_edit.new_text == "FIND_OBJECT"  # a plain scalar, no quotes
        assert answer.items[0].text_edit.range.start.character == len(broken[target]) - 2


# --- start-up -------------------------------------------------------------------------------


def test_smdl_lsp_starts_without_importing_click():
    import subprocess
    import sys

    for args in (["lsp"], ["lsp", "--stdio"]):
        done = subprocess.run([sys.executable, "-X", "importtime", "-m", "smdl", *args], input="",
                              capture_output=True, text=True, timeout=120)
        imported = {line.rsplit("|", 1)[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")}
        assert "smdl.lsp.server" in imported, done.stderr[-2000:]
        assert "click" not in imported and "smdl.cli" not in imported
