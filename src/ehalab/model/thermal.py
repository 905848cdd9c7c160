"""The lumped thermal model's scenario keys and the vector the core takes
(``eha_sim_set_thermal``, core/include/eha/eha_sim.h; docs/energy.md, "heat").

One oil-temperature node per circuit: ``C dT/dt = P_loss - (G + G_cooler) (T -
T_amb)``, every loss of the energy ledger as heat. The viscosity follows the
temperature by Walther's equation (ASTM D341) through the grade's two catalogue
points (40 and 100 degC) and scales the laminar leakages (1 / nu) and the
viscous friction (nu); the bulk modulus falls by a fixed fraction per kelvin.
``plant.thermal.model = "isothermal"`` (the default) leaves every run unchanged.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["ISO_VG", "THERMAL_MODELS", "thermal_vector", "viscosity"]

#: the thermal models: "isothermal" (viscosity and bulk modulus at their
#: reference values, no temperature state) or "lumped" (one oil node)
THERMAL_MODELS = ("isothermal", "lumped")

#: ISO 3448 viscosity grades: kinematic viscosity [mm^2/s] at 40 degC (the grade's
#: mid-point, ISO 3448) and at 100 degC for a mineral oil of viscosity index ~100
#: (typical catalogue values of HM/HLP oils, e.g. ISO VG 46: 6.8 mm^2/s)
ISO_VG: dict[str, tuple[float, float]] = {
    "VG15": (15.0, 3.6), "VG22": (22.0, 4.3), "VG32": (32.0, 5.4), "VG46": (46.0, 6.8),
    "VG68": (68.0, 8.7), "VG100": (100.0, 11.1),
}


def viscosity(grade: str, temperature: float) -> float:
    """Kinematic viscosity [m^2/s] of an ISO VG grade at a temperature [K], by
    Walther's equation (ASTM D341) through its 40 and 100 degC points (the
    core's ``eha_walther_viscosity``).

    Parameters
    ----------
    grade : str
        A key of :data:`ISO_VG` (``"VG46"``).
    temperature : float
        Oil temperature [K].
    """
    from . import core as _core

    nu40, nu100 = ISO_VG[grade]
    return float(_core.lib.eha_walther_viscosity(nu40 * 1e-6, nu100 * 1e-6, float(temperature)))


def thermal_vector(values: dict[str, Any]) -> list[float] | None:
    """The core's thermal parameters (EHA_THERMAL_PARAMS order, SI) from a
    scenario's values, or None for the isothermal model.

    Parameters
    ----------
    values : dict
        A validated scenario's values (``Scenario.values``).
    """
    if values.get("plant.thermal.model", "isothermal") != "lumped":
        return None
    nu40, nu100 = ISO_VG[values["plant.fluid.viscosity_grade"]]
    th = [values[f"plant.thermal.{k}"] for k in (
        "heat_capacity", "convection", "ambient_temperature", "initial_temperature",
        "cooler_conductance", "cooler_on_temperature", "reference_temperature")]
    th += [nu40 * 1e-6, nu100 * 1e-6, values["plant.fluid.bulk_modulus_temperature_coefficient"]]
    assert all(math.isfinite(x) for x in th)
    return th
