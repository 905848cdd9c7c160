"""The analysis layer: numbers about runs and models.

``metrics`` (IAE ... step info, total variation, energy), ``summary`` (the summary that fits
a scenario), ``linearize`` (the plant's Jacobian as a python-control ``StateSpace``),
``margins`` (loop margins of the built-in controllers) and ``accuracy`` (every solver
against the converged reference).

May import: ``ehalab.sim``, ``ehalab.model`` and the package's utilities.
"""
