"""Synthetic experiments at a known truth (the identification tests, the
benchmark, the notebook and docs/identification.md use them): the
paper circuit driven open loop by a multisine pump-speed command (five
frequencies, 0.4-6 Hz, amplitudes falling as 1/f so that every one moves the
piston alike: about +-15 mm around 50 mm under the 1 kN load, pressures below
the relief valve), sampled at a known rate, with the sensor model of the issue:
Gaussian noise of 5 um on x and 0.05 bar on p1, p2, and x quantised to 1 um."""

from __future__ import annotations

import numpy as np

from ..model.datafile import Data

__all__ = ["SCENARIO", "BASE", "NOISE", "QUANTUM", "TRUTH", "PARAMS", "command", "experiment",
           "write_csv"]

SCENARIO = "eha-paper-openloop"
BASE = {"plant.initial.position": "50 mm"}
NOISE = {"x": 5e-6, "p1": 5e3, "p2": 5e3}
QUANTUM = 1e-6
#: the truth: every value away from the scenario's (the start of each fit)
TRUTH = {"plant.fluid.bulk_modulus": 1.2e9, "plant.cylinder.coulomb_friction": 150.0,
         "plant.cylinder.viscous_damping": 1500.0, "plant.pump.volumetric_efficiency": 0.9}
PARAMS = ["plant.fluid.bulk_modulus=0.3GPa:3GPa:log", "plant.cylinder.coulomb_friction=0:500",
          "plant.cylinder.viscous_damping=100:10000:log",
          "plant.pump.volumetric_efficiency=0.7:1"]


def command(t: np.ndarray, seed: int = 0, peak: float = 5.0) -> np.ndarray:
    """Multisine pump speed [rad/s] with random phases.

    Parameters
    ----------
    t : ndarray
        Sample times [s].
    seed : int
        Seed of the phases.
    peak : float
        Largest absolute value of the command [rad/s].
    """
    rng = np.random.default_rng(seed)
    f = np.array([0.4, 0.9, 1.7, 3.1, 6.0])
    ph = rng.uniform(0, 2 * np.pi, f.size)
    u = np.sum((1.0 / f)[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None]), 0)
    return peak * u / np.max(np.abs(u))


def experiment(noise_seed: int, duration: float = 2.0, ts: float = 1e-3, truth: dict | None = None,
               cmd_seed: int = 0, overrides: dict | None = None, source: str = "synthetic"):
    """One experiment at a known truth.

    Parameters
    ----------
    noise_seed : int
        Seed of the sensor noise.
    duration, ts : float
        Length and sampling period [s].
    truth : dict, optional
        Plant values (default :data:`TRUTH`).
    cmd_seed : int
        Seed of the command's phases.
    overrides : dict, optional
        Further scenario keys.
    source : str
        Label of the data.

    Returns
    -------
    tuple
        (:class:`~ehalab.model.datafile.Data` with noise and quantisation, the noise-free Result).
    """
    from ..model.scenario import load_scenario
    from ..sim.simulate import simulate

    t = np.arange(int(round(duration / ts)) + 1) * ts
    sc = load_scenario(SCENARIO, {**BASE, "sim.sample_time": ts, "sim.duration": t[-1],
                                         **(TRUTH if truth is None else truth),
                                         **(overrides or {})})
    res = simulate(sc.with_table("command", t, command(t, cmd_seed)), "openloop")
    rng = np.random.default_rng(noise_seed)
    sig = {"u": res["u"].copy()}
    for s, sd in NOISE.items():
        sig[s] = res[s] + rng.normal(0.0, sd, t.size)
    sig["x"] = np.round(sig["x"] / QUANTUM) * QUANTUM
    return Data(source, t, sig, {"u": "rad/s", "x": "m", "p1": "Pa", "p2": "Pa"}), res


def write_csv(data: Data, path) -> None:
    """Write the experiment as a plain CSV in SI (t, u, x, p1, p2).

    Parameters
    ----------
    data : Data
        The experiment.
    path : str or Path
        The file (written atomically).
    """
    import pandas as pd

    from .._atomic import atomic_path

    with atomic_path(path) as tmp:
        pd.DataFrame({"t": data.t, **data.signals}).to_csv(tmp, index=False)
