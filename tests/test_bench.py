"""``ehalab bench`` (issue 12 point 4, issue 22 points 1-5): the league runs through
the studies machinery, its rows are the simulate() truth under each table's
sensing, it resumes, league.json has the issue's shape, and the robustness
quantile and the ranking follow their documented rules."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import ehalab
from ehalab.bench import league as bench
from ehalab.bench import sensing as sn
from ehalab.bench import table as tb

ROW_KEYS = {"controller", "rank", "score", "rmse", "max_steady_error", "tv_u", "peak_pressure",
            "energy", "tuning_trials", "training_cases", "u_hf_rms", "p95_steady_error",
            "worst_steady_error", "failures", "score_terms", "pareto", "class"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "b"
    from ehalab.cli import main

    rc = main(["bench", "--quick", "--out", str(out), "--no-progress", "--workers", "2"])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def js(quick):
    return json.loads((quick / "league.json").read_text())


def _table(js, case, sensing):
    (t,) = [t for t in js["tables"] if t["case"] == case and t["sensing"] == sensing]
    return t


def test_league_json_has_the_issues_shape(js):
    # two tables per case, headline first, each row with the issue's keys
    assert [(t["case"], t["sensing"]) for t in js["tables"]] == \
        [(c, s) for c in bench.QUICK_CASES for s in ("x,p1,p2", "ideal")]
    names = {e.name for e in bench.CONTROLLERS}
    for t in js["tables"]:
        assert {r["controller"] for r in t["rows"]} == names
        for r in t["rows"]:
            if r["rank"] is None:
                assert r["na"] and r["score"] is None
                continue
            assert ROW_KEYS <= set(r), (t["case"], r["controller"], ROW_KEYS - set(r))
            assert isinstance(r["tuning_trials"], int) and isinstance(r["training_cases"], list)
            for k in ("rmse", "max_steady_error", "tv_u", "peak_pressure"):
                assert r[k] is None or (np.isfinite(r[k]) and r[k] >= 0), (r["controller"], k)
            # energy over a sine's window may be negative: the sine load drives the pump
            assert r["energy"] is None or np.isfinite(r["energy"])
        ranked = [r for r in t["rows"] if r["rank"] is not None]
        # the ranking: per class, fewer failures first, then the score; the score is the
        # sum of its terms
        for cls in {r["class"] for r in ranked}:
            rs = [r for r in ranked if r["class"] == cls]
            assert [r["rank"] for r in rs] == list(range(1, len(rs) + 1))
            key = [(r["failures"], r["score"]) for r in rs]
            assert key == sorted(key)
        for r in ranked:
            assert r["score"] == pytest.approx(sum(r["score_terms"].values()), abs=1e-9)
        assert any(r["pareto"] for r in ranked)


def test_both_tables_in_md_and_html(quick, js):
    md = (quick / "league.md").read_text()
    html = (quick / "league.html").read_text()
    assert md.count("sensing `x,p1,p2`") == len(bench.QUICK_CASES)
    assert md.count("sensing `ideal`") == len(bench.QUICK_CASES)
    for word in ("| class |", "| Pareto |", "| score |"):
        assert word in md
    for n in {e.name for e in bench.CONTROLLERS}:
        assert f"`{n}`" in md and n in html
    assert "sensing x,p1,p2" in html and "sensing ideal" in html
    assert "<th>Pareto</th>" in html and "<th>score</th>" in html
    # the paper's AFSMC beside the rest of its family and the best other feedback entry
    sec = md.split("## The paper's AFSMC on equal terms", 1)[1].split("\n## ", 1)[0]
    assert sec.count("`afsmc-paper`") == len(bench.QUICK_CASES) - 1   # n/a on the valve
    assert "(best other feedback)" in sec and "AFSMC on equal terms" in html
    assert html.count("data:image/png;base64,") >= 2 and "<script" not in html
    assert (quick / "runs.csv").stat().st_size > 0


def test_rows_are_simulate_under_each_sensing(quick):
    # the nominal row of each table equals a simulate() run with that table's settings:
    # the headline's noisy, quantised position differs from the ideal sensors
    import pandas as pd

    df = pd.read_csv(quick / "runs.csv")
    e = bench.entry("vffpi")
    for sensing in sn.SENSINGS:
        row = df[(df.case == "case3-sine") & (df.controller == "vffpi") &
                 (df.variant == "nominal") & (df.sensing == sensing)].iloc[0]
        ov = {**bench._case_overrides("case3-sine", e, True)[0],
              **sn.sensing_overrides(e, sensing, "case3-sine"), "sensor.seed": 1}
        m = ehalab.simulate("case3-sine", "vffpi", overrides=ov).metrics(2.0)
        assert row["rmse"] == pytest.approx(m["rmse"], rel=1e-9)
        assert row["max_abs_error"] == pytest.approx(m["max_abs_error"], rel=1e-9)
    a, b = (df[(df.case == "case3-sine") & (df.controller == "vffpi") &
               (df.variant == "nominal") & (df.sensing == s)].iloc[0]["rmse"]
            for s in sn.SENSINGS)
    assert a != b


def test_headline_sensing_and_its_variants():
    pid, asmc, arc = (bench.entry(n) for n in ("pid", "asmc-paper", "arc"))
    ov = sn.sensing_overrides(pid, sn.HEADLINE, "case3-sine")
    assert ov["sensor.position_noise"] == 5e-6 and ov["sensor.position_quantum"] == 1e-6
    assert sn.sensing_overrides(pid, sn.IDEAL, "case3-sine") == {}
    # the SMC family reads v and a: it gets its own observer switch on x, p1, p2
    assert any(k.startswith("controller.asmc.") for k in
               sn.sensing_overrides(asmc, sn.HEADLINE, "case3-sine"))
    po = next(v for v in sn.SENSING_VARIANTS if v.name == "position-only")
    assert sn.sensing_overrides(arc, sn.HEADLINE, "case3-sine", po) is None  # needs p1, p2
    n3 = next(v for v in sn.SENSING_VARIANTS if v.name == "noise-x3")
    ov3 = sn.sensing_overrides(pid, sn.HEADLINE, "case3-sine", n3)
    assert ov3["sensor.position_noise"] == pytest.approx(15e-6)
    if ov.get("sensor.pressure_noise"):
        assert ov3["sensor.pressure_noise"] == pytest.approx(3 * ov["sensor.pressure_noise"])


def test_sensing_variant_runs_for_every_entry_of_the_headline(quick, js):
    import pandas as pd

    df = pd.read_csv(quick / "runs.csv")
    n3 = df[df.variant == "sensor noise x3"]
    assert set(n3.sensing) == {"x,p1,p2"}          # the ideal table has no sensing variants
    for t in (t for t in js["tables"] if t["sensing"] == "x,p1,p2"):
        assert "sensor noise x3" in t["robustness_set"]
        for r in (r for r in t["rows"] if r["rank"] is not None):
            assert "sensor noise x3" in r["variants"], (t["case"], r["controller"])
    # three times the noise is not the nominal run
    a = df[(df.case == "case3-sine") & (df.controller == "pid") & (df.sensing == "x,p1,p2")]
    assert (a[a.variant == "nominal"].rmse.iloc[0] != a[a.variant == "sensor noise x3"].rmse.iloc[0])


def test_metrics_window_and_disturbance():
    for e in bench.CONTROLLERS:
        assert bench._case_overrides("case1-step-100kg", e, quick=False)[1] is None
        assert bench._case_overrides("case3-sine", e, quick=False)[1] == bench.T_STEADY
    ov, t_d = bench.disturbance("case1-step-100kg")
    assert t_d == pytest.approx(12.0) and ov["load.times"] == [t_d]
    assert ov["load.values"] == [pytest.approx(1000.0 + bench.DIST_FORCE)]
    assert bench.disturbance("case2-multistep") is None       # the reference moves again
    assert bench.disturbance("case3-sine") is None


def test_own_reference_shaping_on_steps():
    # each entry's own tuned prefilter on steps (0 = none), none on sines
    # (tests/test_bench_tuning.py::test_step_cases_get_each_entrys_own_prefilter)
    for e in bench.CONTROLLERS:
        key = f"controller.{e.builtin}.prefilter_tau"
        ov, t0 = bench._case_overrides("case1-step-100kg", e, quick=False)
        assert ov[key] == e.step_gains.get(key, 0.0) and t0 is None
        ov, t0 = bench._case_overrides("case3-sine", e, quick=False)
        assert key not in ov and t0 == bench.T_STEADY


def test_disturbance_reading_is_the_error_after_the_load_step(quick, js):
    import pandas as pd

    df = pd.read_csv(quick / "runs.csv")
    row = df[(df.case == "case1-step-100kg") & (df.controller == "pid") &
             (df.variant == "load step") & (df.sensing == "ideal")].iloc[0]
    e = bench.entry("pid")
    ov, t_d = bench.disturbance("case1-step-100kg", quick=True)
    r = ehalab.simulate("case1-step-100kg", "pid",
                        overrides={**bench._case_overrides("case1-step-100kg", e, True)[0], **ov})
    t, e_abs = r.t, np.abs(r["x_ref"] - r["x"])
    # by hand from the samples after the load step, and the metric that the league reads
    assert row["max_abs_error"] == pytest.approx(float(np.max(e_abs[t >= t_d - 1e-9])), rel=1e-6)
    assert row["max_abs_error"] == pytest.approx(r.metrics(t_d)["max_abs_error"], rel=1e-9)
    pid = next(r for r in _table(js, "case1-step-100kg", "ideal")["rows"]
               if r["controller"] == "pid")
    assert pid["disturbance_error"] == pytest.approx(row["max_abs_error"])


def test_weighted_p95_counts_every_group_once():
    # three groups of weight 1/3: a run each for nominal and a sensing variant, a
    # 100-draw Monte Carlo with one bad draw. The weighted p95 is the sensing variant's
    # 2 mm (the cumulative weight passes 0.95 there: 1/3 + 1/3 + 1/3 - 1/300), where the
    # pooled p95 over the 102 runs would be the Monte Carlo's 0.1 mm
    groups = {"nominal": [1e-3], "noise x3": [2e-3], "Monte Carlo": [1e-4] * 99 + [0.1]}
    p95, worst, where = tb.robustness(groups)
    assert p95 == pytest.approx(2e-3) and worst == pytest.approx(0.1) and where == "Monte Carlo"
    pooled = np.quantile([x for xs in groups.values() for x in xs], 0.95, method="inverted_cdf")
    assert pooled == pytest.approx(1e-4)


def test_weighted_p95_with_13_groups_is_the_worst_point_or_the_mc_bulk():
    # docs/bench.md: 12 single-run points and a 100-draw Monte Carlo; no point (1/13) may lie
    # above the p95, at most 65 % of the draws may: p95 = max(worst point, MC 35th pct)
    rng = np.random.default_rng(7)
    for _ in range(20):
        pts = rng.lognormal(-7, 1, 12)
        mc = rng.lognormal(-7 + rng.normal(), 1.5, 100)
        groups = {f"p{i}": [x] for i, x in enumerate(pts)} | {"Monte Carlo": list(mc)}
        want = max(pts.max(), np.quantile(mc, 0.35, method="inverted_cdf"))
        assert tb.robustness(groups)[0] == pytest.approx(want, rel=1e-12)


def test_weighted_quantile_with_equal_weights_is_numpys():
    rng = np.random.default_rng(3)
    x = rng.lognormal(size=37)
    for q in (0.0, 0.3, 0.5, 0.95, 1.0):
        assert tb.weighted_quantile(x, np.ones_like(x), q) == pytest.approx(
            np.quantile(x, q, method="inverted_cdf"))
    assert math.isnan(tb.weighted_quantile([], [], 0.5))
    with pytest.raises(ValueError, match="values but"):
        tb.weighted_quantile([1.0], [1.0, 2.0], 0.5)


def test_resume_runs_nothing_new_and_gives_the_same_league(tmp_path):
    # a small bench of its own (reading back the whole quick set's studies costs more)
    kw = {"quick": True, "cases": ["case1-step-100kg"], "controllers": ["pid", "asmc-paper"],
          "progress": False, "workers": 2, "margins": False}
    first = bench.bench(tmp_path / "b", **kw)
    assert first["new_runs"] > 0
    again = bench.bench(tmp_path / "b", resume=True, **kw)
    assert again["new_runs"] == 0
    assert json.loads(json.dumps(again["tables"], default=str)) == \
        json.loads(json.dumps(first["tables"], default=str))


def test_bad_names_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="bench controller 'nope'"):
        bench.bench(tmp_path / "x", quick=True, controllers=["nope"], progress=False)
    with pytest.raises(ValueError, match="bench case 'case9'"):
        bench.bench(tmp_path / "x", quick=True, cases=["case9"], progress=False)


def test_circuit_case_league_has_every_controller_and_its_na_rows(quick, js):
    # valve-cylinder-step (in --quick): the applicable controllers ranked with finite
    # metrics, then every other one as n/a with its reason, none dropped
    c = js["cases"]["valve-cylinder-step"]
    assert c["circuit"] == "valve-cylinder" and c["nominal_model"]["actuator"] == "valve"
    rows = _table(js, "valve-cylinder-step", "ideal")["rows"]
    assert [r["controller"] for r in rows if r["rank"] is None] == \
        [e.name for e in bench.CONTROLLERS if bench.not_applicable(e.name, "valve-cylinder-step")]
    na = {r["controller"]: r["na"] for r in rows if r["rank"] is None}
    # the pump-force models (ARC, MPC) do not cover a valve; the paper's literal gains are rpm
    assert set(na) == {"arc", "mpc", "pid-paper", "asmc-paper", "afsmc-paper"}
    assert "pump" in na["arc"] and "pump" in na["mpc"]
    assert all("paper" in na[n] for n in na if n not in ("arc", "mpc"))
    for r in (r for r in rows if r["rank"] is not None):
        assert r["failures"] == 0, r
        for k in ("max_steady_error", "rmse", "tv_u", "energy", "p95_steady_error"):
            assert r[k] is not None and np.isfinite(r[k]), (r["controller"], k)
        assert 0 < r["energy"]  # the supply delivers energy (no pump on this circuit)
    # the valve circuit has no servo: its spool's dynamics stand in (not in --quick's)
    assert "servo" not in " ".join(c["variants"])
    md = (quick / "league.md").read_text()
    html = (quick / "league.html").read_text()
    cls = {r["controller"]: r["class"] for r in rows}
    for n, why in na.items():
        assert f"| n/a | {cls[n]} | `{n}` | {why} |" in md
        assert why in html or why.replace("'", "&#x27;") in html


def test_least_margin_in_the_paper_cases_rows(js):
    rows = [r for r in _table(js, "case3-sine", "x,p1,p2")["rows"] if r["rank"] is not None]
    least = {r["controller"]: r for r in js["margins"]["least"]}
    for r in rows:
        assert r["margin_point"] == least[r["controller"]]["margin_point"]
    vrows = [r for r in _table(js, "valve-cylinder-step", "x,p1,p2")["rows"]
             if r["rank"] is not None]
    assert all("margin_point" not in r for r in vrows)   # linearised on eha-paper only
