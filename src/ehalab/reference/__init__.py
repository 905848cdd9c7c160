"""Independent references, kept apart as test oracles: ``refmodel`` (the same loop through
scipy's ``solve_ivp``, on the C right-hand side or a Python transcription of the paper's
model) and ``refcircuit`` (each component transcribed from docs/model.md, assembled from a
circuit's netlist).

May import: ``ehalab.sim``, ``ehalab.model``. No other part of ehalab imports it (the
tests and benchmarks do), so a reference can never silently share the code it checks.
"""
