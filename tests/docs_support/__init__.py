"""The doc-test harness: fenced blocks of README.md and docs/ extracted, run and compared.

The conventions a doc writer follows are in docs/doc-tests.md.
"""
