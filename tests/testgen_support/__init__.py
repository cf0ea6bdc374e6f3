"""Helpers shared by the diagram and test-generator tests."""
