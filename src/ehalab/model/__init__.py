"""The model layer: what a simulation is made of, before anything runs.

``units`` (quantity strings to SI), ``circuit`` (circuit files, the netlist), ``scenario``
(the schema, TOML loading, ``--set`` overrides, validation), ``columns`` (units of the result
columns), ``thermal`` (the lumped thermal model's keys and the core's vector) and
``core`` (the ctypes binding of ``libehacore``, the only ctypes code).

May import: the standard library, numpy, pint (lazily), ``ehalab._atomic`` and
``ehalab._optional``. Nothing else of ehalab (the bottom layer; ``.importlinter``).
"""
