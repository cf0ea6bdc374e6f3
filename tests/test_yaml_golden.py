"""Golden files of `smdl convert` and `smdl export scxml` for the YAML examples (SMDL_UPDATE_GOLDEN=1 rewrites them)."""

from __future__ import annotations

from pathlib import Path

import pytest
from golden_support import compare

from smdl.generate.convert import convert_file
from smdl.generate.export.scxml import to_scxml
from smdl.validate.parent import validate_file

ROOT = Path(__file__).parents[1]
YAML = ROOT / "examples" / "yaml"
PARENT = str(YAML / "pick_bottle.yaml")


@pytest.mark.parametrize("stem, parent", [("pick_bottle", None), ("pick_bottle_lucy", PARENT)])
def test_convert_golden(stem, parent):
    text, _ = convert_file(str(YAML / f"{stem}.yaml"), parent)
    compare(f"convert/{stem}.toml", text)


@pytest.mark.parametrize("stem, parent", [("pick_bottle", None), ("pick_bottle_lucy", PARENT)])
def test_scxml_golden(stem, parent):
    result = validate_file(str(YAML / f"{stem}.yaml"), parent)
    compare(f"scxml/{stem}.scxml", to_scxml(result.spec, f"{stem}.yaml"))
