"""Regression tests: the paper's section 4 still reproduces.

Every claim of :data:`ehalab.paper.CLAIMS` must come out as its ``reproduced``
flag documents (a claim documented as a difference that starts to pass also
fails, so the docs get updated). The explicit tests below restate the main
claims with the paper's tolerances, independently of ``ehalab.paper``. All
tests share one set of runs (about 1.5 s of simulation).
"""

from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np
import pytest

from ehalab.analysis import metrics
from ehalab.paper import claims as paper
from ehalab.paper.reproduce import FIGURES, range_runner, run_cases

C1, C1H, C2, C3, C4 = paper.C1, paper.C1H, paper.C2, paper.C3, paper.C4


@pytest.fixture(scope="module")
def runs():
    return run_cases()


def _e(res):
    return res["x_ref"] - res["x"]


def _max_e_after(res, t0):
    return metrics.max_abs_error(res["t"], res["x_ref"], res["x"], t_start=t0)


def _step(res):
    (info,) = paper.step_results(res)
    return info


# ---------------------------------------------------------------------------
# every documented claim
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def outcomes(runs):
    """Every claim at the defaults and at the ends of its ranges."""
    return {o.claim.id: o for o in paper.evaluate_all(runs, runner=range_runner())}


@pytest.mark.parametrize("claim", paper.CLAIMS, ids=[c.id for c in paper.CLAIMS])
def test_claim_status_as_documented(outcomes, claim):
    out = outcomes[claim.id]
    assert not out.regression, (
        f"{claim.id}: documented as {claim.status} ('{claim.criterion}'), but "
        f"{'; '.join(out.problems)}. Measured {out.ours}. Note: {claim.note}")
    if claim.status in ("reproduced", "calibrated"):
        assert out.ranges and all(r["holds"] for r in out.ranges)
    if claim.status == "calibrated":
        # honest: somewhere in the plausible range the claim fails
        assert any(not r.get("holds_plausible", True) for r in out.ranges), claim.id


def test_calibrated_claim_really_fails_outside(runs):
    # the knife edge of the issue: at 900 N s/m the PID oscillates at 100 kg too, and above
    # 1050 N s/m it does not oscillate at 130 kg (independent of the claim's own check)
    from ehalab import simulate

    def v_rms(case, damping):
        r = simulate(case, "pid", overrides={"plant.cylinder.viscous_damping": damping})
        m = r["t"] >= 15.0
        return float(np.std(r["v"][m]))

    assert v_rms(C1, 880.0) > 5e-3
    assert v_rms(C1H, 1100.0) < 1e-3
    assert v_rms(C1H, 1000.0) > 5e-3 > 1e-3 > v_rms(C1, 1000.0)


def test_claims_are_well_formed():
    ids = [c.id for c in paper.CLAIMS]
    assert len(ids) == len(set(ids))
    for c in paper.CLAIMS:
        assert c.case in paper.CASES, c.id
        assert c.quote and c.criterion and c.paper, c.id
        assert c.status in paper.STATUSES, c.id
        if c.status != "reproduced":
            assert c.note, f"{c.id}: a {c.status} claim needs its reason"
        if c.status in ("reproduced", "calibrated"):
            assert c.ranges, f"{c.id}: a {c.status} claim lists the parameters it depends on"
        for r in c.ranges:
            assert r.low < r.high, c.id
            if c.status == "calibrated" and r.plausible:
                assert r.plausible[0] <= r.low and r.high <= r.plausible[1], c.id
    # every case's figures are drawn, and every figure 6-19 exists once
    numbers = sorted(int(f.number) for f in FIGURES)
    assert numbers == list(range(6, 20))
    for case in paper.CASES.values():
        assert set(case.figures) <= {f.number for f in FIGURES if f.case == case.scenario}


def test_every_compared_controller_ran(runs):
    from ehalab import load_scenario

    for name in paper.CASES:
        for ctrl in load_scenario(name)["compare"]:
            res = runs[(name, ctrl)]
            assert np.all(np.isfinite(res["x"]))
            assert res.t[-1] == pytest.approx(load_scenario(name)["sim.duration"])


# ---------------------------------------------------------------------------
# the main claims, restated with the paper's tolerances
# ---------------------------------------------------------------------------
def test_case1_afsmc_no_overshoot_and_faster_than_pid(runs):
    pid, afsmc = _step(runs[(C1, "pid")]), _step(runs[(C1, "afsmc")])
    assert afsmc.overshoot <= 2.0
    assert pid.overshoot >= 10.0
    assert math.isfinite(pid.settling_time) and math.isfinite(afsmc.settling_time)
    assert pid.settling_time >= 3.0 * afsmc.settling_time


def test_case1_pid_peak_matches_linear_analysis(runs):
    # the documented difference: a consistent model puts the peak near 47-48 mm above the
    # start (18-20 % overshoot), not at the paper's 64 mm
    info = _step(runs[(C1, "pid")])
    assert 15.0 <= info.overshoot <= 25.0
    assert 10.0 <= info.settling_time <= 20.0


def test_case1_130kg_pid_oscillates_afsmc_unchanged(runs):
    def v_rms(res):
        v = res["v"][res["t"] >= 15.0]
        return float(np.std(v))

    assert v_rms(runs[(C1H, "pid")]) >= 5e-3  # m/s: sustained oscillation
    assert v_rms(runs[(C1H, "pid")]) >= 10.0 * v_rms(runs[(C1, "pid")])
    x100, x130 = runs[(C1, "afsmc")]["x"], runs[(C1H, "afsmc")]["x"]
    assert np.max(np.abs(x130 - x100)) <= 1e-3
    assert _step(runs[(C1H, "afsmc")]).overshoot <= 2.0


