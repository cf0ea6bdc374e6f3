"""The language layer: reading, dialects, the schema, the model of a machine, inheritance.

Everything here reads one text or one document; it imports only :mod:`smdl.rules` and
the base modules below it (see docs/architecture.md).
"""
