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

__all__ = ["ISO_VG", "THERMAL_MODELS", "THERMAL_KEYS", "thermal_vector", "viscosity"]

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


#: the thermal model's scenario keys: (key, SI unit, default, lo, hi, doc, kind, choices),
#: the fields of :class:`ehalab.model.scenario.Key`
THERMAL_KEYS: list[tuple] = [
    ("plant.thermal.model", "", "isothermal", None, None,
        "isothermal (viscosity and bulk modulus fixed: today's model) | lumped (one oil "
        "temperature node heated by every loss of the energy ledger, column T_oil)", "str",
        THERMAL_MODELS),
    ("plant.thermal.heat_capacity", "J/K", 5000.0, 1.0, 1e9,
        "heat capacity of the oil and the metal it wets (2 L of oil and ~5 kg of steel)"),
    ("plant.thermal.convection", "W/K", 3.0, 0.0, 1e7,
        "heat transfer to ambient h A (natural convection ~10 W/(m^2 K) over ~0.3 m^2)"),
    ("plant.thermal.ambient_temperature", "K", 293.15, 1.0, 1000.0,
        "ambient temperature (K or degC)"),
    ("plant.thermal.initial_temperature", "K", 313.15, 1.0, 1000.0,
        "oil temperature at t = 0 (K or degC)"),
    ("plant.thermal.cooler_conductance", "W/K", 0.0, 0.0, 1e7,
        "optional cooler: extra heat transfer to ambient while it is on (0 = none)"),
    ("plant.thermal.cooler_on_temperature", "K", 333.15, 1.0, 1000.0,
        "the cooler's thermostat: on above this oil temperature"),
    ("plant.thermal.reference_temperature", "K", 313.15, 1.0, 1000.0,
        "temperature at which the circuit's viscous parameters (leakage, viscous friction) "
        "and bulk modulus hold"),
    ("plant.fluid.viscosity_grade", "", "VG46", None, None,
        "ISO VG grade of the oil: its viscosity against temperature (Walther, ASTM D341)",
        "str", tuple(ISO_VG)),
    ("plant.fluid.bulk_modulus_temperature_coefficient", "1/K", 0.005, 0.0, 0.05,
        "relative fall of the bulk modulus per kelvin above the reference temperature "
        "(lumped thermal model only)"),
]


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