def test_case2_pressures(runs):
    res = runs[(C2, "afsmc")]
    for _t_step, _, _, t_end in paper.step_segments(res.scenario):
        m = (res.t >= t_end - 2.0) & (res.t < t_end)
        p1 = float(np.mean(res["p1"][m]))
        assert p1 == pytest.approx(31.8e5, rel=0.03)  # paper 31.5 bar; statics 31.83 bar
        assert p1 == pytest.approx(31.5e5, rel=0.03)
    tank = res.scenario["plant.tank.pressure"]
    assert np.max(np.abs(res["p2"] - tank)) <= 1e5
    assert np.min(res["p1"]) > 0.0


def test_case2_afsmc_accurate_after_2s_pid_slow(runs):
    for info in paper.step_results(runs[(C2, "afsmc")]):
        assert info.overshoot <= 2.0
        assert info.settling_time <= 2.5
    for info in paper.step_results(runs[(C2, "pid")]):
        assert info.overshoot >= 10.0
        assert math.isnan(info.settling_time) or info.settling_time >= 10.0


def test_case3_afsmc_within_1mm_after_first_period(runs):
    assert _max_e_after(runs[(C3, "afsmc")], 10.0) <= 1e-3
    assert _max_e_after(runs[(C3, "pid")], 10.0) >= 5 * _max_e_after(runs[(C3, "afsmc")], 10.0)


def test_case3_fuzzy_parameter_settles(runs):
    res = runs[(C3, "afsmc")]
    r25 = float(np.interp(2.5, res.t, res["r_hat"]))
    assert abs(res["r_hat"][-1] - r25) <= 0.15 * res["r_hat"][-1]


def test_case4_afsmc_within_1p5mm_asmc_twice_as_large(runs):
    e_afsmc = _max_e_after(runs[(C4, "afsmc")], 10.0)
    e_asmc = _max_e_after(runs[(C4, "asmc")], 10.0)
    assert e_afsmc <= 1.5e-3
    assert e_asmc >= 2.0 * e_afsmc
    assert e_asmc <= 10e-3


def test_case4_asmc_chatters(runs):
    def tv(res):
        return metrics.total_variation(res["u"][res.t >= 10.0])

    assert tv(runs[(C4, "asmc")]) >= 3.0 * tv(runs[(C4, "afsmc")])


# ---------------------------------------------------------------------------
# the command
# ---------------------------------------------------------------------------
def test_cli_reproduce_writes_every_promised_file(tmp_path, capsys):
    from ehalab.cli import main

    out = tmp_path / "rep"
    rc = main(["reproduce", "--out", str(out), "--no-progress", "--dpi", "40"])
    assert rc == 0, capsys.readouterr().err
    from ehalab import load_scenario

    for name in paper.CASES:
        for ctrl in load_scenario(name)["compare"]:
            csv = out / "runs" / f"{name}__{ctrl}.csv"
            assert csv.is_file() and csv.stat().st_size > 0
            assert csv.read_text().splitlines()[0].startswith("t,x_ref,x,")
    for f in FIGURES:
        for ext in ("png", "pdf"):
            p = out / "figures" / f"{f.stem}.{ext}"
            assert p.is_file() and p.stat().st_size > 1000, p
    for name in ("metrics.md", "metrics.json", "report.html"):
        assert (out / name).is_file(), name
    js = json.loads((out / "metrics.json").read_text())
    assert {c["id"] for c in js["claims"]} == {c.id for c in paper.CLAIMS}
    assert js["regressions"] == []
    assert set(js["claim_counts"]) == set(paper.STATUSES)
    assert sum(js["claim_counts"].values()) == len(paper.CLAIMS)
    for c in js["claims"]:
        assert c["status"] in paper.STATUSES
        if c["status"] in ("reproduced", "calibrated"):
            assert c["range"], c["id"]
            for r in c["range"]:
                assert {"key", "low", "high", "holds"} <= set(r) and r["holds"] is True
        else:
            assert "range" not in c
    assert len(js["metrics"]) == sum(len(load_scenario(n)["compare"]) for n in paper.CASES)
    html = (out / "report.html").read_text()
    # the paper's figures and one Sankey of the energy ledger per run (docs/energy.md)
    assert html.count("data:image/png;base64,") == len(FIGURES) + len(js["metrics"])
    assert len(js["energy"]) == len(js["metrics"])
    for e in js["energy"]:
        lg = e["ledger"]
        assert abs(lg["residual"]) <= 1e-4 * abs(lg["input"]), e["case"]
    assert "<script" not in html
    # issue 24: the claims table compact (one row a claim, its details folded), the circuits
    # drawn, every run in the log, a short summary on stdout and nothing on stderr
    rows = re.findall(r"<tr id='claim-([\w.-]+)'>(.*?)</tr>", html, re.S)
    assert [r[0] for r in rows] == [c.id for c in paper.CLAIMS]
    assert all(r[1].count("<details>") == 1 and "<ul" not in r[1].split("<details>")[0]
               for r in rows)
    if shutil.which("dot"):
        assert html.count("<svg ") >= 4 and "data-component=\"pump\"" in html
    log = (out / "reproduce.log").read_text()
    assert log.count("[run ") == len(js["metrics"]) and log.count("[range]") == js["range_runs"]
    cap = capsys.readouterr()
    assert cap.err == "" and "range runs" in cap.out and "reproduce.log" in cap.out
    assert len(cap.out.strip().splitlines()) <= 4
    md = (out / "metrics.md").read_text()
    assert all(c.id in md for c in paper.CLAIMS)
