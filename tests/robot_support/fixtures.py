"""Put the ROS stubs and the real corpus code on the path for one test, then take them away.

In-process: :func:`ros_session`, a context manager (test files wrap it in a fixture). For a
subprocess (``smdl run``): :func:`robot_paths` gives the folders for ``--path`` and
:func:`robot_env` the environment that configures the fake world.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

STUBS = Path(__file__).resolve().parent / "stubs"
SHARED = Path(__file__).resolve().parents[2].parent / "shared"
CODE = SHARED / "corpus" / "code"
SPECS = SHARED / "corpus" / "ropod_experiment_executor" / "config" / "experiment_definitions"
MAS_SPECS = SHARED / "corpus" / "mas_domestic_robotics"
SKIP_REASON = "the shared corpus (../shared/corpus/code beside the project) is not present in this checkout"


def require_corpus() -> Path:
    """The corpus code folder; skips the calling test when it is absent."""
    if not (CODE / "executive_smach" / "smach").is_dir():
        pytest.skip(SKIP_REASON)
    return CODE


def corpus_roots(code: Path = CODE) -> list[Path]:
    """The import roots of the real code: SMACH, ROPOD's and mas' ``ros/src`` folders."""
    roots = [code / "executive_smach"]
    roots += sorted(path for path in code.glob("*/ros/src") if path.is_dir())
    roots += sorted(path for path in code.glob("mas_domestic_robotics/**/ros/src") if path.is_dir())
    return roots


def robot_paths() -> list[str]:
    """``--path`` folders for a subprocess: the stubs first, then the real code."""
    return [str(STUBS), *(str(root) for root in corpus_roots())]


def robot_env(clock: str = "fast", silent: Iterable[str] = (), fail: Iterable[str] = ()) -> dict[str, str]:
    """The environment of a subprocess whose fake world has this clock, silent servers and failures."""
    env = dict(os.environ)
    env.update({"FAKEROS_CLOCK": clock, "FAKEROS_SILENT": ",".join(silent), "FAKEROS_FAIL": ",".join(fail)})
    return env


def _ours(module, folders: tuple[str, ...]) -> bool:
    origin = getattr(module, "__file__", None) or ""
    if origin.startswith(folders):
        return True
    locations = getattr(getattr(module, "__spec__", None), "submodule_search_locations", None) or []
    return any(str(location).startswith(folders) for location in locations)


@contextlib.contextmanager
def ros_session(clock: str = "fast", silent: Iterable[str] = (), fail: Iterable[str] = ()) -> Iterator:
    """A fresh fake world (``fakeros.world``) with the stubs and the real code importable.

    Afterwards every module imported from those folders is forgotten, and ``sys.path``,
    ``time.time`` and the environment are as before, so sessions never see each other.
    """
    require_corpus()
    folders = robot_paths()
    saved_path, saved_time = list(sys.path), time.time
    saved_env = {key: os.environ.get(key) for key in ("FAKEROS_CLOCK", "FAKEROS_SILENT", "FAKEROS_FAIL")}
    os.environ.update({"FAKEROS_CLOCK": clock, "FAKEROS_SILENT": ",".join(silent), "FAKEROS_FAIL": ",".join(fail)})
    sys.path[:0] = folders
    try:
        import fakeros

        yield fakeros.world
    finally:
        time.time = saved_time
        sys.path[:] = saved_path
        for key, value in saved_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        prefixes = tuple(folders)
        for name, module in list(sys.modules.items()):
            if module is not None and _ours(module, prefixes):
                del sys.modules[name]

