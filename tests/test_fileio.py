"""Writing many files at once: each atomically, synced once per folder, nothing half-done on failure."""

from __future__ import annotations

import os
import stat

import pytest

from smdl.fileio import write_atomic_all


def leftovers(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(".smdl-")]


def test_every_file_gets_its_text_and_an_existing_file_keeps_its_mode(tmp_path):
    (tmp_path / "a").mkdir()
    kept = tmp_path / "a" / "x.py"
    kept.write_text("old", encoding="utf-8")
    os.chmod(kept, 0o640)
    write_atomic_all([(kept, "new ü"), (tmp_path / "a" / "y.py", b"\x00bytes"), (tmp_path / "z.py", "top\r\n")])
    assert kept.read_text(encoding="utf-8") == "new ü"
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640
    assert (tmp_path / "a" / "y.py").read_bytes() == b"\x00bytes"
    assert (tmp_path / "z.py").read_bytes() == b"top\r\n"
    assert not leftovers(tmp_path) and not leftovers(tmp_path / "a")


def test_a_failure_while_writing_leaves_the_folder_as_it_was(tmp_path):
    first = tmp_path / "first.py"
    first.write_text("old", encoding="utf-8")
    with pytest.raises(UnicodeEncodeError):
        write_atomic_all([(first, "new"), (tmp_path / "second.py", "\ud800")])  # a lone surrogate cannot be UTF-8
    assert first.read_text(encoding="utf-8") == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["first.py"]


def test_one_sync_for_the_data_and_one_for_the_folder(tmp_path, monkeypatch):
    calls = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd))[1])
    if hasattr(os, "sync"):
        real_sync = os.sync
        monkeypatch.setattr(os, "sync", lambda: (calls.append("sync"), real_sync())[1])
    write_atomic_all([(tmp_path / f"f{i}.py", f"{i}") for i in range(25)])
    assert sorted(calls) == (["fsync", "sync"] if hasattr(os, "sync") else ["fsync"] * 26)
    assert [(tmp_path / f"f{i}.py").read_text(encoding="utf-8") for i in range(25)] == [str(i) for i in range(25)]
