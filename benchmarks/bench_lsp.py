"""Benchmark of `smdl lsp`: didChange to publishDiagnostics against in-process validation.

    python benchmarks/bench_lsp.py [--quick]

A real `smdl lsp` process is driven over stdio by pygls's client. Each round replaces the
whole buffer (the poster spec with a typo, then without, in turn) and times until the
diagnostics of that version arrive. Rounds are spaced beyond the server's debounce so each
change is validated at once. The floor is the same validation in this process
(``smdl.lsp.features.findings`` of the same text, timed as every floor is: `timing.py`),
interleaved with the rounds, so a ratio is read under the same load.
Figures (design contract docs/commands/lsp.md): poster <= 50 ms median; 10,000 states
<= 1.5x in-process; completion on 10,000 states <= 100 ms; start to initialize <= 1 s.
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
from pygls.uris import from_fs_path  # noqa: E402
from timing import timed  # noqa: E402

from smdl.lsp import features  # noqa: E402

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
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()


if __name__ == "__main__":
    asyncio.run(run("--quick" in sys.argv))
