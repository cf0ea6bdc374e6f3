"""The pygls server of ``smdl lsp``: protocol plumbing around :mod:`smdl.lsp.features`.

Only ``smdl lsp`` imports this module (and so pygls). Each open document is validated on
open, on save and on change; changes that come faster than :data:`DEBOUNCE` apart are
validated once, after the last of them. Findings are published on the URI of the file they
land in, so a composed spec's findings in a referenced file appear on that file; every URI
gets the union of what the open documents publish there. A failure inside a request is
logged to the client and answered with nothing: the server keeps serving.
"""

from __future__ import annotations

import asyncio
import logging
import os

from lsprotocol import types
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path, to_fs_path

from smdl import __version__
from smdl.lsp import actions, features, navigate
from smdl.lsp import rename as renaming
from smdl.lsp.positions import UTF16, from_client, to_client

DEBOUNCE = 0.15  # seconds between two validations of one document while it is typed in
COMPLETIONS = 200  # items in one completion answer at most (the list is marked incomplete beyond)
log = logging.getLogger("smdl.lsp")

_SEVERITY = {"error": types.DiagnosticSeverity.Error, "warning": types.DiagnosticSeverity.Warning}
_SYMBOL_KIND = {
    features.LEAF: types.SymbolKind.Class,
    features.MACHINE: types.SymbolKind.Module,
    features.CONCURRENCE: types.SymbolKind.Struct,
    "named-machine": types.SymbolKind.Namespace,
    "parameter": types.SymbolKind.Variable,
}
_COMPLETION_KIND = {
    "state": types.CompletionItemKind.Class,
    "outcome": types.CompletionItemKind.EnumMember,
    "param": types.CompletionItemKind.Variable,
    "argument": types.CompletionItemKind.Property,
    "class": types.CompletionItemKind.Class,
    "machine": types.CompletionItemKind.Module,
    "file": types.CompletionItemKind.File,
}


def rules_href() -> str | None:
    """Where the rules are explained: the rule table of this checkout's docs, when present."""
    page = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                        "docs", "commands", "validate.md")
    return from_fs_path(page) + "#rules" if os.path.isfile(page) else None


class SmdlServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__("smdl", __version__, text_document_sync_kind=types.TextDocumentSyncKind.Incremental)
        self.published: dict = {}  # target uri -> {origin uri -> [lsp Diagnostic]}
        self.findings: dict = {}  # uri -> [smdl Diagnostic] of the document itself, as last published
        self.good: dict = {}  # uri -> (text, document, dialect) of the last text that parsed
        self.last: dict = {}  # uri -> loop time of its last validation
        self.pending: dict = {}  # uri -> asyncio.TimerHandle of a validation to come
        self.inputs: dict = {}  # uri -> real paths of the other files its last validation read
        self.href = rules_href()
        self.uris: dict = {}  # real path -> uri of each open document (navigation answers name them so)

    @property
    def encoding(self) -> str:
        chosen = getattr(self.workspace, "position_encoding", None) if self._workspace_ready() else None
        return str(getattr(chosen, "value", chosen) or UTF16)

    def _workspace_ready(self) -> bool:
        try:
            return self.workspace is not None
        except Exception:
            return False

    # --- positions -------------------------------------------------------------------

    def position(self, lines, line: int, column: int) -> types.Position:
        """An LSP position of smdl's 1-based ``line`` and 1-based code-point ``column``."""
        index = max(line - 1, 0)
        text = lines[index] if index < len(lines) else ""
        return types.Position(line=index, character=to_client(text, max(column - 1, 0), self.encoding))

    def span_range(self, lines, span) -> types.Range:
        line, column, end_line, end_column = span
        return types.Range(start=self.position(lines, line, column), end=self.position(lines, end_line, end_column))

    def cursor(self, text: str, position: types.Position):
        """``(line, column)`` of an LSP position, 0-based, the column in code points."""
        lines = text.split("\n")
        line_text = lines[position.line] if position.line < len(lines) else ""
        return position.line, from_client(line_text, position.character, self.encoding)

    # --- diagnostics -----------------------------------------------------------------

    def schedule(self, uri: str, immediate: bool) -> None:
        loop = asyncio.get_running_loop()
        waiting = self.pending.pop(uri, None)
        if waiting is not None:
            waiting.cancel()
        delay = 0.0 if immediate else self.last.get(uri, -DEBOUNCE) + DEBOUNCE - loop.time()
        if delay <= 0:
            self.validate(uri)
        else:
            self.pending[uri] = loop.call_later(delay, self.validate, uri)

    def validate(self, uri: str, cascade: bool = True) -> None:
        """Validate the open document ``uri`` and publish; with ``cascade``, then the open
        documents that read it (:meth:`dependents`), each in a callback of its own."""
        self.pending.pop(uri, None)
        try:
            self.last[uri] = asyncio.get_running_loop().time()
        except RuntimeError:
            pass
        try:
            document = self.workspace.get_text_document(uri)
            path = to_fs_path(uri) or uri
            found = features.findings(path, document.source, self.buffers(uri))
        except Exception as exc:  # a bug in smdl: say so, keep serving
            self.failed(f"checking {uri}", exc)
            return
        self.inputs[uri] = {_real(p) for p in found.inputs[1:]}
        if cascade:
            self.dependents(path, uri)
        if found.document is not None:
            self.good[uri] = (document.source, found.document, found.dialect)
        elif not found.is_spec:
            self.good.pop(uri, None)
        by_uri: dict = {}
        for where, (text, diagnostics) in found.files.items():
            target = uri if where == path else from_fs_path(os.path.abspath(where))
            lines = text.split("\n")
            by_uri.setdefault(target, []).extend(self.diagnostic(lines, d) for d in diagnostics)
            if target == uri:
                self.findings[uri] = list(diagnostics)
        if uri not in by_uri:
            self.findings[uri] = []
        self.publish_from(uri, by_uri, document.version)

    def buffers(self, uri: str) -> dict:
        """The texts of the open documents that the last validation of ``uri`` read from disk."""
        wanted = self.inputs.get(uri)
        if not wanted:
            return {}
        out = {}
        for other in self.opened():
            path = to_fs_path(other)
            if other != uri and path and _real(path) in wanted:
                out[path] = self.workspace.get_text_document(other).source
        return out

    def opened(self) -> list:
        return list(self.workspace.text_documents) if self._workspace_ready() else []

    def dependents(self, path: str, origin: str | None = None) -> None:
        """Validate again, in the background, the open documents whose machine reads ``path``
        (directly or through `extends` / `machine` chains: their inputs are transitive)."""
        real = _real(path)
        loop = asyncio.get_running_loop()
        for uri, inputs in list(self.inputs.items()):
            if uri != origin and real in inputs and uri in self.workspace.text_documents:
                waiting = self.pending.pop(uri, None)
                if waiting is not None:
                    waiting.cancel()
                self.pending[uri] = loop.call_soon(self.validate, uri, False)

    def failed(self, what: str, exc: Exception) -> None:
        """Tell the client (its log) about a bug in smdl; the request is answered with nothing."""
        log.exception("%s failed", what)
        self.window_log_message(types.LogMessageParams(
            type=types.MessageType.Error,
            message=f"smdl: internal error while {what}: {exc.__class__.__name__}: {exc} (please report it)",
        ))

    def publish_from(self, origin: str, by_uri: dict, version: int | None = None) -> None:
        """Replace what ``origin`` publishes; send every URI whose union changed (its own always)."""
        touched = {origin, *by_uri}
        for target, origins in self.published.items():
            if origin in origins:
                touched.add(target)
        for target in touched:
            origins = self.published.setdefault(target, {})
            if target in by_uri:
                origins[origin] = by_uri[target]
            else:
                origins.pop(origin, None)
            merged: list = []
            seen: set = set()
            for diagnostics in origins.values():
                for diagnostic in diagnostics:
                    key = (diagnostic.range.start.line, diagnostic.range.start.character, diagnostic.code, diagnostic.message)
                    if key not in seen:
                        seen.add(key)
                        merged.append(diagnostic)
            self.text_document_publish_diagnostics(types.PublishDiagnosticsParams(
                uri=target, diagnostics=merged, version=version if target == origin else self.version_of(target)))

    def version_of(self, uri: str):
        """The version of the open document ``uri`` (what another spec read of it), else None."""
        document = self.workspace.text_documents.get(uri) if self._workspace_ready() else None
        return getattr(document, "version", None)

    def diagnostic(self, lines, d) -> types.Diagnostic:
        related = []
        for path, line, column, message in d.related:
            related.append(types.DiagnosticRelatedInformation(
                location=types.Location(uri=from_fs_path(os.path.abspath(path)),
                                        range=self.span_range(_lines_of_file(path), (line, column, line, column))),
                message=message,
            ))
        return types.Diagnostic(
            range=self.span_range(lines, (d.line, d.column, d.end_line, d.end_column)),
            message=d.message,
            severity=_SEVERITY.get(d.severity, types.DiagnosticSeverity.Error),
            code=d.code,
            code_description=types.CodeDescription(href=self.href) if self.href else None,
            source="smdl",
            related_information=related or None,
        )

    def close(self, uri: str) -> None:
        waiting = self.pending.pop(uri, None)
        if waiting is not None:
            waiting.cancel()
        for table in (self.findings, self.good, self.last, self.inputs):
            table.pop(uri, None)
        self.publish_from(uri, {})
        path = to_fs_path(uri)
        if path:
            self.dependents(path, uri)  # they read it from disk again

    # --- requests --------------------------------------------------------------------

    def parsed(self, uri: str):
        """``(text, document, dialect)`` of the document as it is now, when it parses, else None."""
        text = self.workspace.get_text_document(uri).source
        good = self.good.get(uri)
        return good if good is not None and good[0] == text else None

    def symbol(self, lines, symbol) -> types.DocumentSymbol:
        where = self.span_range(lines, symbol.span)
        return types.DocumentSymbol(
            name=symbol.name,
            kind=_SYMBOL_KIND[symbol.kind],
            range=where,
            selection_range=where,
            detail=symbol.detail,
            children=[self.symbol(lines, child) for child in symbol.children] or None,
        )

    # --- navigation across files (smdl.lsp.navigate, smdl.lsp.rename) ------------------

    def navigation(self, uri: str):
        """``(workspace, path)``: the specs reachable from the open documents, their buffers' text first."""
        texts = {}
        self.uris = {}
        for doc_uri, document in self.workspace.text_documents.items():
            doc_path = to_fs_path(doc_uri)
            if doc_path:
                texts[doc_path] = document.source
                self.uris[os.path.realpath(doc_path)] = doc_uri
        path = to_fs_path(uri) or uri
        return navigate.Workspace.reuse(texts, [path, *texts]), path

    def location(self, found, path: str, span) -> types.Location:
        file = found.file(path)
        lines = file.text.split("\n") if file is not None else _lines_of_file(path)
        uri = self.uris.get(os.path.realpath(path)) or from_fs_path(os.path.abspath(path))
        return types.Location(uri=uri, range=self.span_range(lines, span))


