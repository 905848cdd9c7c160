"""The EHA against valve control on one duty cycle (issue 20, point 5): the
table of docs/energy.md.

    python3 benchmarks/energy_compare.py

Each actuator moves the same 100 kg through the same motion against the same
load, with its energy ledger on: the paper's case-3 motion (0.1 Hz, 30 mm sine,
1 kN sine force 90 deg ahead) and a pick-and-place cycle (50 -> 80 -> 20 -> 50
mm with holds, a constant 1 kN weight opposing extension). Printed: the
energy in and the net work on the load (the ledger's, exact), the useful work
(the integral of max(F v, 0) over the samples: lifting and pushing), the
efficiency (useful work / energy in), where each joule goes (the largest
losses), the peak input power (at the samples), the tracking and the ledger's
residual.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numpy as np  # noqa: E402

import ehalab  # noqa: E402

#: (label, scenario, controller): the EHA, the EHA with its motor, the valve
#: from an ideal pressure-compensated supply and from a fixed pump with relief
ACTUATORS = [
    ("EHA (eha-paper)", "case3-sine", "afsmc"),
    ("EHA (eha-paper)", "case3-sine", "pid"),
    ("EHA with motor (eha-drive)", "eha-drive-sine", "afsmc"),
    ("valve, pressure-compensated supply", "valve-cylinder-case3", "pid"),
    ("valve, fixed pump + relief", "valve-cylinder-fixed-pump-case3", "pid"),
]

#: the pick-and-place cycle: steps with holds, a constant weight
PICK_PLACE = {"reference.kind": "steps", "reference.offset": "50 mm",
              "reference.times": "1 s, 6 s, 11 s", "reference.values": "80 mm, 20 mm, 50 mm",
              "load.kind": "const", "load.offset": "1 kN", "load.amplitude": "0 N",
              "sim.duration": "16 s"}


def input_power(r) -> np.ndarray:
    """The input power at the samples [W]: the pump's shaft power, the bus's, or the supply's."""
    d = r.data
    if "p_el" in d:
        return d["p_el"]
    if "q_supply" in d:
        return d["q_supply"] * r.scenario["plant.supply.pressure"]
    sc = r.scenario
    disp = sc["plant.pump.displacement"] / (2 * math.pi)
    if "p_supply" in d:  # the fixed pump at its constant speed into the pressure line
        return disp * sc["plant.supply_motor.speed"] * d["p_supply"]
    return disp * d["omega"] * (d["p1"] - d["p2"])


def row(label, name, ctrl, over=None):
    r = ehalab.simulate(name, ctrl, over or {}, energy=True)
    led = r.energy()
    e = np.abs(r["x_ref"] - r["x"])
    # the useful work: what lifts or pushes the load (F v > 0); lowering it back
    # gives energy to the actuator that none of these recovers to its source
    useful = np.trapezoid(np.maximum(r["f_ext"] * r["v"], 0.0), r["t"])
    # what the source gives without taking any back (no regenerating drive)
    pin = input_power(r)
    drawn = np.trapezoid(np.maximum(pin, 0.0), r["t"])
    losses = ", ".join(f"{c}.{k} {100 * v / led.input:.0f} %" for c, k, v in led.loss_table()[:3])
    return (f"| {label} | `{ctrl}` | {led.input:.0f} | {drawn:.0f} | {led.delivered:.0f} | "
            f"{useful:.0f} | {100 * useful / drawn:.1f} | {losses} | {np.max(pin):.0f} | "
            f"{1e3 * np.sqrt(np.mean(e ** 2)):.2f} | {abs(led.residual) / led.input:.0e} |")


def main() -> None:
    head = ("| actuator | controller | net energy in [J] | drawn [J] | net work on the load [J] | "
            "useful work [J] | efficiency [%] | largest losses (share of the net input) | peak "
            "input power [W] | RMSE [mm] | ledger residual |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|")
    for title, over in [("case-3 motion (0.1 Hz, 30 mm, 1 kN sine force, 20 s)", None),
                        ("pick-and-place with holds (1 kN weight, 16 s)", PICK_PLACE)]:
        print(f"\n**{title}**\n\n{head}")
        for lab, name, ctrl in ACTUATORS:
            try:
                print(row(lab, name, ctrl, over))
            except Exception as exc:  # a failing variant is a row, not a crash
                print(f"| {lab} | `{ctrl}` | failed: {str(exc)[:80]} |")


if __name__ == "__main__":
    main()
