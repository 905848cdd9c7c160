"""``ehalab bench``: the controller league (``league``), which controller applies to which
circuit and the nominal model it gets there (``circuits``), its tables and plots
(``report``); docs/bench.md.

May import: ``ehalab.studies``, ``ehalab.paper``, ``ehalab.analysis``, ``ehalab.sim``,
``ehalab.model`` and the package's utilities.
"""
