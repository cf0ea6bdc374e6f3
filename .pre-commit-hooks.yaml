# pre-commit hooks shipped by smdl. Use them from your .pre-commit-config.yaml:
#   - repo: <the URL of this repository>
#     rev: <a commit SHA of it>
#     hooks:
#       - id: smdl-validate
# pre-commit installs smdl into an environment of its own for them (`language: python`):
# nothing needs to be installed beforehand.
- id: smdl-validate
  name: smdl validate
  description: Check state machine specs (schema, names, graph) with smdl, TOML and legacy YAML.
  # --specs-only: files that are not specs (rustfmt.toml, .cargo/config.toml, book.toml,
  # docker-compose.yml, a CI configuration, ...) are skipped instead of failing; a file with
  # any top-level key of the language (`sm_id`, `states`, `outcomes`, `state_descriptions`)
  # is checked.
  entry: smdl validate --specs-only
  language: python
  # Spec files: *.toml and site variants such as nav.toml.c022, and legacy *.yaml / *.yml.
  # The TOML files every Python project has, and the YAML files of pre-commit and of CI
  # services, are left out up front (they would be skipped anyway).
  files: '\.(toml(\.[A-Za-z0-9_-]+)?|ya?ml)$'
  exclude: '(^|/)((pyproject|poetry|Cargo|ruff|\.?ruff|mypy|pytest|setup|taplo|\.taplo|uv|pdm|hatch|tox|rye)\.toml|\.pre-commit-(config|hooks)\.yaml|\.gitlab-ci\.ya?ml)$|^\.github/'
  require_serial: false
# Any smdl command, given as `args`: for drift checks, which name their files, e.g.
#   - id: smdl
#     name: diagram is current
#     args: [render, diagram, specs/pick.toml, -o, docs/pick.mmd, --check]
#     files: ^specs/pick\.toml$
- id: smdl
  name: smdl
  description: Run the smdl command given as args (render diagram --check, generate tests --check, ...).
  entry: smdl
  language: python
  pass_filenames: false
