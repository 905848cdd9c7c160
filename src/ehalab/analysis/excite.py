"""Excitation design for identification: ``ehalab excite`` proposes the command
to run on the rig that tells the most about the listed parameters
(docs/identification.md).

Candidates: three families (multisine, logarithmic chirp, PRBS doublets) over
three frequency bands each. Every candidate's amplitude starts at half the servo
speed limit and is halved until the nominal run (the scenario's values) keeps
the piston inside 5-95 % of the stroke and both chamber pressures below 90 % of
the relief setting. Each admissible candidate's Fisher information
``F = J^T J`` is computed from the sensitivities of x, p1, p2 (weighted by the
sensor noise) to the parameters scaled to their bounds, and to the initial state
the fit estimates with them (the fit's Jacobian, in parallel batch runs). The
D-optimal candidate maximises ``log det`` of the listed parameters' block of
``F^-1`` inverted (Ds-optimality: the initial state is a nuisance), and the
standard errors it lets a fit expect are the square roots of that block's diagonal.
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.datafile import Data
from ..model.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["Candidate", "candidates", "design", "add_cli", "FAMILIES"]

FAMILIES = ("multisine", "chirp", "prbs")
#: frequency bands [Hz] every family is tried over
BANDS = ((0.2, 2.0), (0.5, 6.0), (1.0, 20.0))
#: limits a candidate's nominal run must keep (fractions of the stroke and the relief setting)
STROKE_MARGIN, PRESSURE_MARGIN = 0.05, 0.9


@dataclass
class Candidate:
    """One proposed command.

    Attributes
    ----------
    family : str
        ``multisine``, ``chirp`` or ``prbs``.
    band : tuple of float
        Frequency band [Hz].
    amplitude : float
        Peak pump speed [rad/s].
    t, u : ndarray
        The command, sampled.
    logdet : float
        log det of the Fisher information (parameters scaled to their bounds);
        -inf if not computed or singular.
    stderr : ndarray
        Expected standard errors of the parameters (SI).
    values : ndarray
        The parameter values the design assumed (the scenario's, within the bounds).
    """

    family: str
    band: tuple[float, float]
    amplitude: float
    t: np.ndarray
    u: np.ndarray
    logdet: float = -math.inf
    stderr: np.ndarray | None = None
    values: np.ndarray | None = None

    @property
    def label(self) -> str:
        """``family f0-f1 Hz, A rad/s``."""
        return f"{self.family} {self.band[0]:g}-{self.band[1]:g} Hz, {self.amplitude:.3g} rad/s"


def _shape(family: str, band: tuple[float, float], t: np.ndarray, seed: int) -> np.ndarray:
    """A command of peak 1 whose position excursions are alike at every frequency."""
    f0, f1 = band
    rng = np.random.default_rng(seed)
    if family == "multisine":
        f = np.geomspace(f0, f1, 6)
        ph = rng.uniform(0, 2 * np.pi, f.size)
        # speed amplitude ~ 1/f: every line moves the piston alike
        u = np.sum((f0 / f)[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None]), 0)
    elif family == "chirp":
        dur = max(t[-1], 1e-9)
        k = math.log(f1 / f0) / dur
        phase = 2 * np.pi * f0 * (np.exp(k * t) - 1) / k
        u = (f0 / (f0 * np.exp(k * t))) * np.sin(phase)  # speed ~ 1/f: position alike
    elif family == "prbs":
        # doublets +A then -A (no net travel) of random sign, each half as long as a
        # quarter period of a random frequency of the band
        n = int(np.ceil(2.0 * f1 * t[-1])) + 2
        signs = rng.choice([-1.0, 1.0], n)
        half = rng.uniform(0.25 / f1, 0.25 / f0, n)
        edges = np.concatenate([[0.0], np.cumsum(2 * half)])
        k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n - 1)
        u = np.where(t - edges[k] < half[k], signs[k], -signs[k])
    else:
        raise ScenarioError(f"--families {family!r}: one of {', '.join(FAMILIES)}")
    return u / max(np.max(np.abs(u)), 1e-300)


def _inside(sc: Scenario, t: np.ndarray, u: np.ndarray) -> bool:
    """The nominal run keeps the stroke and pressure margins (and does not fail)."""
    from ..sim.result import SimulationError
    from ..sim.simulate import simulate

    v = sc.values
    try:
        r = simulate(sc.with_table("command", t, u), "openloop")
    except SimulationError:
        return False
    stroke = v.get("plant.cylinder.stroke", math.inf)
    lo, hi = STROKE_MARGIN * stroke, (1 - STROKE_MARGIN) * stroke
    pmax = PRESSURE_MARGIN * v.get("plant.relief.pressure", math.inf)
    return bool(np.all((r["x"] >= lo) & (r["x"] <= hi)) and np.max(r["p1"]) < pmax
                and np.max(r["p2"]) < pmax)


def candidates(sc: Scenario, families=FAMILIES, seed: int = 0
               ) -> tuple[list[Candidate], list[str]]:
    """Every family over every band at the largest admissible amplitude.

    Parameters
    ----------
    sc : Scenario
        The plant (``sim.duration``, ``sim.sample_time`` set the command's length and rate).
    families : sequence of str
        Which families.
    seed : int
        Seed of the phases and switching sequences.

    Returns
    -------
    list of Candidate
        The admissible ones; a family and band with no admissible amplitude down to
        1 % of the speed limit is left out (and named in ``rejected``).
    rejected : list of str
        Those left out.
    """
    ts, dur = sc["sim.sample_time"], sc["sim.duration"]
    t = np.arange(int(round(dur / ts)) + 1) * ts
    umax = sc.values.get("plant.servo.max_speed", 100.0)
    out, rejected = [], []
    for fam in families:
        for band in BANDS:
            shape = _shape(fam, band, t, seed)
            a = 0.5 * umax
            while a > 0.01 * umax and not _inside(sc, t, a * shape):
                a *= 0.5
            if a > 0.01 * umax:
                out.append(Candidate(fam, band, a, t, a * shape))
            else:
                rejected.append(f"{fam} {band[0]:g}-{band[1]:g} Hz")
    return out, rejected


def design(scenario: str | Path | Scenario, params: list[str], duration: float = 10.0,
           sample_time: float | None = None, families=FAMILIES, weights: dict | None = None,
           overrides=None, seed: int = 0) -> list[Candidate]:
    """Candidates ranked by the information they give about ``params`` (best first).

    Parameters
    ----------
    scenario : str, Path or Scenario
        The plant at its expected values.
    params : list of str
        ``KEY=LOW:HIGH[:log]`` as for :func:`ehalab.analysis.fit.fit`.
    duration : float
        Length of the proposed experiment [s].
    sample_time : float, optional
        Its sampling period [s] (default: the scenario's).
    families : sequence of str
        Candidate families.
    weights : dict, optional
        Sensor noise per signal (default 5 um on x, 0.05 bar on p1 and p2).
    overrides : list or dict, optional
        Scenario overrides.
    seed : int
        Seed of the candidates' phases.

    Returns
    -------
    list of Candidate
        With ``logdet`` and expected ``stderr``, best first.
    """
    from ._fitproblem import Problem, nuisance
    from ._fitsim import Experiment, workers
    from .fit_params import noise_levels, parse_param

    base = load_scenario(scenario, overrides)
    over = {"sim.duration": duration, "default_controller": "openloop"}
    if sample_time:
        over["sim.sample_time"] = sample_time
    sc = base.with_overrides(over)
    plist = [parse_param(p, sc) for p in params]
    sigma = {"x": 5e-6, "p1": 5e3, "p2": 5e3, **noise_levels(weights, sc)}
    cands, rejected = candidates(sc, families, seed)
    design.rejected = rejected
    if not cands:
        raise ScenarioError("excite: no candidate keeps the piston inside 5-95 % of the stroke "
                            "and the pressures below 90 % of the relief setting; start "
                            "mid-stroke (plant.initial.position) or shorten --duration")
    from ..sim.simulate import simulate

    with ThreadPoolExecutor(workers()) as pool:
        for c in cands:
            r = simulate(sc.with_table("command", c.t, c.u), "openloop")
            sig = {"u": c.u, **{s: r[s] for s in ("x", "p1", "p2")}}
            exp = Experiment.build(sc, Data(c.label, c.t, sig, {}), None, sigma, sc["sim.rtol"])
            # the fit estimates the initial state too (it trades off against e.g. the
            # efficiency through the position drift): designed for with it
            prob = Problem(plist, [exp], pool, 1e-3, None, nuisance([exp]))
            z = prob.z0()
            _, jz = prob.jacobian(z)
            vals = prob.values(z)
            dpdz = np.array([(q.from_z(min(zi + 1e-7, 1)) - q.from_z(max(zi - 1e-7, 0)))
                             / (min(zi + 1e-7, 1) - max(zi - 1e-7, 0))
                             for q, zi in zip(prob.quantities, z)])
            # in the coordinates scaled to the bounds (D-optimality does not depend on
            # the scaling; a value of 0, a Coulomb force, has no relative scale)
            nu = prob.n_user
            cov_z = np.linalg.pinv(jz.T @ jz)[:nu, :nu]  # the listed parameters' marginal
            sign, ld = np.linalg.slogdet(cov_z)
            c.logdet = float(-ld) if sign > 0 else -math.inf
            cov = cov_z * np.outer(dpdz[:nu], dpdz[:nu])
            c.stderr = np.sqrt(np.clip(np.diag(cov), 0, None))
            c.values = vals[:nu]
    return sorted(cands, key=lambda c: -c.logdet)


def _write(best: Candidate, sc: Scenario, out: Path) -> Path:
    """``out`` (TOML) replaying the command from ``out`` with ``.csv`` beside it."""
    import tomli_w

    from .._atomic import write_text

    csv = out.with_suffix(".csv")
    lines = ["t,u"] + [f"{float(a)!r},{float(b)!r}" for a, b in zip(best.t, best.u)]
    write_text(csv, "\n".join(lines) + "\n")
    raw = {k: v for k, v in sc.raw.items() if not k.startswith("command.")}
    raw.update({"command.kind": "table", "command.interp": "hold", "command.file": csv.name,
                "default_controller": "openloop",
                "description": f"excitation for identification: {best.label}"})
    return write_text(out, f"# ehalab excite: {best.label}, log det F = {best.logdet:.4g}\n"
                      + tomli_w.dumps(raw))


def _cmd_excite(a) -> int:
    from .fit_params import parse_weights

    ranked = design(a.scenario, a.param, a.duration, a.sample_time,
                    a.families.split(","), parse_weights(a.weights), a.set)
    keys = [p.split("=")[0] for p in a.param]
    for r in getattr(design, "rejected", []):
        print(f"{r}: no amplitude keeps the stroke and pressure limits")
    print(f"{'candidate':<42} {'log det F':>10}  expected stderr ({', '.join(keys)})")
    for c in ranked:
        se = ", ".join(f"{s:.3g}" for s in c.stderr)
        print(f"{c.label:<42} {c.logdet:>10.4g}  {se}")
    if a.output:
        sc = load_scenario(a.scenario, a.set).with_overrides(
            {"sim.duration": a.duration, **({"sim.sample_time": a.sample_time}
                                            if a.sample_time else {})})
        p = _write(ranked[0], sc, Path(a.output))
        print(f"wrote {p} and {Path(a.output).with_suffix('.csv')} (best: {ranked[0].label})",
              file=sys.stdout)
    return 0


def add_cli(sub) -> None:
    """Register ``ehalab excite``.

    Parameters
    ----------
    sub : argparse subparsers
        Where to add the command.
    """
    from ..model.units import to_si

    p = sub.add_parser("excite", help="propose the rig command that tells the most about the "
                       "listed parameters (D-optimal, docs/identification.md)")
    p.add_argument("scenario", help="bundled scenario name or TOML path (expected values)")
    p.add_argument("--param", "-p", action="append", required=True, metavar="KEY=LOW:HIGH[:log]")
    p.add_argument("--duration", type=lambda s: to_si(s, "s", "--duration"), default=10.0,
                   help="length of the experiment (default 10 s)")
    p.add_argument("--sample-time", type=lambda s: to_si(s, "s", "--sample-time"),
                   default=None, help="sampling period (default: the scenario's)")
    p.add_argument("--families", default=",".join(FAMILIES), help="candidate families")
    p.add_argument("--weights", metavar="SIG=SD,...", help="sensor noise (default x=5um,"
                   "p1=0.05bar,p2=0.05bar)")
    p.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("-o", "--output", metavar="excite.toml",
                   help="write the best as a scenario (its command in excite.csv beside it)")
    p.set_defaults(func=_cmd_excite)
