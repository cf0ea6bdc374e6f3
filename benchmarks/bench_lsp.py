"""Benchmark of `smdl lsp`: didChange to publishDiagnostics against in-process validation.

    python benchmarks/bench_lsp.py [--quick]

A real `smdl lsp` process is driven over stdio by pygls's client. Each round replaces the
whole buffer (the poster spec with a typo, then without, in turn) and times until the
diagnostics of that version arrive. Rounds are spaced beyond the server's debounce so each
change is validated at once. The floor is the same validation in this process
(``smdl.lsp.features.findings`` of the same text, timed as every floor is: `timing.py`),
interleaved with the rounds, so a ratio is read under the same load.
Rename across a 100-file composed spec (a root using 98 parts, each using one shared
machine) renames the shared machine's outcome, which is written in 99 files: each round
applies the edits of the last to the files on disk, so the server reads and parses all of
them again, as after a real rename; its floor is the same rename computed in this process
from nothing parsed.
Figures (design contract docs/commands/lsp.md): poster <= 50 ms median; 10,000 states
<= 1.5x in-process; completion on 10,000 states <= 100 ms; start to initialize <= 1 s;
rename across 100 files <= 1 s.
"""

from __future__ import annotations

import asyncio
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_validate import make_spec  # noqa: E402
from lsprotocol import types  # noqa: E402
from pygls.lsp.client import LanguageClient  # noqa: E402
from pygls.uris import from_fs_path, to_fs_path  # noqa: E402
from timing import timed  # noqa: E402

from smdl.lsp import features, navigate  # noqa: E402
from smdl.lsp import rename as renaming  # noqa: E402

PAUSE = 0.2  # seconds between rounds: more than the server's debounce (smdl.lsp.server.DEBOUNCE)


class Client(LanguageClient):
    def __init__(self):
        super().__init__("bench", "1")
        self.arrived: dict = {}  # version -> asyncio.Event


async def start():
    client = Client()

    @client.feature(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def diagnostics(params: types.PublishDiagnosticsParams):
        if params.version is not None:
            client.arrived.setdefault(params.version, asyncio.Event()).set()

    began = time.perf_counter()
    await client.start_io(sys.executable, "-m", "smdl", "lsp")
    await client.initialize_async(types.InitializeParams(capabilities=types.ClientCapabilities()))
    client.initialized(types.InitializedParams())
    return client, time.perf_counter() - began


async def change_latency(client, uri, texts, rounds, path):
    """Medians of (didChange -> diagnostics, in-process findings) over ``rounds``, interleaved."""
    served, floor = [], []
    version = 1
    for index in range(rounds):
        text = texts[index % len(texts)]
        version += 1
        event = client.arrived.setdefault(version, asyncio.Event())
        began = time.perf_counter()
        client.text_document_did_change(types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
            content_changes=[types.TextDocumentContentChangeWholeDocument(text=text)]))
        await event.wait()
        served.append(time.perf_counter() - began)
        floor.append(timed(lambda text=text: features.findings(path, text)))
        await asyncio.sleep(PAUSE)
    return statistics.median(served), statistics.median(floor), version


async def completion_latency(client, uri, text, rounds):
    lines = text.split("\n")
    line = next(i for i, row in enumerate(lines) if row.startswith("failed = "))
    position = types.Position(line=line, character=len('failed = "STATE_'))
    times = []
    for _ in range(rounds):
        began = time.perf_counter()
        await client.text_document_completion_async(types.CompletionParams(
            text_document=types.TextDocumentIdentifier(uri=uri), position=position))
        times.append(time.perf_counter() - began)
    return statistics.median(times)


PARTS = 98


def write_composed(folder: Path) -> Path:
    """A root machine using ``PARTS`` part files, each using the machine of ``grasp.toml``: 100 files."""
    (folder / "grasp.toml").write_text(
        'sm_id = "grasp"\nstates = ["CLOSE"]\noutcomes = ["GOT_IT", "MISSED"]\n\n[state_descriptions.CLOSE]\n'
        'state_module_name = "arm.grasp"\nstate_class_name = "Grasp"\ninitial_state = true\n'
        'transitions = { succeeded = "GOT_IT", failed = "MISSED" }\n', encoding="utf-8")
    for number in range(PARTS):
        (folder / f"part_{number:03d}.toml").write_text(
            f'sm_id = "part_{number:03d}"\nstates = ["GRASP"]\noutcomes = ["DONE", "FAILED"]\n\n'
            '[state_descriptions.GRASP]\nmachine = "grasp.toml"\ninitial_state = true\n'
            'transitions = { GOT_IT = "DONE", MISSED = "FAILED" }\n', encoding="utf-8")
    names = [f"PART_{number:03d}" for number in range(PARTS)]
    root = ['sm_id = "root"', f"states = {names!r}".replace("'", '"'), 'outcomes = ["DONE", "FAILED"]', ""]
    for number, name in enumerate(names):
        after = names[number + 1] if number + 1 < PARTS else "DONE"
        root += [f"[state_descriptions.{name}]", f'machine = "part_{number:03d}.toml"']
        if number == 0:
            root.append("initial_state = true")
        root += [f'transitions = {{ DONE = "{after}", FAILED = "FAILED" }}', ""]
    (folder / "root.toml").write_text("\n".join(root), encoding="utf-8")
    return folder / "grasp.toml"


