"""Checking a plan apart from the solvers: the independent verification on fine grids, and
a path with its exact timing and verification."""
