"""The monitor's pages (fleet, run, statistics), their static files, and the two routes that
draw for them: a run's diagram and a machine's statistics.

The pages are static HTML files of the package: every robot-supplied text reaches the page
as JSON and is written with ``textContent`` by the page's script (``static/monitor.js``),
never as markup, under a strict Content-Security-Policy. So nothing here formats a name
into HTML.
"""

from __future__ import annotations

import logging
import os
import threading
from typing import Any
from urllib.parse import quote

from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from smdl.store.base import StoreError

log = logging.getLogger("smdl.monitor")

STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")

# No inline script or style and no other origin: the pages work without internet and never
# run a text a robot sent. They need no data: or blob: URLs, so none are allowed.
CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self'; connect-src 'self'; "
       "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'")
HEADERS = {"Content-Security-Policy": CSP, "X-Content-Type-Options": "nosniff", "Referrer-Policy": "no-referrer",
           "Cache-Control": "no-cache"}


def page_routes() -> list:
    """The routes of the pages, their files and the diagram and statistics API."""
    return [
        Route("/", page("fleet.html"), methods=["GET"]),
        Route("/runs/{run_id:path}", page("run.html", preload=diagram_url), methods=["GET"]),
        Route("/machines/{sm_id:path}", page("machine.html"), methods=["GET"]),
        Mount("/static", app=Static(directory=STATIC), name="static"),
        Route("/api/runs/{run_id}/diagram.svg", diagram, methods=["GET"]),
        Route("/api/machines/{sm_id}/stats", stats, methods=["GET"]),
    ]


class Static(StaticFiles):
    """The package's static files, with the pages' security headers."""

    def file_response(self, *args: Any, **kwargs: Any) -> Response:
        response = super().file_response(*args, **kwargs)
        response.headers.update(HEADERS)
        return response


def page(name: str, preload: Any = None):
    """The route of a page; ``preload(request)``: a URL the page's script will fetch, which the
    browser is told of with the page (``Link: rel=preload``) so it asks for it at once."""
    path = os.path.join(STATIC, name)

    async def endpoint(request: Request) -> Response:
        headers = HEADERS
        if preload is not None:
            headers = {**HEADERS, "Link": f"<{preload(request)}>; rel=preload; as=fetch; crossorigin=anonymous"}
        return FileResponse(path, media_type="text/html; charset=utf-8", headers=headers)

    return endpoint


def diagram_url(request: Request) -> str:
    """The URL the run page's script asks for its diagram: the run id quoted as ``encodeURIComponent`` does."""
    return "/api/runs/" + quote(request.path_params["run_id"], safe="!'()*~") + "/diagram.svg"


def _error(status: int, message: str, **more: Any) -> JSONResponse:
    return JSONResponse({"error": message, **more}, status_code=status, headers=HEADERS)


def spec_index(app: Any):
    """The app's index of ``--spec-dir`` files (made on first use; None without folders)."""
    from smdl.monitor.diagram import SpecIndex

    state = app.state
    index = getattr(state, "spec_index", None)
    if index is None:
        folders = getattr(getattr(state, "options", None), "spec_dirs", ()) or ()
        index = state.spec_index = SpecIndex(folders) if folders else False
    return index or None


def drawings(app: Any):
    """The app's cache of drawn diagrams."""
    from smdl.monitor.diagram import Drawings

    cache = getattr(app.state, "drawings", None)
    if cache is None:
        cache = app.state.drawings = Drawings()
    return cache


async def diagram(request: Request) -> Response:
    """``GET /api/runs/{run_id}/diagram.svg?open=PICK``: the run's machine as SVG, or why not (JSON)."""
    from smdl.monitor.diagram import draw_run, parse_opened

    store = request.app.state.store
    try:
        row = await run_in_threadpool(store.run, request.path_params["run_id"])
    except StoreError as exc:
        return _error(503, str(exc))
    if row is None:
        return _error(404, "no such run")
    opened = parse_opened(request.query_params.get("open"))
    drawing = await run_in_threadpool(draw_run, row, spec_index(request.app), opened, drawings(request.app))
    if drawing.svg is None:
        return _error(422, drawing.problem, diagnostics=list(drawing.diagnostics))
    headers = {**HEADERS, "X-Smdl-Drawn-From": drawing.source, "ETag": drawing.etag}
    if drawing.etag and drawing.etag in request.headers.get("if-none-match", ""):
        return Response(status_code=304, headers=headers)
    return Response(drawing.svg, media_type="image/svg+xml", headers=headers)


def warm_drawings(app: Any) -> threading.Thread | None:
    """Draw the ``--spec-dir`` machines in a background thread at start (None without folders)."""
    index = spec_index(app)
    if index is None:
        return None
    cache = drawings(app)  # made here, in the loop's thread, so the pages share it

    def work() -> None:
        from smdl.monitor.diagram import warm

        try:
            log.debug("drew %d machine(s) of --spec-dir ahead of their pages", warm(index, cache))
        except Exception as exc:  # noqa: BLE001 - a page draws what this could not, and says why
            log.debug("drawing the --spec-dir machines ahead failed: %s", exc)

    thread = threading.Thread(target=work, name="smdl-monitor-warm", daemon=True)
    thread.start()
    return thread


async def stats(request: Request) -> Response:
    """``GET /api/machines/{sm_id}/stats``: per state entries, outcomes, durations; per transition times taken."""
    from smdl.store.stats import machine_stats

    store = request.app.state.store
    sm_id = request.path_params["sm_id"]
    try:
        rows = await run_in_threadpool(store.runs, None, sm_id)
        if not rows:
            return _error(404, "no stored run of this machine")
        figures = await run_in_threadpool(machine_stats, store, sm_id, None, rows)
    except StoreError as exc:
        return _error(503, str(exc))
    return JSONResponse({**figures.as_json(), "run_id": rows[0].run_id}, headers=HEADERS)
