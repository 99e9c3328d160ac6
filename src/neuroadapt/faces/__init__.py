"""Faces: plots, animations, reports, the command line, the generated docs and the public API functions."""
