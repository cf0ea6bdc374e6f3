"""Writing generated files without ever leaving a half-written one behind."""

from __future__ import annotations

import os
import tempfile


def write_atomic(path, text: str | bytes, encoding: str = "utf-8") -> None:
    """Write ``text`` (or bytes, as they are) to ``path`` through a temporary file in the same folder and a rename.

    Readers see the old file or the new one, never a mix; a failure leaves the old
    file untouched. The file mode of an existing file is kept. The temporary name is
    short (``.smdl-XXXXXXXX.tmp``), not derived from ``path``, so that any name the
    file system allows for ``path`` (up to 255 bytes) can be written.
    """
    path = os.fspath(path)
    tmp = _temporary(path, text if isinstance(text, bytes) else text.encode(encoding), sync=True)
    _replace(tmp, path)


def write_atomic_all(files, encoding: str = "utf-8") -> None:
    """Write many ``(path, text)`` at once, each as :func:`write_atomic` would, with one sync per folder.

    Per folder: every temporary file is written, the data is synced to disk once, the
    temporary files are renamed over their paths and the folder is synced once, so that
    after a crash each file is its old or its new text. A failure while writing the
    temporary files of a folder removes them all and leaves that folder untouched.
    """
    folders: dict = {}
    for path, text in files:
        path = os.fspath(path)
        folders.setdefault(os.path.dirname(os.path.abspath(path)), []).append((path, text))
    for folder, items in folders.items():
        written: list = []
        try:
            for path, text in items:
                data = text if isinstance(text, bytes) else text.encode(encoding)
                written.append((_temporary(path, data, sync=not hasattr(os, "sync")), path))
            if hasattr(os, "sync"):
                os.sync()  # one call makes every temporary file's data durable
        except BaseException:
            for tmp, _ in written:
                _unlink(tmp)
            raise
        for index, (tmp, path) in enumerate(written):
            try:
                _replace(tmp, path)
            except BaseException:
                for rest, _ in written[index + 1:]:
                    _unlink(rest)
                raise
        _sync_folder(folder)


def _temporary(path: str, data: bytes, sync: bool) -> str:
    """A temporary file beside ``path`` holding ``data``, with the mode ``path`` has (or would get)."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".smdl-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            if sync:
                os.fsync(handle.fileno())
        try:
            mode = os.stat(path).st_mode & 0o7777
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
    except BaseException:
        _unlink(tmp)
        raise
    return tmp


def _replace(tmp: str, path: str) -> None:
    try:
        os.replace(tmp, path)
    except BaseException:
        _unlink(tmp)
        raise


def _unlink(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass


def _sync_folder(folder: str) -> None:
    """Make the renames in ``folder`` durable (where a folder can be opened: not on Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # a file system that cannot sync a folder: the renames are still atomic
    finally:
        os.close(fd)


def same_file(output, inputs) -> str | None:
    """The first of ``inputs`` that ``output`` would overwrite (same file, links followed), else None.

    Commands refuse such an output: writing a diagram or an executor over the spec it
    came from would destroy the user's source.
    """
    output = os.fspath(output)
    for source in inputs:
        source = os.fspath(source)
        if source == "-" or output == "-":
            continue
        try:
            if os.path.samefile(output, source):
                return source
        except OSError:
            # The output does not exist yet (nothing to overwrite) or cannot be examined.
            if os.path.realpath(output) == os.path.realpath(source):
                return source
    return None
