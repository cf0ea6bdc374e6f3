"""The monitor's web application: the HTTP API (docs/commands/monitor.md), its SSE streams, the
login page, and the pages :mod:`smdl.monitor.pages` adds.

``create_app(store, options)`` builds it; its state holds ``store`` (a :class:`~smdl.monitor.access.Locked`
store: call its methods through ``run_in_threadpool``), ``options`` (:class:`MonitorOptions`),
``hub`` (:class:`~smdl.monitor.hub.Hub`, which the streams read) and ``counts`` (what ingest did).
Every request passes :class:`Guard` first: the Host check, the token, the security headers.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import json
import logging
import sys
from collections.abc import AsyncIterator
from typing import Any
from urllib.parse import parse_qs, quote

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response, StreamingResponse
from starlette.routing import BaseRoute, Route
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from smdl.monitor.access import Locked, ingest_and_tell
from smdl.monitor.hub import Hub, TooManyStreams
from smdl.monitor.options import MAX_ROBOT, MonitorOptions
from smdl.monitor.streams import PING, Sent, dumps, frame, key_of, last_event_id, run_change
from smdl.store.base import StoreError

log = logging.getLogger("smdl.monitor")

COOKIE = "smdl_session"
CSP = "default-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'self'"
MAX_LIMIT = 100_000  # rows of one /api/runs answer
MAX_QUERY = 256  # characters of a query value (robot, sm_id, result)
OPEN_PATHS = ("/healthz", "/login", "/static/")  # answered without the token


def error(status: int, message: str, **headers: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status, headers=headers or None)


def session_value(token: str) -> str:
    """What the login cookie holds: a keyed hash of the token, never the token itself."""
    return hmac.new(token.encode("utf-8"), b"smdl-monitor-session", hashlib.sha256).hexdigest()


def given_token(headers: Any) -> str | None:
    value = headers.get("authorization")
    if value is None:
        return None
    scheme, _, token = value.partition(" ")
    return token.strip() if scheme.lower() == "bearer" else None


def token_ok(token: str, offered: str | None) -> bool:
    return offered is not None and hmac.compare_digest(offered.encode("utf-8", "replace"), token.encode("utf-8"))


def host_name(value: str) -> str:
    """The name of a Host header without its port (``[::1]:8765`` -> ``::1``)."""
    value = value.strip().lower()
    if value.startswith("["):
        return value[1:].partition("]")[0]
    return value.rpartition(":")[0] if value.count(":") == 1 else value


class Guard:
    """ASGI middleware: the Host check (DNS rebinding), the token (bearer or login cookie) on
    every route but :data:`OPEN_PATHS`, and the security headers of every answer."""

    def __init__(self, app: ASGIApp, options: MonitorOptions) -> None:
        self.app = app
        self.options = options
        self.session = session_value(options.token) if options.token else None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request = Request(scope)
        refusal = self.refusal(request)
        if refusal is not None:
            await refusal(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = message.setdefault("headers", [])
                present = {name.lower() for name, _ in headers}
                for name, value in ((b"content-security-policy", CSP), (b"x-content-type-options", "nosniff"),
                                    (b"referrer-policy", "no-referrer"), (b"x-frame-options", "DENY")):
                    if name not in present:
                        headers.append((name, value.encode("latin-1")))
            await send(message)

        await self.app(scope, receive, send_with_headers)

    def refusal(self, request: Request) -> Response | None:
        allowed = self.options.allowed_hosts
        if allowed is not None and host_name(request.headers.get("host", "")) not in allowed:
            return error(421, "this monitor does not answer to that host name")
        path = request.url.path
        if self.options.token is None or path.startswith(OPEN_PATHS) or path == "/login":
            return None
        if token_ok(self.options.token, given_token(request.headers)):
            return None
        cookie = request.cookies.get(COOKIE)
        if cookie is not None and self.session is not None and hmac.compare_digest(
                cookie.encode("utf-8", "replace"), self.session.encode("ascii")):
            return None
        if path.startswith("/api/") or request.method != "GET":
            return error(401, "this monitor needs its token: `Authorization: Bearer TOKEN`",
                         **{"WWW-Authenticate": 'Bearer realm="smdl monitor"'})
        return RedirectResponse("/login?next=" + quote(path, safe="/"), status_code=303)


# -- the routes -------------------------------------------------------------------------------------


async def healthz(request: Request) -> Response:
    state = request.app.state
    return JSONResponse({"ok": True, "store": state.store.kind, "streams": state.hub.clients, **state.counts})


def robot_name(value: str | None) -> str | None:
    """The robot an ``X-Smdl-Robot`` header names, or None when it is missing or not a fit name."""
    if value is None:
        return None
    value = value.strip()
    if not 0 < len(value) <= MAX_ROBOT or not value.isprintable():
        return None
    return value


async def read_body(request: Request, cap: int) -> bytes | None:
    """The request body, or None once it is longer than ``cap`` bytes (nothing more is read)."""
    length = request.headers.get("content-length")
    if length is not None and (not length.strip().isdigit() or int(length) > cap):
        return None
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > cap:
            return None
        chunks.append(chunk)
    return b"".join(chunks)


async def post_events(request: Request) -> Response:
    state = request.app.state
    options: MonitorOptions = state.options
    origin = request.headers.get("origin")
    if origin is not None and origin != f"{request.url.scheme}://{request.headers.get('host', '')}":
        return error(403, "events are not taken from a page of another site")
    raw_robot = request.headers.get("x-smdl-robot")
    robot = robot_name(raw_robot)
    if robot is None:
        return error(400, f"the header X-Smdl-Robot must name the robot (1-{MAX_ROBOT} printable characters)"
                     if raw_robot is not None else "the header X-Smdl-Robot must name the robot that sends the events")
    if request.headers.get("content-encoding", "identity").lower() not in ("identity", ""):
        return error(415, "send the events as plain JSON lines (no Content-Encoding)")
    run_id = request.headers.get("x-smdl-run")
    if run_id is not None and not 0 < len(run_id) <= 256:
        return error(400, "the header X-Smdl-Run must be a run id of 1-256 characters")
    body = await read_body(request, options.max_body)
    if body is None:
        return error(413, f"the body is larger than this monitor takes ({options.max_body} bytes): send smaller batches")
    lines = body.split(b"\n")
    try:
        report = await run_in_threadpool(ingest_and_tell, state.store, lines, robot, run_id, state.hub.notify)
    except StoreError as exc:
        log.error("ingest failed: %s", exc)
        return error(503, f"the store cannot take events now: {exc}", **{"Retry-After": "5"})
    counts = state.counts
    counts["stored"] += report.stored
    counts["duplicates"] += report.duplicates
    counts["rejected"] += len(report.rejected)
    if report.conflicts:
        counts["conflicts"] += report.conflicts
        log.warning("robot %r sent %d event(s) whose seq is stored with another body: the first ones are kept "
                    "(a run id used twice?)", robot, report.conflicts)
    return JSONResponse(report.as_json())


def _limit(value: str | None, default: int | None) -> int | None:
    if value is None or value == "":
        return default
    if not value.isdigit() or not 0 < int(value) <= MAX_LIMIT:
        raise ValueError(f"`limit` must be a whole number from 1 to {MAX_LIMIT}")
    return int(value)


def _seq(value: str | None) -> int:
    if value is None or value == "":
        return -1
    try:
        number = int(value)
    except ValueError:
        raise ValueError("`after` must be a whole number (a seq)") from None
    if not -1 <= number < 2**62:
        raise ValueError("`after` must be a seq from -1")
    return number


def _last_stamp(store: Any, run_id: str, last_seq: int) -> float | None:
    rows = store.events(run_id, last_seq - 1)
    if not rows:
        return None
    try:
        stamp = json.loads(rows[-1][1]).get("stamp")
    except (ValueError, AttributeError, RecursionError):
        return None
    return stamp if isinstance(stamp, (int, float)) and not isinstance(stamp, bool) else None


def _runs(store: Any, robot: str | None, sm_id: str | None, result: str | None, limit: int | None) -> list:
    rows = []
    for row in store.runs(robot=robot, sm_id=sm_id, result=result, limit=limit):
        item = row.as_json()
        if row.finished is None:  # the fleet page marks a running robot that went silent
            item["last_stamp"] = _last_stamp(store, row.run_id, row.last_seq)
        rows.append(item)
    return rows


async def list_runs(request: Request) -> Response:
    query = request.query_params
    filters = {}
    for name in ("robot", "sm_id", "result"):
        value = query.get(name)
        if value is not None and len(value) > MAX_QUERY:
            return error(400, f"`{name}` is longer than {MAX_QUERY} characters")
        filters[name] = value or None
    try:
        limit = _limit(query.get("limit"), 1000)
    except ValueError as exc:
        return error(400, str(exc))
    try:
        rows = await run_in_threadpool(_runs, request.app.state.store, filters["robot"], filters["sm_id"],
                                       filters["result"], limit)
    except StoreError as exc:
        return error(503, str(exc))
    return JSONResponse(rows)


def _run(store: Any, run_id: str) -> dict | None:
    row = store.run(run_id)
    if row is None:
        return None
    item = row.as_json()
    try:
        item["started"] = json.loads(row.started_event)
    except (ValueError, RecursionError):
        item["started"] = {}
    item["gaps"] = [list(gap) for gap in store.gaps(run_id)]
    return item


async def one_run(request: Request) -> Response:
    run_id = request.path_params["run_id"]
    try:
        item = await run_in_threadpool(_run, request.app.state.store, run_id)
    except StoreError as exc:
        return error(503, str(exc))
    if item is None:
        return error(404, "no such run")
    return JSONResponse(item)


async def run_events(request: Request) -> Response:
    run_id = request.path_params["run_id"]
    try:
        after = _seq(request.query_params.get("after"))
        limit = _limit(request.query_params.get("limit"), None)
    except ValueError as exc:
        return error(400, str(exc))
    store = request.app.state.store
    try:
        row = await run_in_threadpool(store.run, run_id)
        if row is None:
            return error(404, "no such run")
        rows = await run_in_threadpool(store.events, run_id, after)
    except StoreError as exc:
        return error(503, str(exc))
    if limit is not None:
        rows = rows[:limit]
    # the bodies are stored JSON objects: joined, not parsed again
    return Response("[" + ",".join(body for _, body in rows) + "]", media_type="application/json")


SSE_HEADERS = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}


async def run_stream(request: Request) -> Response:
    state = request.app.state
    run_id = request.path_params["run_id"]
    store, hub = state.store, state.hub
    try:
        row = await run_in_threadpool(store.run, run_id)
    except StoreError as exc:
        return error(503, str(exc))
    if row is None:
        return error(404, "no such run")
    try:
        sub = hub.subscribe(run_id)
    except TooManyStreams as exc:
        return error(503, f"too many streams: {exc}", **{"Retry-After": "10"})
    sent = Sent(last_event_id(request.headers.get("last-event-id")))
    ping_s = state.options.ping_s

    async def messages() -> AsyncIterator[bytes]:
        with sub:
            yield b"retry: 2000\n\n"
            rows = await run_in_threadpool(store.events, run_id, sent.upto)
            while True:
                chunk = []
                for seq, body in rows:
                    if sent.wanted(seq):
                        sent.mark(seq)
                        chunk.append(frame(body, seq))
                if chunk:
                    yield b"".join(chunk)
                if not await sub.wait(ping_s):
                    yield PING
                    rows = []
                    continue
                wanted = [seq for seq in sub.take() if sent.wanted(seq)]
                rows = await run_in_threadpool(store.events, run_id, min(wanted) - 1) if wanted else []

    return StreamingResponse(messages(), media_type="text/event-stream", headers=SSE_HEADERS)


async def fleet_stream(request: Request) -> Response:
    state = request.app.state
    store, hub = state.store, state.hub
    try:
        sub = hub.subscribe(None)
    except TooManyStreams as exc:
        return error(503, f"too many streams: {exc}", **{"Retry-After": "10"})
    ping_s = state.options.ping_s

    async def messages() -> AsyncIterator[bytes]:
        known: dict[str, tuple] = {}
        with sub:
            yield b"retry: 2000\n\n"
            while True:
                if not await sub.wait(ping_s):
                    yield PING
                    continue
                chunk = []
                for run_id in sorted(sub.take()):
                    row = await run_in_threadpool(store.run, run_id)
                    if row is None:
                        continue
                    item = row.as_json()
                    change = run_change(item, known.get(run_id))
                    if change is None:
                        continue
                    if len(known) > 10_000:
                        known.clear()
                    known[run_id] = key_of(item)
                    chunk.append(frame(dumps({"change": change, "run": item}), event="run"))
                if chunk:
                    yield b"".join(chunk)

    return StreamingResponse(messages(), media_type="text/event-stream", headers=SSE_HEADERS)


# -- login ------------------------------------------------------------------------------------------

LOGIN_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>smdl monitor: sign in</title><link rel="stylesheet" href="/static/login.css"></head>
<body class="smdl-login"><main><h1>smdl monitor</h1>
<form method="post" action="/login" class="smdl-login-form">
<p>This monitor needs its token (the contents of its <code>--token-file</code>).</p>
<p class="smdl-login-error">{problem}</p>
<label for="token">Token</label> <input id="token" name="token" type="password" autocomplete="current-password" autofocus required>
<input type="hidden" name="next" value="{next}">
<button type="submit">Sign in</button>
</form></main></body></html>
"""


