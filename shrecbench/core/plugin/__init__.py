"""The plugin layer: hookspecs, protocols, parameters, the registry and the output contract.

Imports the geometry layer only; the bench layer builds on it.
"""
