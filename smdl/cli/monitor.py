"""``smdl monitor``: serve the API, the live streams and the pages over a run store."""

from __future__ import annotations

import ipaddress
import os
import socket
import stat
import sys

import click

from smdl import exit_codes
from smdl.cli import CONTEXT

LOOPBACK_NAMES = ("localhost", "localhost.localdomain", "ip6-localhost")


def fail(message: str):
    click.echo(f"smdl monitor: {message}", err=True)
    sys.exit(exit_codes.USAGE)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or a name) is this machine's loopback only."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def read_token(path: str) -> str:
    """The token in ``path`` (its first line, stripped), or exit 2 saying why not."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(64 * 1024 + 1)
            mode = os.fstat(handle.fileno()).st_mode
    except OSError as exc:
        fail(f"--token-file {path!r}: cannot read it ({exc.strerror or exc})")
    if len(data) > 64 * 1024:
        fail(f"--token-file {path!r}: a token file holds one line, not {len(data)}+ bytes")
    try:
        lines = data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        fail(f"--token-file {path!r} is not UTF-8 text")
    token = lines[0].strip() if lines else ""
    if not token:
        fail(f"--token-file {path!r} is empty: write a long random token in it "
             "(python3 -c 'import secrets; print(secrets.token_urlsafe(32))')")
    if not token.isprintable() or " " in token:
        fail(f"--token-file {path!r}: the token must be printable and hold no space")
    if len(token) < 16:
        click.echo(f"smdl monitor: warning: the token in {path!r} is short ({len(token)} characters); "
                   "use 32 random characters or more", err=True)
    if stat.S_IMODE(mode) & 0o077:
        click.echo(f"smdl monitor: warning: {path!r} can be read by other users (chmod 600 it)", err=True)
    return token


def listen(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port`` (port 0: a free one), or exit 2."""
    try:
        infos = socket.getaddrinfo(host.strip("[]"), port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        fail(f"--host {host!r}: cannot resolve it ({exc.strerror or exc})")
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(512)
    except OSError as exc:
        sock.close()
        fail(f"cannot listen on {host}:{port} ({exc.strerror or exc})")
    sock.set_inheritable(True)
    return sock


@click.command(context_settings=CONTEXT)
@click.option("--store", "url", metavar="URL", default="sqlite:", show_default=True,
              help="The run store: sqlite: (the default file in the user's data folder), sqlite:///path/runs.db, "
                   "a file name, or postgresql://user@host/db.")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="The address to listen on. Any address but loopback needs --token-file.")
@click.option("--port", type=click.IntRange(0, 65535), default=8765, show_default=True,
              help="The port to listen on (0: a free one, printed at start).")
@click.option("--token-file", metavar="FILE", envvar="SMDL_TOKEN_FILE",
              help="A file holding the token that robots (Authorization: Bearer) and browsers (asked once) must "
                   "give. Also read from SMDL_TOKEN_FILE.")
@click.option("--watch", "watch", multiple=True, metavar="PATH",
              help="Tail events files as they are written: a file, or a folder's *.jsonl files, new ones "
                   "included (repeatable).")
@click.option("--watch-robot", metavar="NAME",
              help="The robot runs of watched files are stored under when the store does not know them yet "
                   "(default: the host name).")
@click.option("--retention-days", type=click.FloatRange(min=0, min_open=True), metavar="DAYS",
              help="Delete finished runs older than DAYS, at start and every hour.")
@click.option("--keep-runs", type=click.IntRange(min=0), metavar="K",
              help="With retention: always keep the newest K runs of each robot and machine.")
@click.option("--spec-dir", "spec_dirs", multiple=True, metavar="DIR",
              help="Folders of spec files: a run's diagram is drawn from the spec whose sha256 it recorded "
                   "(repeatable).")
@click.option("--max-body", type=click.IntRange(min=1024), default=8 * 1024 * 1024, show_default=True,
              metavar="BYTES", help="The largest POST /api/events body taken (larger: 413).")
@click.option("--max-streams", type=click.IntRange(min=1), default=200, show_default=True, metavar="N",
              help="Live streams (open pages) served at once.")
def monitor(url, host, port, token_file, watch, watch_robot, retention_days, keep_runs, spec_dirs, max_body,
            max_streams):
    """Serve the live page and the HTTP API of a run store.

    Robots send their events with `smdl run SPEC --monitor http://HOST:PORT`; browsers
    open http://HOST:PORT/. Loopback only unless --host names another address, which
    needs --token-file. Stop it with Ctrl-C.

    Exit codes: 0 stopped, 2 usage error (a missing extra, a bad option, a store that
    cannot be opened, a port in use).
    """
    from smdl.monitor import INSTALL, missing

    absent = missing()
    if absent:
        fail(f"needs {', '.join(absent)}, which are not installed: {INSTALL}")
    loopback = is_loopback(host)
    if not loopback and token_file is None:
        fail(f"--host {host} listens beyond this machine, so it needs --token-file FILE (the token robots and "
             "browsers must give); without one only a loopback address (127.0.0.1, the default) is served")
    if keep_runs is not None and retention_days is None:
        fail("--keep-runs applies with --retention-days DAYS (what is kept whatever its age)")
    for folder in spec_dirs:
        if not os.path.isdir(folder):
            fail(f"--spec-dir {folder!r} is not a folder")
    for path in watch:
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.exists(path) and not os.path.isdir(parent):
            fail(f"--watch {path!r}: neither it nor its folder exists")
    token = read_token(token_file) if token_file is not None else None

    from smdl.cli.run_store import default_robot
    from smdl.monitor.options import MonitorOptions
    from smdl.store import StoreError, open_store

    hosts = None
    if loopback and token is None:  # no token: answer only to loopback names (DNS rebinding)
        hosts = (*LOOPBACK_NAMES, "127.0.0.1", "::1", host.strip("[]").lower())
    options = MonitorOptions(token=token, max_body=max_body, max_streams=max_streams, spec_dirs=tuple(spec_dirs),
                             watch=tuple(watch), watch_robot=watch_robot or default_robot(),
                             retention_days=retention_days, keep_runs=keep_runs, allowed_hosts=hosts)
    try:
        store = open_store(url)
    except StoreError as exc:
        fail(str(exc))
    sock = listen(host, port)
    serve(store, options, sock)


def serve(store, options, sock: socket.socket) -> None:
    import logging

    import uvicorn

    from smdl.monitor.app import create_app

    logging.basicConfig(level=logging.INFO, format="smdl monitor: %(message)s", stream=sys.stderr)
    logging.getLogger("uvicorn.access").setLevel(logging.WARNING)
    bound_host, bound_port = sock.getsockname()[:2]
    shown = f"[{bound_host}]" if ":" in bound_host else bound_host
    app = create_app(store, options)
    config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=2, lifespan="on",
                            access_log=False, log_config=None)
    server = uvicorn.Server(config)
    click.echo(f"smdl monitor: serving http://{shown}:{bound_port}/ (store: {store.kind}"
               f"{', token required' if options.token else ''})", err=True)
    sys.stderr.flush()
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
        store.close()
