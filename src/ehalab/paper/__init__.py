"""The paper layer: reproducing Liu et al. (``docs/paper-reproduction.md``).

``claims`` (the paper's claims, cases and tolerances as data), ``reproduce``
(``ehalab reproduce``), ``report`` (the HTML report) and ``plots`` (the paper's figures,
the house style).

May import: ``ehalab.analysis``, ``ehalab.sim``, ``ehalab.model`` and the package's
utilities.
"""
