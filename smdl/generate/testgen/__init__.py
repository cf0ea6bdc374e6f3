"""Generated pytest suites: transition-covering runs (networkx), then files from templates.

:mod:`smdl.generate.testgen.paths` computes the runs; :mod:`smdl.generate.testgen.files` turns them into
test modules and writes them without ever losing a file a user edited.
"""
