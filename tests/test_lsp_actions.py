"""Code actions of `smdl lsp`: the fixes of `smdl validate --fix` as quick fixes, and the two
skeleton actions (SM104, SM204). The actions themselves on smdl's records, then a real client
(pytest-lsp) against a real `smdl lsp` process: typo -> one SM101 -> its quick fix -> clean.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from pathlib import Path

import pytest
from conftest import EXAMPLES

pytest.importorskip("pygls")
pytest_lsp = pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from pygls.uris import from_fs_path  # noqa: E402
from pytest_lsp import ClientServerConfig, client_capabilities  # noqa: E402

from smdl.language.dialects import choose  # noqa: E402
from smdl.lsp import actions  # noqa: E402
from smdl.rules.fixes import apply  # noqa: E402
from smdl.validate import Session, Source  # noqa: E402

POSTER = EXAMPLES / "pick_and_place.toml"
SOURCE = EXAMPLES / "source"


def actions_of(text, path="spec.toml", roots=()):
    checked = Session(roots).validate(Source(str(path), text))
    result = checked.result
    locator = choose(str(path), result.dialect).locator(text, result.document)
    return [(d, a) for d in result.diagnostics for a in actions.of(d, text, locator, result.dialect.name)]


def test_the_fix_of_a_finding_is_its_preferred_quick_fix():
    text = POSTER.read_text().replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1)
    ((diagnostic, action),) = actions_of(text)
    assert diagnostic.code == "SM101"
    assert action.title == "Fix SM101: PIKC -> PICK" and action.preferred
    assert apply(text, action.edits) == POSTER.read_text()


def test_an_unsafe_fix_is_offered_but_not_preferred():
    text = (EXAMPLES / "invalid" / "sm102_no_initial_state.toml").read_text()
    ((diagnostic, action),) = actions_of(text)
    assert diagnostic.code == "SM102" and not action.preferred and action.title.endswith("(unsafe)")


def test_sm104_offers_a_skeleton_description_that_ends_it():
    text = (EXAMPLES / "invalid" / "sm104_state_not_described.toml").read_text()
    ((diagnostic, action),) = actions_of(text)
    assert action.title == "Add a skeleton description for `PLACE`"
    fixed = apply(text, action.edits)
    assert fixed.startswith(text) and "\n[state_descriptions.PLACE]\n" in fixed
    codes = [d.code for d in Session().validate(Source("spec.toml", fixed)).result.diagnostics]
    assert "SM104" not in codes


def test_sm104_skeleton_in_a_file_without_a_last_newline():
    text = (EXAMPLES / "invalid" / "sm104_state_not_described.toml").read_text().rstrip("\n")
    ((_, action),) = actions_of(text)
    assert apply(text, action.edits).startswith(text + "\n\n[state_descriptions.PLACE]\n")


def test_sm204_adds_a_transition_under_the_transitions_header():
    path = SOURCE / "invalid" / "sm204_unhandled_outcome.toml"
    text = path.read_text()
    found = [(d, a) for d, a in actions_of(text, path, [str(SOURCE)]) if d.code == "SM204"]
    ((diagnostic, action),) = found
    assert action.title == "Add a transition for outcome `failed`"
    fixed = apply(text, action.edits)
    after = [d.code for d in Session([str(SOURCE)]).validate(Source(str(path), fixed)).result.diagnostics]
    assert "SM204" not in after
    # under the table's header, the target the machine's one outcome until the user says otherwise
    assert fixed == text.replace("[state_descriptions.GO.transitions]\n", '[state_descriptions.GO.transitions]\nfailed = "DONE"\n')


@pytest.mark.parametrize(
    "transitions, expected",
    [
        ('transitions = { arrived = "DONE" }\n', 'transitions = { arrived = "DONE", failed = "FAILED" }\n'),
        ("transitions = {}\n", 'transitions = { failed = "FAILED" }\n'),
        ('[state_descriptions.GO.transitions]\narrived = "DONE"\n',
         '[state_descriptions.GO.transitions]\nfailed = "FAILED"\narrived = "DONE"\n'),
    ],
    ids=["inline", "empty-inline", "table"],
)
def test_sm204_transition_goes_where_the_transitions_are(tmp_path, transitions, expected):
    head = (
        'sm_id = "go"\nstates = ["GO"]\noutcomes = ["DONE", "FAILED"]\n[state_descriptions.GO]\n'
        'state_module_name = "fetch_states.navigation"\nstate_class_name = "GoTo"\ninitial_state = true\n'
        'arguments = { destination = "kitchen" }\n'
    )
    path = SOURCE / "spec.toml"
    text = head + transitions
    found = [(d, a) for d, a in actions_of(text, path, [str(SOURCE)]) if d.code == "SM204"]
    edits = [a for d, a in found if a.title == "Add a transition for outcome `failed`"]
    assert len(edits) == 1, [(d.code, d.message) for d, _ in found]
    assert apply(text, edits[0].edits) == head + expected


def test_yaml_specs_get_the_fixes_but_no_skeletons():
    text = (
        "sm_id: m\nstates: [A, B]\noutcomes: [DONE]\nstate_descriptions:\n"
        "    - state:\n        name: A\n        state_module_name: m.a\n        state_class_name: A\n"
        "        transitions:\n            - transition:\n                name: done\n                state: DONE\n"
    )
    assert [a.title for _, a in actions_of(text, "spec.yaml")] == []  # SM104 for B: no skeleton in YAML
    typo = text.replace("state: DONE", "state: DONEE")
    assert [a.title for _, a in actions_of(typo, "spec.yaml")] == ["Fix SM101: DONEE -> DONE"]


# --- a real client against a real server -------------------------------------------------------

CONFIG = ClientServerConfig(server_command=[sys.executable, "-m", "smdl", "lsp"])
WAIT = 120  # seconds: only a hung server takes this long


@contextlib.asynccontextmanager
async def session(capabilities):
    client = await CONFIG.start()
    try:
        await client.initialize_session(types.InitializeParams(capabilities=capabilities))
        yield client
        await client.shutdown_session()
    finally:
        await client.stop()


async def diagnostics_of(client, uri, version):
    async def wait():
        while True:
            if client.diagnostics.get(uri) is not None and client.versions.get(uri) == version:
                return list(client.diagnostics[uri])
            await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)

    return await asyncio.wait_for(wait(), WAIT)


def record_versions(client):
    client.versions = {}
    original = client.protocol.fm.features[types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS]

    def keep(params):
        client.versions[params.uri] = params.version
        return original(params)

    client.protocol.fm.features[types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS] = keep


def utf16_offset(text, position):
    """The offset in ``text`` of an LSP position counted in UTF-16 units."""
    lines = text.split("\n")
    start = sum(len(line) + 1 for line in lines[: position.line])
    units, index = 0, 0
    line = lines[position.line]
    while index < len(line) and units < position.character:
        units += 2 if ord(line[index]) >= 0x10000 else 1
        index += 1
    return start + index


def apply_workspace_edit(text, uri, edit):
    changes = sorted(edit.changes[uri], key=lambda e: (e.range.start.line, e.range.start.character), reverse=True)
    for change in changes:
        start, end = utf16_offset(text, change.range.start), utf16_offset(text, change.range.end)
        text = text[:start] + change.new_text + text[end:]
    return text


@pytest.mark.parametrize("editor", ["neovim", "visual_studio_code"])
@pytest.mark.asyncio
async def test_quick_fix_of_a_typo_in_the_poster_spec_clears_it(tmp_path, editor):
    good = POSTER.read_text(encoding="utf-8")
    typo = good.replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1)
    spec = tmp_path / "pick_and_place.toml"
    spec.write_text(typo, encoding="utf-8")
    async with session(client_capabilities(editor)) as client:
        record_versions(client)
        uri = from_fs_path(str(Path(spec).resolve()))
        client.text_document_did_open(types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="toml", version=1, text=typo)))
        (found,) = await diagnostics_of(client, uri, 1)
        assert found.code == "SM101"
        answer = await asyncio.wait_for(client.text_document_code_action_async(types.CodeActionParams(
            text_document=types.TextDocumentIdentifier(uri=uri), range=found.range,
            context=types.CodeActionContext(diagnostics=[found]))), WAIT)
        (action,) = answer
        assert action.kind == types.CodeActionKind.QuickFix and action.is_preferred
        assert action.title == "Fix SM101: PIKC -> PICK"
        assert [d.code for d in action.diagnostics] == ["SM101"] and action.diagnostics[0].range == found.range
        fixed = apply_workspace_edit(typo, uri, action.edit)
        assert fixed == good
        client.text_document_did_change(types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[types.TextDocumentContentChangeWholeDocument(text=fixed)]))
        assert await diagnostics_of(client, uri, 2) == []


@pytest.mark.asyncio
async def test_quick_fix_range_is_in_utf16_after_an_emoji(tmp_path):
    text = (
        'sm_id = "emoji"\nstates = ["A"]\noutcomes = ["DONE"]\n\n[state_descriptions.A]\n'
        'state_module_name = "m"\nstate_class_name = "C"\ninitial_state = true\n'
        'transitions = { "ok\U0001F600" = "DOEN" }\n'
    )
    spec = tmp_path / "emoji.toml"
    spec.write_text(text, encoding="utf-8")
    capabilities = client_capabilities("neovim")
    capabilities.general = None  # no positionEncodings offered: UTF-16, the protocol's default
    async with session(capabilities) as client:
        record_versions(client)
        uri = from_fs_path(str(spec.resolve()))
        client.text_document_did_open(types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="toml", version=1, text=text)))
        (found,) = await diagnostics_of(client, uri, 1)
        answer = await asyncio.wait_for(client.text_document_code_action_async(types.CodeActionParams(
            text_document=types.TextDocumentIdentifier(uri=uri), range=found.range,
            context=types.CodeActionContext(diagnostics=[found]))), WAIT)
        (action,) = answer
        (edit,) = action.edit.changes[uri]
        assert edit.range == found.range  # the same UTF-16 columns as the diagnostic
        column = text.split("\n")[8].index('"DOEN"')
        assert edit.range.start.character == column + 1  # the emoji is two UTF-16 units
        assert apply_workspace_edit(text, uri, action.edit) == text.replace('"DOEN"', '"DONE"')
