"""FMI: FMU export (``export``: the modelDescription from the C tables, the zip;
``ehalab fmu export``). Driving a plant FMU is a plant of the simulation layer,
:mod:`ehalab.sim.fmu_plant` (``ehalab.simulate(..., plant="plant.fmu")``). See
``docs/fmi.md``.

The export API is re-exported here (``ehalab.fmi.export_plant``, as documented).

May import: ``ehalab.sim``, ``ehalab.model`` and the package's utilities; nothing below
imports it except the command line.
"""

from .export import (
    CONTROLLER_MODELS,
    binary_path,
    controller_variables,
    export_controller,
    export_plant,
    instantiation_token,
    plant_variables,
)

__all__ = ["export_plant", "export_controller", "plant_variables", "controller_variables",
           "instantiation_token", "binary_path", "CONTROLLER_MODELS"]
