"""A throwaway PostgreSQL cluster for the store tests: ``initdb`` + ``pg_ctl`` in a temporary
folder, as a non-root user, on a free loopback port; stopped and removed at the end of the session.

The fixtures skip (with the reason) only when PostgreSQL cannot be had: psycopg or the server
programs missing, or root without a ``postgres`` user to run the server as. A server that is
installed but does not start is an error, with its log.
"""

from __future__ import annotations

import glob
import itertools
import os
import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

import pytest

USER = "smdl"


def server_program(name: str) -> str | None:
    """``initdb``/``pg_ctl`` on PATH, else the newest under /usr/lib/postgresql/*/bin (Debian's place)."""
    found = shutil.which(name)
    if found:
        return found
    candidates = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"),
                        key=lambda path: [int(part) if part.isdigit() else 0 for part in Path(path).parts])
    return candidates[-1] if candidates else None


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Cluster:
    """A running cluster: ``url(name)`` of a database, ``new_database()`` for a fresh one."""

    def __init__(self) -> None:
        self.initdb, self.pg_ctl = server_program("initdb"), server_program("pg_ctl")
        self.prefix: list[str] = []
        self.folder = Path(tempfile.mkdtemp(prefix="smdl-pg-"))
        self.port = free_port()
        self.names = itertools.count()
        if os.geteuid() == 0:  # the server refuses to run as root: as `postgres`, which owns the folder
            import pwd

            owner = pwd.getpwnam("postgres")
            os.chown(self.folder, owner.pw_uid, owner.pw_gid)
            os.chmod(self.folder, 0o700)
            self.prefix = ["runuser", "-u", "postgres", "--"]
        self.data = self.folder / "data"
        self.log = self.folder / "server.log"

    def _call(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run([*self.prefix, *args], capture_output=True, text=True, timeout=120)

    def start(self) -> None:
        done = self._call(str(self.initdb), "-D", str(self.data), "-A", "trust", "-U", USER, "-E", "UTF8",
                          "--no-sync", "--no-instructions")
        if done.returncode != 0:
            raise RuntimeError(f"initdb failed:\n{done.stdout}\n{done.stderr}")
        options = (f"-p {self.port} -k {self.folder} -c listen_addresses=127.0.0.1 -c fsync=off "
                   "-c synchronous_commit=off -c full_page_writes=off -c max_connections=200")
        done = self._call(str(self.pg_ctl), "-D", str(self.data), "-o", options, "-l", str(self.log), "-w", "-t", "60",
                          "start")
        if done.returncode != 0:
            log = self.log.read_text(errors="replace") if self.log.exists() else ""
            raise RuntimeError(f"pg_ctl start failed:\n{done.stdout}\n{done.stderr}\n{log}")

    def stop(self) -> None:
        if (self.data / "postmaster.pid").exists():
            self._call(str(self.pg_ctl), "-D", str(self.data), "-m", "immediate", "-w", "stop")
        shutil.rmtree(self.folder, ignore_errors=True)

    def url(self, database: str = "postgres") -> str:
        return f"postgresql://{USER}@127.0.0.1:{self.port}/{database}"

    def admin(self, sql: str) -> None:
        import psycopg

        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(sql)

    def new_database(self) -> str:
        name = f"t{next(self.names)}"
        self.admin(f"CREATE DATABASE {name}")
        return name

    def drop_database(self, name: str) -> None:
        self.admin(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def why_not() -> str | None:
    """Why no cluster can be had here, or None."""
    try:
        import psycopg  # noqa: F401
    except ImportError:
        return "psycopg is not installed (pip install 'smdl-robot[postgres]')"
    if server_program("initdb") is None or server_program("pg_ctl") is None:
        return "PostgreSQL is not installed (no initdb/pg_ctl on PATH or under /usr/lib/postgresql/*/bin)"
    if os.geteuid() == 0:
        import pwd

        try:
            pwd.getpwnam("postgres")
        except KeyError:
            return "running as root and there is no `postgres` user to run the server as"
        if shutil.which("runuser") is None:
            return "running as root without `runuser` to start the server as the `postgres` user"
    return None


@pytest.fixture(scope="session")
def postgres_cluster():
    """A throwaway cluster for the whole session (skips with the reason when none can be had)."""
    reason = why_not()
    if reason is not None:
        pytest.skip(reason)
    cluster = Cluster()
    try:
        cluster.start()
        yield cluster
    finally:
        cluster.stop()


@pytest.fixture
def postgres_url(postgres_cluster):
    """The URL of a fresh, empty database of the session's cluster (dropped after the test)."""
    name = postgres_cluster.new_database()
    try:
        yield postgres_cluster.url(name)
    finally:
        postgres_cluster.drop_database(name)
