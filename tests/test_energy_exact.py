"""The league's energy and peak pressure are exact (issue 20, point 4): the
solver's quadrature of the pump's q (p_a - p_b) and the extremum over every
accepted solver step, in simulate() and in the C batch runner alike, checked
against the same run replayed with a 100x finer sample (its command held
exactly as in the 10 ms run)."""

from __future__ import annotations

import numpy as np
import pytest

import ehalab
from ehalab import studies
from ehalab.analysis import metrics
from ehalab.studies import _batch

OVER = {"sim.duration": "3 s"}


class Replay:
    """Hold the commands of a coarse run, sample by sample (a zero-order hold of
    period ``ts``), whatever the sample time of the run it drives."""

    def __init__(self, u: np.ndarray, ts: float):
        self.u, self.ts = u, ts

    def reset(self) -> None:
        pass

    def step(self, t, m) -> float:
        return float(self.u[min(int(np.floor(t / self.ts + 1e-9)), len(self.u) - 1)])


@pytest.fixture(scope="module")
def coarse_and_fine():
    # the paper's sign-law ASMC on case 1: it chatters, so the 10 ms samples of
    # q (p1 - p2) alias (they even change sign against the true energy)
    r = ehalab.simulate("case1-step-100kg", "asmc", OVER)
    ts = r.scenario["sim.sample_time"]
    f = ehalab.simulate("case1-step-100kg", Replay(r["u"].copy(), ts),
                        {**OVER, "sim.sample_time": f"{ts / 100} s"})
    return r, f


def test_energy_is_the_exact_integral(coarse_and_fine):
    r, f = coarse_and_fine
    exact = r.metrics()["hydraulic_energy"]
    fine = metrics.hydraulic_energy(f["t"], f["q_pump"], f["p1"], f["p2"])
    sampled = metrics.hydraulic_energy(r["t"], r["q_pump"], r["p1"], r["p2"])
    assert exact == pytest.approx(fine, rel=0.01)
    # the 10 ms trapezoid is far off: what the league used to rank by
    assert abs(sampled - fine) > 0.2 * abs(fine)
    # the same run, 100x more samples: the quadrature does not depend on them
    assert exact == pytest.approx(f["energy_pump"][-1] - f["energy_pump"][0], rel=1e-3)
    # and the pump has to deliver at least the work on the 1 kN load
    load_work = np.trapezoid(r["f_ext"] * r["v"], r["t"])
    assert exact > load_work > 0


def test_peak_is_the_in_loop_extremum(coarse_and_fine):
    r, f = coarse_and_fine
    sampled = max(r["p1"].max(), r["p2"].max())
    fine = max(f["p1"].max(), f["p2"].max())
    assert r.peak_pressure >= sampled
    assert r.peak_pressure == pytest.approx(fine, rel=1e-3)
    assert r.summary().values()["peak_pressure"] == r.peak_pressure


@pytest.mark.parametrize("case", ["case1-step-100kg", "case3-sine"])
def test_batch_runner_is_exact_too(case):
    sc = ehalab.load_scenario(case, {"sim.duration": "2 s"})
    out = _batch.batch_run([sc], "asmc", None)
    got = dict(zip(studies.METRICS, out["metrics"][0], strict=True))
    r = ehalab.simulate(sc, "asmc")
    assert got["hydraulic_energy"] == pytest.approx(r.metrics()["hydraulic_energy"], rel=1e-12)
    assert got["max_pressure"] == r.peak_pressure
    assert got["hydraulic_energy_sampled"] == pytest.approx(
        metrics.hydraulic_energy(r["t"], r["q_pump"], r["p1"], r["p2"]), rel=1e-12)


@pytest.mark.parametrize("case", ["case1-step-100kg", "case3-sine"])
def test_league_energies_are_physical(case):
    """Every league entry's energy (the batch runner's, as the league ranks by)
    pays for the load: the pump's hydraulic energy = the load's work + the change
    in stored energy + the hydraulic losses, each >= 0 (throttling, leakage,
    friction), so it is never below the work + the stored change (the ledger's,
    exact). The sampled trapezoid broke this for the paper's sign-law ASMC."""
    from ehalab.bench import league as bench

    for entry in bench.CONTROLLERS:
        if bench.not_applicable(entry.name, case):
            continue
        ov, _ = bench._case_overrides(case, entry, True)
        sc = ehalab.load_scenario(case, ov)
        got = dict(zip(studies.METRICS, _batch.batch_run([sc], entry.builtin, None)["metrics"][0],
                       strict=True))
        led = ehalab.simulate(sc, entry.builtin, energy=True).energy()
        hyd_losses = sum(v for c, m in led.components.items() for k, v in m.items()
                         if led.kinds[c][k] == "loss" and c != "pump")
        assert hyd_losses >= 0.0
        floor = led.delivered + led.stored_change
        assert got["hydraulic_energy"] >= floor, (entry.name, got["hydraulic_energy"], floor)
        assert got["hydraulic_energy"] == pytest.approx(floor + hyd_losses, rel=1e-4, abs=1e-6)
