"""Import by need: what `smdl validate` loads for each kind of spec (issue 16, cold start).

Each case runs the console script's entry in a fresh interpreter and reads ``sys.modules``
afterwards. A flat TOML spec must not load PyYAML, jinja2, networkx, difflib, click, the
runtime, the generators or the composition session: the cold-start budget (<= 3.5x
``python -c pass``, measured by benchmarks/bench_validate.py) depends on it.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import EXAMPLES

PROBE = """
import json, sys
from smdl.entry import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
sys.stdout.flush()
sys.__stderr__.write("\\n" + json.dumps(sorted(sys.modules)) + "\\n")
"""

HEAVY = (
    "yaml", "jinja2", "networkx", "difflib", "click", "hashlib", "urllib", "pathlib", "jsonschema",
    "smdl.runtime", "smdl.generate.diagram", "smdl.generate.codegen", "smdl.generate.testgen", "smdl.generate.export", "smdl.generate.convert",
    "smdl.language.dialects.yaml", "smdl.compose.resolve", "smdl.compose.references", "smdl.source",
    "smdl.store", "sqlite3",
    "psycopg",  # the PostgreSQL store (smdl-robot[postgres])
    "pygls", "lsprotocol", "smdl.lsp",
    "smdl.monitor", "starlette", "uvicorn", "httpx", "anyio",
)


def loaded(*args, cwd=None) -> set:
    done = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, cwd=cwd, timeout=120)
    return set(json.loads(done.stderr.strip().splitlines()[-1]))


def heavy(modules) -> list:
    return sorted(m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY))


@pytest.mark.parametrize("spec", ["pick_and_place.toml", "dock_and_enter_elevator.toml", "invalid/sm102_no_initial_state.toml"])
def test_flat_toml_spec_loads_nothing_heavy(spec):
    modules = loaded("validate", str(EXAMPLES / spec))
    assert "smdl.validate.pipeline" in modules  # it did validate
    assert heavy(modules) == []


def test_the_installed_command_as_a_user_types_it_imports_nothing_heavy():
    """`smdl validate examples/pick_and_place.toml` from the project root, through the installed
    console script (not the entry called in-process), the modules read from `-X importtime`."""
    script = Path(sys.executable).parent / "smdl"
    if not script.is_file():
        script = Path(shutil.which("smdl") or "")
    if not script.is_file():
        pytest.skip("no installed `smdl` console script beside this interpreter or on PATH")
    root = EXAMPLES.parent
    done = subprocess.run([sys.executable, "-X", "importtime", str(script), "validate", "examples/pick_and_place.toml"],
                          capture_output=True, text=True, cwd=root, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "All checks passed: 1 file checked" in done.stdout + done.stderr
    imported = {line.rsplit("|", 1)[1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")}
    assert "smdl.validate.pipeline" in imported  # it did validate, and importtime saw it
    assert heavy(imported) == []


def test_the_hook_form_on_several_flat_specs_loads_nothing_heavy():
    specs = [str(EXAMPLES / "pick_and_place.toml"), str(EXAMPLES / "dock_and_enter_elevator.toml")]
    assert heavy(loaded("validate", "--specs-only", *specs)) == []


def test_a_misspelt_name_loads_difflib_for_its_did_you_mean(tmp_path):
    spec = tmp_path / "typo.toml"
    spec.write_text((EXAMPLES / "pick_and_place.toml").read_text().replace('"SCAN_TABLE"', '"SCAN_TABEL"', 1))
    assert "difflib" in loaded("validate", str(spec))


def test_yaml_and_composed_specs_load_what_they_need():
    assert "yaml" in loaded("validate", str(EXAMPLES / "yaml" / "pick_bottle.yaml"))
    composed = loaded("validate", str(EXAMPLES / "composition" / "pick_and_place.toml"))
    assert "smdl.compose.resolve" in composed and "yaml" not in composed


LSP = ("pygls", "lsprotocol", "smdl.lsp")


def lsp_modules(modules) -> list:
    return sorted(m for m in modules if any(m == h or m.startswith(h + ".") for h in LSP))


@pytest.mark.parametrize("args", [
    ["--help"], ["rules"], ["rules", "SM101"], ["schema"],
    ["validate", "--format", "json", str(EXAMPLES / "pick_and_place.toml")],
    ["validate", str(EXAMPLES / "composition" / "pick_and_place.toml")],
    ["render", "diagram", "--format", "mermaid", str(EXAMPLES / "pick_and_place.toml")],
])
def test_only_smdl_lsp_imports_pygls(args):
    assert lsp_modules(loaded(*args)) == []


def test_smdl_lsp_help_answers_without_starting_the_server():
    done = subprocess.run([sys.executable, "-m", "smdl", "lsp", "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "language server" in done.stdout


def test_smdl_lsp_without_pygls_says_which_extra_to_install():
    probe = "import sys; sys.modules['pygls'] = None\nfrom smdl.entry import main\nmain(['lsp'])"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert "smdl-robot[lsp]" in done.stderr and "Traceback" not in done.stderr