def _real(path: str) -> str:
    try:
        return os.path.realpath(path)
    except (OSError, ValueError):
        return os.path.abspath(path)


def _lines_of_file(path: str) -> list:
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            return handle.read().split("\n")
    except OSError:
        return []


server = SmdlServer()


@server.feature(types.TEXT_DOCUMENT_DID_OPEN)
async def did_open(ls: SmdlServer, params: types.DidOpenTextDocumentParams):
    ls.schedule(params.text_document.uri, immediate=True)


@server.feature(types.TEXT_DOCUMENT_DID_CHANGE)
async def did_change(ls: SmdlServer, params: types.DidChangeTextDocumentParams):
    ls.schedule(params.text_document.uri, immediate=False)


@server.feature(types.TEXT_DOCUMENT_DID_SAVE)
async def did_save(ls: SmdlServer, params: types.DidSaveTextDocumentParams):
    ls.schedule(params.text_document.uri, immediate=True)


@server.feature(types.TEXT_DOCUMENT_DID_CLOSE)
async def did_close(ls: SmdlServer, params: types.DidCloseTextDocumentParams):
    ls.close(params.text_document.uri)


@server.feature(types.WORKSPACE_DID_CHANGE_WATCHED_FILES)
def did_change_watched_files(ls: SmdlServer, params: types.DidChangeWatchedFilesParams):
    for change in params.changes:
        path = to_fs_path(change.uri)
        if path:
            ls.dependents(path, change.uri)


