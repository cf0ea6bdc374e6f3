"""The wheel carries the schema and templates: install it in a fresh venv and validate from elsewhere.

The distribution is `smdl-robot` (the name `smdl` on PyPI is another project's); the import package
and the command are `smdl`.
"""

from __future__ import annotations

import os
import subprocess
import sys
import venv

import pytest
import tomli
from conftest import EXAMPLES, ROOT

DISTRIBUTION = "smdl-robot"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    work = tmp_path_factory.mktemp("wheel")
    wheels = work / "dist"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(ROOT)],
        capture_output=True,
        text=True,
    )
    if build.returncode != 0:
        pytest.fail(f"building the wheel failed:\n{build.stdout}\n{build.stderr}")
    (wheel,) = wheels.glob("*.whl")
    env_dir = work / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], capture_output=True, text=True)
    if install.returncode != 0:
        pytest.fail(f"installing the wheel failed:\n{install.stdout}\n{install.stderr}")
    return python, work, wheel


@pytest.mark.slow  # builds and installs a wheel (about 30 s)
def test_distribution_is_smdl_robot_and_installs_the_smdl_package(installed):
    python, work, wheel = installed
    assert wheel.name.startswith("smdl_robot-"), wheel.name
    code = (
        "import importlib.metadata as m, smdl; "
        f"d = m.distribution({DISTRIBUTION!r}); "
        "print(d.metadata['Name'], d.version == smdl.__version__, "
        "sorted(e.name for e in d.entry_points if e.group == 'console_scripts'))"
    )
    out = subprocess.run([str(python), "-c", code], cwd=work, capture_output=True, text=True, check=True).stdout
    assert out.split(None, 1) == [DISTRIBUTION, "True ['smdl']\n"]


def test_pyproject_names_the_distribution_the_docs_install():
    project = tomli.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["name"] == DISTRIBUTION
    readme = (ROOT / "README.md").read_text()
    assert f'pip install "{DISTRIBUTION} @ git+' in readme


@pytest.mark.slow  # builds and installs a wheel (about 30 s)
def test_wheel_contains_schema_and_templates(installed):
    python, work, _ = installed
    code = "from smdl.resources import data_dir; import sys; print(data_dir('schemas')); print(data_dir('templates'))"
    out = subprocess.run([str(python), "-c", code], cwd=work, capture_output=True, text=True, check=True).stdout.split()
    assert all("site-packages" in line for line in out)


@pytest.mark.slow  # builds and installs a wheel (about 30 s)
def test_wheel_contains_the_monitor_pages(installed):
    """The monitor's pages are static files of the package (no CDN, no build step): they ship in the wheel."""
    import zipfile

    _, _, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {path.relative_to(ROOT).as_posix() for path in (ROOT / "smdl" / "monitor" / "static").iterdir()}
    assert {"smdl/monitor/static/monitor.js", "smdl/monitor/static/run.html"} <= shipped
    assert shipped <= names


@pytest.mark.slow  # builds and installs a wheel (about 30 s)
def test_installed_smdl_validates_from_outside_the_source_tree(installed):
    python, work, _ = installed
    smdl = python.parent / "smdl"
    ok = subprocess.run([str(smdl), "validate", str(EXAMPLES / "pick_and_place.toml")], cwd=work, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run(
        [str(smdl), "validate", "--format", "sarif", str(EXAMPLES / "invalid" / "sm101_undefined_target.toml")],
        cwd=work,
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 1 and '"ruleId": "SM101"' in bad.stdout
    schema = subprocess.run([str(smdl), "schema"], cwd=work, capture_output=True, text=True)
    assert schema.returncode == 0 and '"$id"' in schema.stdout
