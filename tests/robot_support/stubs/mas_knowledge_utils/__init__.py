"""Stub of the mas knowledge utilities package."""