@server.feature(types.INITIALIZED)
def initialized(ls: SmdlServer, params: types.InitializedParams):
    watched = getattr(getattr(ls.client_capabilities, "workspace", None), "did_change_watched_files", None)
    if watched is None or not watched.dynamic_registration:
        return
    try:  # ask the client to tell of spec files changed on disk
        ls.client_register_capability(types.RegistrationParams(registrations=[types.Registration(
            id="smdl-watched-files", method=types.WORKSPACE_DID_CHANGE_WATCHED_FILES,
            register_options=types.DidChangeWatchedFilesRegistrationOptions(watchers=[
                types.FileSystemWatcher(glob_pattern="**/*.toml"), types.FileSystemWatcher(glob_pattern="**/*.{yaml,yml}")]))]))
    except Exception as exc:
        ls.failed("registering for file changes", exc)


@server.feature(types.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
def document_symbol(ls: SmdlServer, params: types.DocumentSymbolParams):
    uri = params.text_document.uri
    try:
        good = ls.good.get(uri)
        if good is None:
            return []
        text, document, dialect = good
        lines = text.split("\n")
        return [ls.symbol(lines, s) for s in features.symbols(to_fs_path(uri) or uri, text, document, dialect)]
    except Exception as exc:
        ls.failed("answering documentSymbol", exc)
        return []


@server.feature(types.TEXT_DOCUMENT_COMPLETION, types.CompletionOptions(trigger_characters=['"', "#", "/"]))
def completion(ls: SmdlServer, params: types.CompletionParams):
    uri = params.text_document.uri
    try:
        text = ls.workspace.get_text_document(uri).source
        line, column = ls.cursor(text, params.position)
        good = ls.good.get(uri)
        if good is None:
            return None
        from smdl.lsp import complete

        answer = complete.complete(to_fs_path(uri) or uri, text, line, column, good[1], good[2], COMPLETIONS)
        if answer is None:
            return None
        where, found, total = answer
        start = types.Position(line=line, character=to_client(text.split("\n")[line], where.start, ls.encoding))
        items = []
        for rank, item in enumerate(found):
            items.append(types.CompletionItem(
                label=item.label,
                kind=_COMPLETION_KIND.get(item.kind, types.CompletionItemKind.Text),
                detail=item.detail,
                sort_text=f"{rank:05d}",
                filter_text=item.label if where.quoted else item.text,
                text_edit=types.TextEdit(range=types.Range(start=start, end=params.position), new_text=item.text),
            ))
        return types.CompletionList(is_incomplete=total > len(items), items=items)
    except Exception as exc:
        ls.failed("answering completion", exc)
        return None


@server.feature(types.TEXT_DOCUMENT_HOVER)
def hover(ls: SmdlServer, params: types.HoverParams):
    uri = params.text_document.uri
    try:
        text = ls.workspace.get_text_document(uri).source
        line, column = ls.cursor(text, params.position)
        here = (line + 1, column + 1)
        codes = []
        for d in ls.findings.get(uri, ()):
            if (d.line, d.column) <= here <= (d.end_line, max(d.end_column, d.column + 1)) and d.code not in codes:
                codes.append(d.code)
        texts = [t for t in (features.rule_text(code) for code in codes) if t]
        try:  # a state's or class's summary; the rule text stays when it fails
            found, path = ls.navigation(uri)
            summary = found.hover(path, line, column)
        except Exception as exc:
            ls.failed("answering hover on a name", exc)
            summary = None
        if summary:
            texts.append(summary)
        if not texts:
            return None
        return types.Hover(contents=types.MarkupContent(kind=types.MarkupKind.Markdown, value="\n\n---\n\n".join(texts)))
    except Exception as exc:
        ls.failed("answering hover", exc)
        return None


@server.feature(types.TEXT_DOCUMENT_DEFINITION)
def definition(ls: SmdlServer, params: types.DefinitionParams):
    uri = params.text_document.uri
    try:
        text = ls.workspace.get_text_document(uri).source
        line, column = ls.cursor(text, params.position)
        found, path = ls.navigation(uri)
        places = found.definition(path, line, column)
        if places:
            answer = [ls.location(found, where, span) for where, span in places]
            return answer[0] if len(answer) == 1 else answer
        good = ls.parsed(uri)
        if good is None:
            return None
        text, document, dialect = good
        span = features.definition(to_fs_path(uri) or uri, text, document, line, column, dialect)
        if span is None:
            return None
        return types.Location(uri=uri, range=ls.span_range(text.split("\n"), span))
    except Exception as exc:
        ls.failed("answering definition", exc)
        return None


@server.feature(types.TEXT_DOCUMENT_CODE_ACTION, actions.OPTIONS)
def code_action(ls: SmdlServer, params: types.CodeActionParams):
    try:
        return actions.answer(ls, params)
    except Exception as exc:
        ls.failed("answering codeAction", exc)
        return None


@server.feature(types.TEXT_DOCUMENT_REFERENCES)
def references(ls: SmdlServer, params: types.ReferenceParams):
    uri = params.text_document.uri
    try:
        line, column = ls.cursor(ls.workspace.get_text_document(uri).source, params.position)
        found, path = ls.navigation(uri)
        places = found.references(path, line, column, params.context.include_declaration)
        return [ls.location(found, where, span) for where, span in places] or None
    except Exception as exc:
        ls.failed("answering references", exc)
        return None


@server.feature(types.TEXT_DOCUMENT_PREPARE_RENAME)
def prepare_rename(ls: SmdlServer, params: types.PrepareRenameParams):
    uri = params.text_document.uri
    try:
        line, column = ls.cursor(ls.workspace.get_text_document(uri).source, params.position)
        found, path = ls.navigation(uri)
        prepared = renaming.prepare(found, path, line, column)
        if prepared is None:
            return None
        span, name = prepared
        return types.PrepareRenamePlaceholder(range=ls.location(found, path, span).range, placeholder=name)
    except Exception as exc:
        ls.failed("answering prepareRename", exc)
        return None


@server.feature(types.TEXT_DOCUMENT_RENAME)
def rename(ls: SmdlServer, params: types.RenameParams):
    from pygls.exceptions import JsonRpcException

    uri = params.text_document.uri
    try:
        line, column = ls.cursor(ls.workspace.get_text_document(uri).source, params.position)
        found, path = ls.navigation(uri)
        edits = renaming.rename(found, path, line, column, params.new_name)
    except renaming.Refused as refused:
        raise JsonRpcException(message=str(refused), code=types.LSPErrorCodes.RequestFailed) from None
    except Exception as exc:
        ls.failed("answering rename", exc)
        return None
    changes: dict = {}
    for where, spans in edits.items():
        target = ls.location(found, where, (1, 1, 1, 1)).uri
        changes[target] = [types.TextEdit(range=ls.location(found, where, span).range, new_text=text) for span, text in spans]
    return types.WorkspaceEdit(changes=changes)


def main() -> None:
    """Serve on standard input and output until the client says exit."""
    server.start_io()
