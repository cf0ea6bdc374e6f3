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
    folder = os.path.dirname(os.path.abspath(path))
    data = text if isinstance(text, bytes) else text.encode(encoding)
    fd, tmp = tempfile.mkstemp(prefix=".smdl-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        try:
            mode = os.stat(path).st_mode & 0o7777
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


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
