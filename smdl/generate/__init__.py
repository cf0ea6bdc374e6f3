"""The generators: executor code, tests, diagrams, SCXML export and YAML-to-TOML conversion.

Each takes a validated machine (from :mod:`smdl.validate`) and produces text; nothing
below imports them (see docs/architecture.md).
"""
