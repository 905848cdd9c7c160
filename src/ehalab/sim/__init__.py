"""The simulation layer: running a scenario.

``simulate`` (:func:`ehalab.simulate`: the C loop for a built-in controller, else
``loop``), ``loop`` (the closed loop written once over the plant protocol
:class:`~ehalab.sim.loop.LoopPlant`), ``plant`` and ``fmu_plant`` (the C plant, a plant
FMU), ``control`` (:class:`~ehalab.Measurement`, the controller protocol, each sample's
calls checked), ``result`` (:class:`~ehalab.Result`, the errors), ``controllers`` (the
built-in C controllers in a Python loop, the pure-Python PID), ``runfile`` (CSV + CSVW
sidecar, Parquet, reading back) and ``runplot`` (one run at a glance).

May import: ``ehalab.model`` and the package's utilities (``ehalab._atomic``,
``ehalab._optional``); ``ehalab.analysis`` only inside :class:`~ehalab.Result`'s
``metrics()`` / ``summary()`` (the contract's one ignored import).
"""
