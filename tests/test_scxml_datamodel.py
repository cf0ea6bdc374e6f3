"""`smdl export scxml` writes the root machine's `[parameters]` as `<datamodel>`: one `<data>` per
parameter, ids that are ECMAScript names, values as ECMAScript literals; nested machines'
parameters are bound into `<param>` values instead."""

from __future__ import annotations

import datetime
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner
from scxml_drive import load, unescape

from smdl.cli import cli
from smdl.generate.export.scxml import to_scxml
from smdl.generate.export.scxml_data import data_id
from smdl.generate.export.scxml_text import ExportError
from smdl.validate.pipeline import validate_path, validate_text

pytest.importorskip("statemachine.io", reason="python-statemachine 3 (a test dependency) is not installed")

COMPOSITION = Path(__file__).parents[1] / "examples" / "composition"
NS = "{http://www.w3.org/2005/07/scxml}"


def spec_of(text):
    result = validate_text(text, "p.toml")
    assert result.spec is not None and not result.errors, result.diagnostics
    return result.spec


def data(text):
    root = ET.fromstring(text.encode("utf-8"))
    models = root.findall(f"{NS}datamodel")
    assert len(models) <= 1 and (not models or root[0] is models[0])  # once, before the states
    return [(d.get("id"), d.get("expr")) for d in root.iter(f"{NS}data")]


MACHINE = """\
sm_id = "p"
states = ["S"]
outcomes = ["DONE"]

[parameters]
{parameters}

[state_descriptions.S]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = {{ ok = "DONE" }}
"""

VALUES = """\
text = "a \\"quoted\\" </data> & é"
count = 3
big = 9007199254740993
ratio = 2.5
flag = true
off = false
names = ["a", 1, [true]]
table = { "k k" = { x = 1.5 }, y = [] }
up = inf
down = -inf
odd = nan
day = 2024-05-01
moment = 2024-05-01T10:20:30Z
local = 2024-05-01T10:20:30
clock = 10:20:30
"""


def test_every_value_is_an_ecmascript_literal():
    """JSON is ECMAScript; with `Infinity` and `NaN` (which Python's json reads too); dates are ISO strings."""
    spec = spec_of(MACHINE.format(parameters=VALUES))
    written = dict(data(to_scxml(spec)))
    assert list(written) == list(spec.parameters)
    for name, value in spec.parameters.items():
        read = json.loads(written[name])
        if isinstance(value, (datetime.date, datetime.time)):
            assert read == value.isoformat()
        elif isinstance(value, float) and math.isnan(value):
            assert math.isnan(read) and written[name] == "NaN"
        else:
            assert read == value and type(read) is type(value)
    assert written["up"] == "Infinity" and written["down"] == "-Infinity" and written["flag"] == "true"
    assert written["moment"] == '"2024-05-01T10:20:30+00:00"'


def test_python_statemachine_reads_the_datamodel(tmp_path):
    """python-statemachine evaluates `expr` as a Python subset: strings, numbers, arrays and objects
    come through (it does not know ECMAScript's `true` or `Infinity`)."""
    spec = spec_of(MACHINE.format(parameters='surface = "table"\nretries = 3\nratio = 0.5\nnames = ["a", 2]\n'
                                              'table = { k = [1, "x"] }'))
    model = load(to_scxml(spec), tmp_path).model
    assert (model.surface, model.retries, model.ratio, model.names, model.table) == ("table", 3, 0.5, ["a", 2], {"k": [1, "x"]})


def test_the_datamodel_comes_first_and_only_for_the_root():
    scan = to_scxml(validate_path(str(COMPOSITION / "scan.toml")).spec, "scan.toml")
    assert scan.splitlines()[2].startswith("<scxml ") and scan.splitlines()[3:6] == [
        "  <datamodel>", '    <data id="object_class" expr="&quot;cup&quot;"/>', "  </datamodel>"]
    nested = to_scxml(validate_path(str(COMPOSITION / "pick_and_place.toml")).spec)
    assert "<datamodel>" not in nested  # pick.toml's parameters are bound: `number_of_retries` is 5 here
    root = ET.fromstring(nested.encode("utf-8"))
    grasp = root.find(f".//{NS}state[@id='PICK.GRASP']/{NS}invoke")
    assert {p.get("name"): p.get("expr") for p in grasp.findall(f"{NS}param")} == {
        "picking_surface_prefix": '"table"', "number_of_retries": "5"}


def test_a_composed_root_has_its_datamodel(tmp_path):
    spec = spec_of("""\
sm_id = "c"
states = ["P"]
outcomes = ["DONE"]

[parameters]
speed = 0.5

[state_descriptions.P]
initial_state = true
transitions = { ok = "DONE" }

[state_descriptions.P.machine]
states = ["S"]
outcomes = ["ok"]

[state_descriptions.P.machine.state_descriptions.S]
state_module_name = "m"
state_class_name = "C"
initial_state = true
transitions = { done = "ok" }
arguments = { speed = { param = "speed" } }
""")
    text = to_scxml(spec)
    assert data(text) == [("speed", "0.5")]
    machine = load(text, tmp_path)
    assert machine.model.speed == 0.5
    machine.send("outcome.done")
    assert [s.id for s in machine.configuration] == ["DONE"]


def test_no_parameters_no_datamodel():
    for parameters in ("", "# none"):
        text = MACHINE.format(parameters=parameters)
        assert "<datamodel>" not in to_scxml(spec_of(text))
    assert "<datamodel>" not in to_scxml(spec_of(MACHINE.format(parameters="").replace("[parameters]\n", "")))


@pytest.mark.parametrize("name", ["a-b", "1st", "x y", "_x1", "-", "é", "a.b", "$", "class"])
def test_data_ids_are_ecmascript_names_one_to_one(name):
    variable = data_id(name)
    assert variable.isidentifier() and unescape(variable) == name


def test_hostile_parameter_names_stay_apart():
    spec = spec_of(MACHINE.format(parameters='"a-b" = 1\na_x002D_b = 2\n"a b" = 3\n"</data>" = "<x>"'))
    text = to_scxml(spec)
    ids = [i for i, _ in data(text)]
    assert len(set(ids)) == 4 and ids[0] == "a_x002D_b" and ids[1] == "a_x005F_x002D_b"


def test_a_parameter_that_meets_a_root_id_is_refused(tmp_path):
    source = tmp_path / "p.toml"
    source.write_text(MACHINE.format(parameters='DONE = 1'), encoding="utf-8")
    with pytest.raises(ExportError):
        to_scxml(validate_path(str(source)).spec)
    out = tmp_path / "p.scxml"
    done = CliRunner().invoke(cli, ["export", "scxml", str(source), "-o", str(out)])
    assert done.exit_code == 2 and not out.exists()
    assert done.stderr.splitlines()[-1:] == ["smdl: parameter `DONE` and state or outcome `DONE` would share the SCXML id `DONE`; "
                                             "rename one of them"]
