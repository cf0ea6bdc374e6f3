# pre-commit hooks shipped by smdl. Use them from your .pre-commit-config.yaml:
#   - repo: <the URL of this repository>
#     rev: <a commit SHA of it>
#     hooks:
#       - id: smdl-validate
- id: smdl-validate
  name: smdl validate
  description: Check state machine specs (schema, names, graph) with smdl.
  # --specs-only: TOML files that are not specs (rustfmt.toml, .cargo/config.toml,
  # book.toml, ...) are skipped instead of failing; a file with any top-level key of
  # the language (`sm_id`, `states`, `outcomes`, `state_descriptions`) is checked.
  entry: smdl validate --specs-only
  language: python
  # Spec files: *.toml and site variants such as nav.toml.c022. The TOML files every
  # Python project has are left out up front (they would be skipped anyway).
  files: '\.toml(\.[A-Za-z0-9_-]+)?$'
  exclude: '(^|/)(pyproject|poetry|Cargo|ruff|\.?ruff|mypy|pytest|setup|taplo|\.taplo|uv|pdm|hatch|tox|rye)\.toml$'
  require_serial: false
