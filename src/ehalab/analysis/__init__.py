"""The analysis layer: numbers about runs and models.

``metrics`` (IAE ... step info, total variation, energy), ``summary`` (the summary that fits
a scenario), ``linearize`` (the plant's Jacobian as a python-control ``StateSpace``),
``margins`` (loop margins of the built-in controllers), ``accuracy`` (every solver
against the converged reference), ``fit`` (calibrate a circuit to measured data: ``ehalab
fit``; its simulations ``_fitsim``, problem ``_fitproblem``, statistics ``_fitstats``, outputs
``fit_report``, synthetic truth ``fit_demo``), ``excite`` (excitation design: ``ehalab
excite``), ``energy`` (the energy ledger of a run: per
component and mechanism, its balance, energy.json, the Sankey) and ``energy_cli`` (``ehalab
energy``).

May import: ``ehalab.sim``, ``ehalab.model`` and the package's utilities.
"""
