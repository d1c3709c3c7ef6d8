"""The wave kernel signature as a shrecbench plugin package."""
