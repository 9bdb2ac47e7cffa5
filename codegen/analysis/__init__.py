"""Analysis of the compiled models: periodic orbits (``orbits``) beside the stability analysis."""
