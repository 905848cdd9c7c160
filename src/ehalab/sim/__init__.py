"""The simulation layer: running a scenario.

``simulate`` (:func:`ehalab.simulate`, :class:`Result`, the C plant one sample at a time,
the errors), ``controllers`` (the built-in C controllers in a Python loop, the pure-Python
PID), ``runfile`` (CSV + CSVW sidecar, Parquet, reading back) and ``runplot`` (one run at a
glance).

May import: ``ehalab.model`` and the package's utilities (``ehalab._atomic``,
``ehalab._optional``); ``ehalab.analysis`` only lazily inside :class:`Result`'s
``metrics()`` / ``summary()`` (a method that hands a run to the layer above).
"""
