"""Shapes of composed machines the runtime cannot run yet end in one clear line, not a wrong run."""

from __future__ import annotations

import subprocess
import sys

import pytest

NESTED_CONCURRENCE = """sm_id = "cc"
states = ["P"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.P]
initial_state = true
transitions = { ok = "DONE", bad = "FAILED" }

[state_descriptions.P.concurrence]
default_outcome = "bad"

[state_descriptions.P.concurrence.outcome_map.ok]
A = "x"
Q = "inner_ok"

[state_descriptions.P.concurrence.branches.A]
state_module_name = "m"
state_class_name = "C"

[state_descriptions.P.concurrence.branches.Q.concurrence]
default_outcome = "inner_bad"

[state_descriptions.P.concurrence.branches.Q.concurrence.outcome_map.inner_ok]
B = "y"

[state_descriptions.P.concurrence.branches.Q.concurrence.branches.B]
state_module_name = "m"
state_class_name = "C"
"""


def test_a_concurrence_as_a_branch_is_refused_by_the_library(tmp_path):
    import smdl
    from smdl.runtime.tree import NotSupported

    spec = tmp_path / "cc.toml"
    spec.write_text(NESTED_CONCURRENCE)
    with pytest.raises(NotSupported, match="concurrence as its branch `Q`"):
        smdl.load(str(spec))


def test_a_concurrence_as_a_branch_is_refused_by_smdl_run_in_one_line(tmp_path):
    spec = tmp_path / "cc.toml"
    spec.write_text(NESTED_CONCURRENCE)
    done = subprocess.run([sys.executable, "-m", "smdl", "run", str(spec)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("smdl run: error: the concurrence `P` has a concurrence as its branch `Q`")
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