def safe_next(value: str | None) -> str:
    """Where to go after signing in: a path of this monitor, never another site."""
    if not value or not value.startswith("/") or value.startswith("//") or "\\" in value or not value.isprintable():
        return "/"
    return value


def _escape(text: str) -> str:
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
            .replace("'", "&#39;"))


def login_page(next_path: str, problem: str = "", status: int = 200) -> HTMLResponse:
    return HTMLResponse(LOGIN_PAGE.format(next=_escape(next_path), problem=_escape(problem)), status_code=status)


async def login(request: Request) -> Response:
    options: MonitorOptions = request.app.state.options
    if request.method == "GET":
        return login_page(safe_next(request.query_params.get("next")))
    body = await read_body(request, 64 * 1024)
    if body is None:
        return error(413, "the form is too large")
    form = parse_qs(body.decode("utf-8", "replace"), max_num_fields=10)
    next_path = safe_next((form.get("next") or ["/"])[0])
    if options.token is None:
        return RedirectResponse(next_path, status_code=303)
    if not token_ok(options.token, (form.get("token") or [""])[0].strip()):
        return login_page(next_path, "That is not this monitor's token.", status=403)
    answer = RedirectResponse(next_path, status_code=303)
    answer.set_cookie(COOKIE, session_value(options.token), httponly=True, samesite="strict",
                      secure=request.url.scheme == "https", path="/")
    return answer


