"""Helpers for the runtime and executor tests: fake state modules, spec builders, strategies."""
