"""Exports of a machine to other state machine formats (SCXML)."""