def apply_edit(edit) -> int:
    """Write a WorkspaceEdit (ASCII files: columns are characters) to the disk; the number of files."""
    for uri, edits in edit.changes.items():
        path = Path(to_fs_path(uri))
        lines = path.read_text(encoding="utf-8").split("\n")
        for e in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character), reverse=True):
            row = lines[e.range.start.line]
            lines[e.range.start.line] = row[:e.range.start.character] + e.new_text + row[e.range.end.character:]
        path.write_text("\n".join(lines), encoding="utf-8")
    return len(edit.changes)


def rename_in_process(path: str, line: int, column: int, new: str):
    navigate._parsed.clear()
    navigate._last.clear()
    found = navigate.Workspace()
    found.gather([path])
    return renaming.rename(found, path, line, column, new)


async def rename_latency(client, folder: Path, rounds: int):
    grasp = write_composed(folder)
    from smdl.validate import Session, Source

    checked = Session().validate(Source(str(folder / "root.toml")))
    assert checked.usable and len(checked.inputs) == PARTS + 2, "the composed spec must be valid"
    uri = from_fs_path(str(grasp))
    position = types.Position(line=2, character=len('outcomes = ["G'))  # on GOT_IT / HOLDING
    names = ["HOLDING", "GOT_IT"]
    served, floor, files = [], [], 0
    for index in range(rounds):
        new = names[index % 2]
        floor.append(timed(lambda new=new: rename_in_process(str(grasp), position.line, position.character, new)))
        began = time.perf_counter()
        edit = await client.text_document_rename_async(types.RenameParams(
            text_document=types.TextDocumentIdentifier(uri=uri), position=position, new_name=new))
        served.append(time.perf_counter() - began)
        files = apply_edit(edit)
    return statistics.median(served), statistics.median(floor), files


async def run(quick: bool):
    rounds = 8 if quick else 30
    client, startup = await start()
    floor_start = timed(lambda: __import__("subprocess").run([sys.executable, "-c", "pass"], check=True))
    print(f"start to initialize answered      {startup * 1000:8.1f} ms   {startup / floor_start:5.1f}x python -c pass   goal <= 1 s")
    with tempfile.TemporaryDirectory() as folder:
        poster = (ROOT / "examples" / "pick_and_place.toml").read_text(encoding="utf-8")
        typo = poster.replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1)
        cases = [("poster", poster, typo, rounds), ("10,000 states", make_spec(10_000), make_spec(10_000, defect="one"), max(3, rounds // 6))]
        for number, (name, clean, broken, count) in enumerate(cases):
            path = str(Path(folder) / f"spec{number}.toml")
            Path(path).write_text(clean, encoding="utf-8")
            uri = from_fs_path(path)
            client.arrived.setdefault(1, asyncio.Event())
            client.arrived[1].clear()
            client.text_document_did_open(types.DidOpenTextDocumentParams(
                text_document=types.TextDocumentItem(uri=uri, language_id="toml", version=1, text=clean)))
            await client.arrived[1].wait()
            served, floor, _ = await change_latency(client, uri, [broken, clean], count, path)
            print(f"didChange -> diagnostics, {name:<13} {served * 1000:8.1f} ms   in-process {floor * 1000:8.1f} ms   {served / floor:5.2f}x")
            if name != "poster":
                completion = await completion_latency(client, uri, clean, max(3, count))
                print(f"completion, {name:<13}           {completion * 1000:8.1f} ms   goal <= 100 ms")
            client.text_document_did_close(types.DidCloseTextDocumentParams(text_document=types.TextDocumentIdentifier(uri=uri)))
            client.arrived.clear()
        folder_of_100 = Path(folder) / "composed"
        folder_of_100.mkdir()
        served, floor, files = await rename_latency(client, folder_of_100, max(3, rounds // 3))
        print(f"rename across a {PARTS + 2}-file composed spec {served * 1000:8.1f} ms   in-process {floor * 1000:8.1f} ms   "
              f"{served / floor:5.2f}x   ({files} files edited)   goal <= 1 s")
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()


if __name__ == "__main__":
    asyncio.run(run("--quick" in sys.argv))
