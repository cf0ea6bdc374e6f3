"""View-models for code generation: specs turned into the values templates place."""
