"""Golden files of `smdl convert` and `smdl export scxml` for the YAML examples (SMDL_UPDATE_GOLDEN=1 rewrites them)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from smdl.generate.convert import convert_file
from smdl.generate.export.scxml import to_scxml
from smdl.validate.parent import validate_file

ROOT = Path(__file__).parents[1]
GOLDEN = Path(__file__).parent / "golden"
UPDATE = os.environ.get("SMDL_UPDATE_GOLDEN") == "1"
YAML = ROOT / "examples" / "yaml"
PARENT = str(YAML / "pick_bottle.yaml")


def compare(name, text):
    path = GOLDEN / name
    if UPDATE:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    assert path.exists(), f"missing golden file {name}; run with SMDL_UPDATE_GOLDEN=1"
    assert text == path.read_text(encoding="utf-8"), f"{name} differs; rerun with SMDL_UPDATE_GOLDEN=1 if intended"


@pytest.mark.parametrize("stem, parent", [("pick_bottle", None), ("pick_bottle_lucy", PARENT)])
def test_convert_golden(stem, parent):
    text, _ = convert_file(str(YAML / f"{stem}.yaml"), parent)
    compare(f"convert/{stem}.toml", text)


@pytest.mark.parametrize("stem, parent", [("pick_bottle", None), ("pick_bottle_lucy", PARENT)])
def test_scxml_golden(stem, parent):
    result = validate_file(str(YAML / f"{stem}.yaml"), parent)
    compare(f"scxml/{stem}.scxml", to_scxml(result.spec, f"{stem}.yaml"))
