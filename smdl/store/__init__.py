"""The run store: runs, their events and their checkpoints, behind one small interface.

:func:`open_store` picks the backend from a URL (``sqlite:`` for the default file in the
user's data folder, ``sqlite:///path/runs.db``, a bare path; ``postgresql://`` or
``postgres://`` for a PostgreSQL database, which needs psycopg: the ``postgres`` extra).
Everything a store answers is computed from the events it holds; ``(run_id, seq)`` is the
key of an event, so ingesting the same events twice stores them once. Standard library
only, but for psycopg in the PostgreSQL backend.
"""

from __future__ import annotations

import os

from smdl.store.base import Checkpoint, IngestReport, RunRow, Store, StoreError, Subscription

__all__ = ["Checkpoint", "IngestReport", "RunRow", "Store", "StoreError", "Subscription", "default_path",
           "is_postgres", "open_store"]

FILE_NAME = "runs.db"


def default_path() -> str:
    """Where ``sqlite:`` keeps its file: ``$XDG_DATA_HOME/smdl/runs.db``, else ``~/.local/share/smdl/runs.db``."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return os.path.join(base, "smdl", FILE_NAME)


def sqlite_path(url: str) -> str:
    """The file a SQLite URL (or a bare path) names; StoreError for a URL no backend takes."""
    if not url:
        raise StoreError("--store needs a URL (sqlite:, sqlite:///path/runs.db) or a file name, not an empty one")
    lowered = url.lower()
    if is_postgres(url):
        raise StoreError(f"--store {url.partition(':')[0]}:...: a PostgreSQL URL names a database, not a file")
    if lowered.startswith("sqlite:"):
        rest = url[len("sqlite:"):]
        if rest in ("", "//", "///"):
            return default_path()
        if rest.startswith("///"):
            return rest[2:]  # sqlite:///abs/path -> /abs/path
        if rest.startswith("//"):
            raise StoreError(f"--store {url!r}: a SQLite URL names a file, as sqlite:///path/runs.db (three slashes)")
        return rest  # sqlite:relative/path
    scheme = url.partition("://")[0]
    if "://" in url and scheme.isidentifier():
        raise StoreError(f"--store {url!r}: no store backend for `{scheme}:` (known: sqlite:, postgresql:, "
                         "a file name)")
    return url


def is_postgres(url: str) -> bool:
    """Whether ``url`` names a PostgreSQL store (``postgresql://`` or ``postgres://``)."""
    return url.lower().startswith(("postgresql:", "postgres:"))


def open_store(url: str | None = None) -> Store:
    """The store ``url`` names (None: the default SQLite file), created on first use."""
    if url is not None and is_postgres(url):
        from smdl.store.postgres import PostgresStore

        return PostgresStore(url)
    from smdl.store.sqlite import SQLiteStore

    return SQLiteStore(sqlite_path(url if url is not None else "sqlite:"))
