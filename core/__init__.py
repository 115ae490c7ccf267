"""Shared foundations with no heavy imports: the exception tree, paths and name validation."""
