"""Completion of every kind through a real `smdl lsp` process (pytest-lsp), on buffers that do not parse.

One session opens a project (examples/source with `[tool.smdl] source`, and the composed
examples), lets each file parse once, then breaks it at the cursor and asks: the answer comes
from the last good parse, in the client's units, replacing just what is typed.
"""

from __future__ import annotations

import shutil

import pytest
from conftest import EXAMPLES

pytest.importorskip("pygls")
pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from test_lsp_server import open_doc, published, record_versions, replace_all, session  # noqa: E402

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
        record_versions(client)
        opened: dict = {}
        for name, old, new, first, text in CASES:
            path = folder / name
            original = path.read_text(encoding="utf-8")
            if name not in opened:
                opened[name] = [open_doc(client, path, original), 1]
                assert await published(client, opened[name][0], 1) == []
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
            await published(client, uri, version)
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
            assert await published(client, uri, version + 1) == []
        assert [m.message for m in client.log_messages if m.type == types.MessageType.Error] == []
