"""Golden files: one helper for every test that compares an output with a file under tests/golden.

``SMDL_UPDATE_GOLDEN=1 pytest ...`` rewrites the golden files the selected tests compare against
instead of failing; review the diff with ``git diff tests/golden`` before committing it. Files are
compared byte for byte (read and written with ``newline=""``, UTF-8).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent / "golden"
UPDATE_SWITCH = "SMDL_UPDATE_GOLDEN"


def updating() -> bool:
    """Whether this run rewrites golden files (``SMDL_UPDATE_GOLDEN=1``)."""
    return os.environ.get(UPDATE_SWITCH) == "1"


def _hint(name) -> str:
    return f"golden file {name}: rerun with {UPDATE_SWITCH}=1 to rewrite it if the change is intended"


def read(name) -> str:
    """The text of the golden file ``tests/golden/NAME``, exactly as stored."""
    with open(GOLDEN / name, encoding="utf-8", newline="") as stream:
        return stream.read()


def compare(name, text: str) -> None:
    """Assert that ``tests/golden/NAME`` holds exactly ``text`` (rewrite it first when updating)."""
    path = GOLDEN / name
    if updating():
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", encoding="utf-8", newline="") as stream:
            stream.write(text)
    assert path.is_file(), f"missing {_hint(name)}"
    assert text == read(name), f"differs from {_hint(name)}"


def compare_folder(name, files: dict) -> None:
    """Assert that the folder ``tests/golden/NAME`` holds exactly ``files`` (file name -> text)."""
    folder = GOLDEN / name
    if updating():
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        for file_name, text in files.items():
            with open(folder / file_name, "w", encoding="utf-8", newline="") as stream:
                stream.write(text)
    assert folder.is_dir(), f"missing {_hint(name)}"
    assert sorted(p.name for p in folder.iterdir()) == sorted(files), f"other files than in {_hint(name)}"
    for file_name, text in files.items():
        assert text == read(Path(name) / file_name), f"differs from {_hint(Path(name) / file_name)}"
