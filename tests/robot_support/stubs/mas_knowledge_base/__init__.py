"""Stub of the mas knowledge base package."""