# -- the application --------------------------------------------------------------------------------


def api_routes() -> list[BaseRoute]:
    return [
        Route("/healthz", healthz),
        Route("/login", login, methods=["GET", "POST"]),
        Route("/api/events", post_events, methods=["POST"]),
        Route("/api/runs", list_runs),
        Route("/api/stream", fleet_stream),
        Route("/api/runs/{run_id}", one_run),
        Route("/api/runs/{run_id}/events", run_events),
        Route("/api/runs/{run_id}/stream", run_stream),
    ]


async def _retention(store: Any, options: MonitorOptions) -> None:
    """Prune at start and every hour (``--retention-days``, ``--keep-runs``)."""
    while True:
        try:
            deleted = await run_in_threadpool(store.prune, options.retention_days, options.keep_runs)
            if deleted:
                log.info("retention: deleted %d run(s)", deleted)
        except StoreError as exc:
            log.error("retention failed: %s", exc)
        await asyncio.sleep(3600)


def create_app(store: Any, options: MonitorOptions | None = None) -> Starlette:
    """The monitor over ``store`` (any :class:`~smdl.store.Store`), with ``options``."""
    from smdl.monitor.pages import page_routes, warm_drawings

    options = options if options is not None else MonitorOptions()
    shared = store if isinstance(store, Locked) else Locked(store)
    hub = Hub(options.max_streams)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        hub.bind(asyncio.get_running_loop())
        app.state.warming = warm_drawings(app)  # the --spec-dir machines drawn before a page asks
        tasks = []
        if options.retention_days is not None or options.keep_runs is not None:
            tasks.append(asyncio.create_task(_retention(shared, options)))
        watcher = None
        if options.watch:
            from smdl.monitor.watch import Watcher

            watcher = Watcher(shared, options.watch, options.watch_robot, hub.notify, options.watch_interval_s,
                              err=sys.stderr)
            watcher.start()
        # events other processes store (another monitor on the same PostgreSQL database): the store's
        # LISTEN/NOTIFY thread tells the hub, as this process's ingest does; SQLite's subscribe hears nothing
        subscribe = getattr(shared.inner, "subscribe", None)
        listening = subscribe(lambda run_id, events: hub.notify({run_id: [seq for seq, _ in events]})) \
            if subscribe is not None else None
        try:
            yield
        finally:
            if listening is not None:
                listening.close()
            for task in tasks:
                task.cancel()
            if watcher is not None:
                watcher.stop()

    app = Starlette(routes=[*api_routes(), *page_routes()], lifespan=lifespan)
    app.state.store = shared
    app.state.options = options
    app.state.hub = hub
    app.state.counts = {"stored": 0, "duplicates": 0, "conflicts": 0, "rejected": 0}
    app.add_middleware(Guard, options=options)
    return app
