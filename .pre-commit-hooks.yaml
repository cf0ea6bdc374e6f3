# pre-commit hooks shipped by smdl. Use them from your .pre-commit-config.yaml:
#   - repo: <this repository>
#     rev: <a tag>
#     hooks:
#       - id: smdl-validate
- id: smdl-validate
  name: smdl validate
  description: Check state machine specs (schema, names, graph) with smdl.
  entry: smdl validate
  language: python
  # Spec files: *.toml and site variants such as nav.toml.c022, but not the TOML
  # files every Python project has (pyproject.toml, ruff.toml, ...).
  files: '\.toml(\.[A-Za-z0-9_-]+)?$'
  exclude: '(^|/)(pyproject|poetry|Cargo|ruff|\.?ruff|mypy|pytest|setup|taplo|\.taplo|uv|pdm|hatch|tox|rye)\.toml$'
  require_serial: false
