"""The real ROPOD specs: smdl reports exactly their known defects, at the right lines."""

from __future__ import annotations

import pytest

from smdl.lint import Options, collect

ROPOD = "ropod_experiment_executor/config/experiment_definitions/"

# (code, line) of every finding; from the corpus README's list of real defects.
KNOWN_DEFECTS = {
    "hbrs/nav_dock_undock.toml.c069": [
        ("SM101", 237),  # UNDOCK.done = "GO_HOME"; it names what it cuts off (two states and DONE)
    ],
    "nav_dock_undock.toml": [("SM104", 2), ("SM104", 2)],
    "nav_dock_ride_undock.toml": [("SM103", 178)],
    "nav_dock_undock_hochschulstrasse.toml": [("SM106", 309)],
    "hbrs/nav_dock_undock.toml.c022": [("SM106", 219)],
    "hbrs/elevator_entering.toml.c022": [("SM102", 5)],
    "hbrs/elevator_entering.toml.hbrs-ground-floor": [("SM102", 5)],
    "hbrs/elevator_entering.toml.hbrs-second-floor": [("SM102", 5)],
}


@pytest.fixture(scope="module")
def ropod_results(request):
    from conftest import CORPUS

    if not (CORPUS / "ropod_experiment_executor").is_dir():
        pytest.skip("the shared corpus (../shared/corpus beside the project) is not present in this checkout")
    results, skipped, internal = collect(Options(paths=[str(CORPUS / "ropod_experiment_executor")]))
    assert not internal and not skipped
    import os

    base = str(CORPUS / ROPOD)
    return {os.path.relpath(r.path, base).replace(os.sep, "/"): r for r in results}


def test_all_44_files_load(ropod_results):
    assert len(ropod_results) == 44
    assert all(r.spec is not None for r in ropod_results.values())


def test_exactly_the_known_defects(ropod_results):
    found = {
        name: sorted((d.code, d.line) for d in r.diagnostics) for name, r in ropod_results.items() if r.diagnostics
    }
    assert found == {name: sorted(defects) for name, defects in KNOWN_DEFECTS.items()}


def test_undefined_target_suggests_the_real_state(ropod_results):
    result = ropod_results["hbrs/nav_dock_undock.toml.c069"]
    (undefined,) = [d for d in result.diagnostics if d.code == "SM101"]
    assert "`GO_HOME`" in undefined.message and "did you mean `GO_TO_HOME`" in undefined.message
    assert undefined.key == ("state_descriptions", "UNDOCK", "transitions", "done")


def test_undescribed_states_are_named(ropod_results):
    messages = [d.message for d in ropod_results["nav_dock_undock.toml"].diagnostics]
    assert any("`GET_PATH_PLAN_TO_HOME`" in m for m in messages)
    assert any("`GO_TO_HOME`" in m for m in messages)
