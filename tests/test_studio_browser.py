"""ehalab studio in a real browser (issue 14): Debian's Chromium, headless,
driven by Selenium through chromedriver. Load the page, move a slider, check
that plot and metrics change and equal ``ehalab run`` on the exported TOML to
1e-12, that a bad value shows its message, pin / compare / robustness; the
latency from a slider change to the redrawn plot is measured and written
with a screenshot to the artifact directory (``EHALAB_TEST_ARTIFACTS``,
default ``build/test-artifacts``).

Skipped when Chromium, chromedriver or Selenium are missing, unless
``EHALAB_REQUIRE_BROWSER=1`` (as in ``.ci/run``), which makes that a failure.
"""

import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ehalab
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = Path(os.environ.get("EHALAB_TEST_ARTIFACTS", ROOT / "build" / "test-artifacts"))
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")

_missing = [n for n, ok in [("chromium", CHROMIUM), ("chromedriver", CHROMEDRIVER)] if not ok]
try:
    import selenium  # noqa: F401
    import starlette  # noqa: F401
    import tomli_w  # noqa: F401
    import uvicorn  # noqa: F401
except ImportError as exc:
    _missing.append(exc.name)
if _missing:
    if os.environ.get("EHALAB_REQUIRE_BROWSER"):
        raise RuntimeError(f"browser tests need {', '.join(_missing)}")
    pytest.skip(f"browser tests need {', '.join(_missing)}", allow_module_level=True)

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402
from selenium.webdriver.support.ui import Select  # noqa: E402

from ehalab.studio import background  # noqa: E402

LAMBDA = "controller.afsmc.lambda"
FIELDS = ["t", "x_ref", "x", "u", "omega", "p1", "p2", "s", "r_hat", "f_hat"]


@pytest.fixture(scope="module")
def server():
    with background(workers=2) as (st, url):
        yield st, url


@pytest.fixture(scope="module")
def page(server):
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1500,1100", "--no-first-run", "--disable-extensions",
              "--disable-background-timer-throttling", "--disable-renderer-backgrounding"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        drv.set_script_timeout(90)
        drv.get(server[1] + "/")
        _wait(drv, "return window.studio && window.studio.drawn >= 1")
        yield drv
    finally:
        drv.quit()


def _wait(drv, script, timeout=60.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        v = drv.execute_script(script)
        if v:
            return v
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for: {script}; page error: "
                         f"{drv.execute_script('return window.studio.error')}")


def _settled(drv, drawn=None, errors=None):
    """Wait until no change is pending and no run is in flight (and one more draw
    or error than given happened); the page polls itself, so the test adds no load."""
    cond = "!S.inflight && S.pendingSince === null"
    if drawn is not None:
        cond += f" && (S.drawn > {drawn} || S.errors > {errors})"
    ok = drv.execute_async_script(
        "const done = arguments[arguments.length - 1], S = window.studio, t0 = Date.now();"
        f"(function poll() {{ if ({cond}) done(true); else if (Date.now() - t0 > 60000) done(false);"
        " else setTimeout(poll, 2); })();")
    assert ok, f"timed out; page error: {drv.execute_script('return window.studio.error')}"


def _counts(drv):
    return drv.execute_script("return [window.studio.drawn, window.studio.errors]")


def _last(drv):
    return drv.execute_script(
        "const L = window.studio.last; return {set: L.request.set, controllers: L.request.controllers,"
        " runs: L.runs.map(r => ({controller: r.controller, metrics: r.metrics, series: r.series}))}")


def _slider(drv, key):
    return drv.find_element(By.CSS_SELECTOR, f'.field[data-key="{key}"] input[type=range]')


def _text(drv, key):
    return drv.find_element(By.CSS_SELECTOR, f'.field[data-key="{key}"] input[type=text]')


def _metric_cells(drv):
    """metric name -> [its label, the cells' texts]."""
    return drv.execute_script(
        "return Object.fromEntries([...document.querySelectorAll('#metrics tbody tr')].map(r => "
        "[r.dataset.metric, [...r.children].map(c => c.textContent)]))")


def _close(a, b, rtol=1e-12):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    np.testing.assert_allclose(a, b, rtol=rtol, atol=1e-300)


def _cli_run(toml: Path, out: Path) -> pd.DataFrame:
    subprocess.run([sys.executable, "-m", "ehalab", "run", str(toml), "-o", str(out)],
                   check=True, env=subprocess_env(), capture_output=True, timeout=120)
    return pd.read_parquet(out)


def _move(drv, key, keys, n=1):
    before = _counts(drv)
    sl = _slider(drv, key)
    for _ in range(n):
        sl.send_keys(keys)
    _settled(drv, *before)


# ---------------------------------------------------------------------------
def test_page_draws_the_scenario_with_the_api_numbers(page):
    assert page.execute_script("return window.studio.scenario") == "case3-sine"
    assert Select(page.find_element(By.ID, "circuit")).first_selected_option.text == "eha-paper"
    assert len(page.find_elements(By.CSS_SELECTOR, "#charts .uplot")) == 6
    last = _last(page)
    ref = ehalab.simulate("case3-sine", "afsmc")
    run = last["runs"][0]
    for col in FIELDS:
        _close(run["series"][col], ref[col])
    m = ref.metrics()
    assert run["metrics"].keys() == m.keys()
    for k, v in m.items():
        _close(run["metrics"][k], v)
    cells = _metric_cells(page)
    assert set(cells) == set(m)
    # named for people, in display units (mm, rpm)
    assert cells["iae"][0] == "IAE [mm·s]" and cells["max_abs_error"][0] == "max |e| [mm]"
    assert cells["total_variation_u"][0] == "TV(u) [rpm]"
    assert float(cells["iae"][1]) == pytest.approx(1e3 * m["iae"], rel=1e-3)
    assert float(cells["max_abs_error"][1]) == pytest.approx(1e3 * m["max_abs_error"], rel=1e-3)
    assert float(cells["total_variation_u"][1]) == pytest.approx(
        m["total_variation_u"] * 60 / (2 * np.pi), rel=1e-3)
    # every afsmc gain of the schema has a field (forms built from the schema)
    keys = {k for k in ehalab.model.scenario.schema() if k.startswith("controller.afsmc.")}
    shown = set(page.execute_script("return [...document.querySelectorAll('.field')]"
                                    ".map(f => f.dataset.key)"))
    assert keys <= shown and "plant.load.mass" in shown and "reference.kind" in shown


def test_slider_redraws_and_equals_ehalab_run_on_the_exported_toml(page, tmp_path):
    before = _last(page)
    plot0 = page.execute_script("return Array.from(window.studio.charts[0].plot.data[2])")
    _move(page, LAMBDA, Keys.PAGE_UP)
    after = _last(page)
    lam = after["set"][LAMBDA]
    assert lam != 10.0 and 1.0 <= lam <= 100.0
    assert page.find_element(By.CSS_SELECTOR, f'.field[data-key="{LAMBDA}"]').get_attribute(
        "class").split().count("changed") == 1
    assert after["runs"][0]["metrics"]["iae"] != before["runs"][0]["metrics"]["iae"]
    plot1 = page.execute_script("return Array.from(window.studio.charts[0].plot.data[2])")
    assert plot1 != plot0
    # export the TOML (the button's download), run it through the CLI
    page.find_element(By.CSS_SELECTOR, '[data-export="toml"]').click()
    text = _wait(page, "const e = window.studio.exports.toml; return e && e.text")
    toml = tmp_path / "studio.toml"
    toml.write_text(text)
    df = _cli_run(toml, tmp_path / "run.parquet")
    run = after["runs"][0]
    for col in FIELDS:
        _close(run["series"][col], df[col])
    _close(np.array(plot1), 1e3 * df["x"].to_numpy())  # the drawn curve, in mm
    res = ehalab.simulate(ehalab.load_scenario(toml))
    for k, v in res.metrics().items():
        _close(run["metrics"][k], v)
    # the TOML round-trips: the same scenario values as the page ran
    page_values = page.execute_script("return window.studio.last.values")
    sc = ehalab.load_scenario(toml)
    assert sc[LAMBDA] == lam
    assert {k: sc.values[k] for k in page_values} == page_values


def test_bad_value_shows_its_error_and_recovers(page):
    mass = _text(page, "plant.load.mass")
    before = _counts(page)
    mass.clear()
    mass.send_keys("-5 kg", Keys.ENTER)
    _settled(page, *before)
    err = page.find_element(By.ID, "error")
    assert err.is_displayed()
    assert "plant.load.mass" in err.text and "below the minimum 0.001 kg" in err.text
    assert "bad" in page.find_element(By.CSS_SELECTOR, '.field[data-key="plant.load.mass"]') \
        .get_attribute("class")
    before = _counts(page)
    mass.clear()
    mass.send_keys("120 kg", Keys.ENTER)
    _settled(page, *before)
    assert not page.find_element(By.ID, "error").is_displayed()
    assert _last(page)["set"]["plant.load.mass"] == "120 kg"
    assert page.execute_script("return window.studio.last.values['plant.load.mass']") == 120.0


def test_a_typed_value_gets_a_slider_around_it(page):
    key = "plant.cylinder.coulomb_friction"  # 0 N on [0, 1e9]: no scale to guess
    page.find_element(By.CSS_SELECTOR, '[data-group="plant.cylinder"] > summary').click()
    assert not page.find_elements(By.CSS_SELECTOR, f'.field[data-key="{key}"] input[type=range]')
    before = _counts(page)
    box = _text(page, key)
    box.clear()
    box.send_keys("50 N", Keys.ENTER)
    _settled(page, *before)
    assert page.execute_script("return window.studio.last.values[arguments[0]]", key) == 50.0
    sl = _slider(page, key)
    assert float(sl.get_attribute("value")) == pytest.approx(500, abs=1)  # log [5, 500] N
    before = _counts(page)
    box = _text(page, key)
    box.clear()
    box.send_keys("0", Keys.ENTER)  # back to the scenario's value for the next tests
    _settled(page, *before)


def test_latency_from_slider_to_redrawn_plot(page, server):
    """Measured, not asserted (speed lives in benchmarks/README.md): written to
    studio-latency.json in the artifact directory. Six moves here (three each way: each
    one redrawn once, with a positive latency); benchmarks/bench_studio.py measures the
    latency over its own number of moves (50) through EHALAB_STUDIO_MOVES."""
    page.execute_script("window.studio.latencies = []; window.studio.timings = []")
    n = int(os.environ.get("EHALAB_STUDIO_MOVES", "6"))
    for i in range(n):
        _move(page, LAMBDA, Keys.ARROW_RIGHT if i % 2 == 0 else Keys.ARROW_LEFT)
    lat = page.execute_script("return window.studio.latencies")
    parts = page.execute_script("return window.studio.timings")
    assert len(lat) == n and all(v > 0 for v in lat)
    # a drag: 30 key repeats without waiting; superseded runs are dropped, not queued
    page.execute_script("window.studio.latencies = []")
    before = _counts(page)
    st = server[0]
    st.peak = 0
    sl = _slider(page, LAMBDA)
    for _ in range(30):
        sl.send_keys(Keys.ARROW_RIGHT)
    _settled(page, *before)
    assert st.peak == 1  # never two runs of the page at once: nothing queued on the server
    drag_draws = page.execute_script("return window.studio.latencies.length")
    final = _last(page)["set"][LAMBDA]
    shown = float(_text(page, LAMBDA).get_attribute("value"))
    assert final == shown  # the last state was run
    assert 1 <= drag_draws <= 30
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    out = {"scenario": "case3-sine (20 s, 10 ms, afsmc)", "moves": n,
           "median_ms": statistics.median(lat), "p90_ms": float(np.percentile(lat, 90)),
           "max_ms": max(lat), "all_ms": lat,
           "median_parts_ms": {k: statistics.median(p[k] for p in parts) for k in parts[0]},
           "drag_keys": 30, "drag_runs": drag_draws,
           "cpus": os.cpu_count(), "load_avg": os.getloadavg()}
    (ARTIFACTS / "studio-latency.json").write_text(json.dumps(out, indent=1))
    print(f"\nstudio latency: median {out['median_ms']:.0f} ms, p90 {out['p90_ms']:.0f} ms, "
          f"max {out['max_ms']:.0f} ms over {n} moves (load average {out['load_avg'][0]:.1f}); "
          f"median parts {out['median_parts_ms']}")


def test_pin_compare_and_robustness_band(page):
    page.find_element(By.ID, "pin").click()
    _move(page, LAMBDA, Keys.PAGE_DOWN)
    labels = page.execute_script("return window.studio.charts[0].plot.series.map(s => s.label)")
    assert "x (pinned afsmc)" in labels and "x (afsmc)" in labels
    before = _counts(page)
    Select(page.find_element(By.ID, "ctrl-b")).select_by_value("asmc")
    _settled(page, *before)
    last = _last(page)
    assert last["controllers"] == ["afsmc", "asmc"]
    head = page.execute_script("return [...document.querySelectorAll('#metrics th')]"
                               ".map(t => t.textContent)")
    assert head[1:4] == ["afsmc", "asmc", "pinned afsmc"]
    sc = ehalab.load_scenario("case3-sine", {k: v for k, v in last["set"].items()})
    other = ehalab.simulate(sc, "asmc")
    _close(last["runs"][1]["series"]["x"], other["x"])
    for k, v in other.metrics().items():
        _close(last["runs"][1]["metrics"][k], v)
    # the robustness band: 20 draws through the studies machinery (2 worker processes)
    page.find_element(By.CSS_SELECTOR, "#robust summary").click()
    runs = page.find_element(By.ID, "mc-runs")
    runs.clear()
    runs.send_keys("20")
    page.find_element(By.ID, "mc-run").click()
    _wait(page, "return window.studio.band && window.studio.band.ok === 20", timeout=180)
    labels = page.execute_script("return window.studio.charts[0].plot.series.map(s => s.label)")
    assert "MC 95 % (afsmc)" in labels
    legend = page.execute_script(
        "return [...window.studio.charts[0].plot.root.querySelectorAll('.u-legend .u-series')]"
        ".filter(r => r.style.display !== 'none').map(r => r.textContent.trim())")
    assert [t for t in legend if "MC" in t] == ["MC min / 5 % / 95 % / max (afsmc, 20 draws)"]
    band = page.execute_script("return window.studio.band.band")
    q = np.array([band[k] for k in ("min", "p5", "p50", "p95", "max")])
    assert q.shape == (5, len(last["runs"][0]["series"]["t"]))
    assert np.all(np.diff(q, axis=0) >= 0) and np.ptp(q[4] - q[0]) > 0  # ordered, not flat
    head = page.execute_script("return [...document.querySelectorAll('#metrics th')]"
                               ".map(t => t.textContent)")
    assert "MC mean (afsmc)" in head
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.execute_script("window.scrollTo(0, 0)")
    assert page.save_screenshot(str(ARTIFACTS / "studio.png"))
    assert (ARTIFACTS / "studio.png").stat().st_size > 10_000


def test_switching_scenario_rebuilds_the_forms(page):
    before = _counts(page)
    Select(page.find_element(By.ID, "scenario")).select_by_value("openloop-speed-profile")
    _settled(page, *before)
    last = _last(page)
    assert last["set"] == {} and last["controllers"] == ["openloop"]
    groups = page.execute_script("return [...document.querySelectorAll('#forms details')]"
                                 ".map(d => d.dataset.group)")
    assert groups[0] == "controller.openloop" and "command" in groups
    assert "controller.afsmc" not in groups
    ref = ehalab.simulate("openloop-speed-profile", "openloop")
    _close(last["runs"][0]["series"]["omega"], ref["omega"])
    # another circuit: its keys, its columns, its panels
    for name, circuit, group in [("eha-accumulator-step", "eha-accumulator", "plant.accumulator"),
                                 ("valve-cylinder-step", "valve-cylinder", "plant.valve")]:
        before = _counts(page)
        Select(page.find_element(By.ID, "scenario")).select_by_value(name)
        _settled(page, *before)
        assert page.execute_script("return window.studio.error") is None
        assert Select(page.find_element(By.ID, "circuit")).first_selected_option.text == circuit
        groups = page.execute_script("return [...document.querySelectorAll('#forms details')]"
                                     ".map(d => d.dataset.group)")
        assert group in groups
        last = _last(page)
        ref = ehalab.simulate(name, last["controllers"][0])
        _close(last["runs"][0]["series"]["x"], ref["x"])
        titles = page.execute_script("return window.studio.state.panels.map(p => p.title)")
        labels = page.execute_script("return window.studio.charts[3].plot.series.map(s => s.label)")
        if circuit == "eha-accumulator":
            _close(last["runs"][0]["series"]["p_acc"], ref["p_acc"])
            assert f"p_acc ({last['controllers'][0]})" in labels
        else:
            assert "Command" in titles and "Pump speed" not in titles
    # back to case3-sine, as the module started
    before = _counts(page)
    Select(page.find_element(By.ID, "scenario")).select_by_value("case3-sine")
    _settled(page, *before)
    assert _last(page)["controllers"] == ["afsmc"]


# ---------------------------------------------------------------------------
# issue 24: grouped keys with search, engineering units, widgets, the circuit drawing
def _visible_keys(drv):
    return drv.execute_script(
        "return [...document.querySelectorAll('#forms .field')].filter(f => !f.hidden && "
        "!f.closest('details').hidden).map(f => f.dataset.key)")


def test_groups_search_and_widgets(page):
    groups = page.execute_script(
        "return [...document.querySelectorAll('#forms details')].map(d => "
        "[d.dataset.group, d.querySelector('.gtitle').textContent])")
    titles = dict(groups)
    assert titles["controller.afsmc"] == "AFSMC gains"
    assert titles["plant.pocv"].startswith("pocv1, pocv2 (pilot-operated check valve")
    # every group's keys are under it, none elsewhere
    for g, _ in groups:
        keys = page.execute_script(
            "return [...document.querySelector(`#forms details[data-group='${arguments[0]}']`)"
            ".querySelectorAll('.field')].map(f => f.dataset.key)", g)
        assert keys and all(k.startswith(g + ".") or "." not in g for k in keys), g
    # full labels: nothing cut off (the label's text fits its box)
    cut = page.execute_script(
        "return [...document.querySelectorAll('#forms details[open] .field label')]"
        ".filter(l => l.scrollWidth > l.clientWidth + 1).map(l => l.textContent)")
    assert cut == []
    search = page.find_element(By.ID, "search")
    search.send_keys("bulk modulus")
    meta = page.execute_script("return window.studio.meta.keys.map(k => [k.key, k.label, k.doc])")
    shown = set(page.execute_script("return [...document.querySelectorAll('#forms .field')]"
                                    ".map(f => f.dataset.key)"))
    want = [k for k, lab, doc in meta if k in shown
            and all(w in f"{k} {lab} {doc}".lower() for w in ("bulk", "modulus"))]
    assert "plant.fluid.bulk_modulus" in want and len(want) < 6
    assert sorted(_visible_keys(page)) == sorted(want)
    assert page.execute_script(
        "return document.querySelector('#forms details[data-group=\"plant.fluid\"]').open")
    assert page.find_element(By.ID, "search-count").text == f"{len(want)} keys"
    search.clear()
    search.send_keys("saturation")  # words of the descriptions match too
    vis = _visible_keys(page)
    assert "controller.afsmc.freeze_on_saturation" in vis and len(vis) < 10
    page.execute_script("const s = document.getElementById('search'); s.value = '';"
                        "s.dispatchEvent(new Event('input'))")
    assert len(_visible_keys(page)) > 60
    # widgets: a 0/1 flag is a switch, an integer a stepper, a text with choices a menu
    row = '.field[data-key="controller.afsmc.freeze_on_saturation"]'
    box = page.find_element(By.CSS_SELECTOR, f"{row} input[type=checkbox]")
    assert box.is_selected() and not page.find_elements(By.CSS_SELECTOR, f"{row} input[type=range]")
    before = _counts(page)
    page.find_element(By.CSS_SELECTOR, f"{row} .switch span").click()
    _settled(page, *before)
    assert _last(page)["set"]["controller.afsmc.freeze_on_saturation"] == 0
    assert page.execute_script(
        "return window.studio.last.values['controller.afsmc.freeze_on_saturation']") == 0
    before = _counts(page)
    page.find_element(By.CSS_SELECTOR, f"{row} .switch span").click()
    _settled(page, *before)
    assert _last(page)["set"]["controller.afsmc.freeze_on_saturation"] == 1
    page.find_element(By.CSS_SELECTOR, '[data-group="sim"] > summary').click()
    step = page.find_element(By.CSS_SELECTOR, '.field[data-key="sim.max_steps"] input')
    assert step.get_attribute("type") == "number" and step.get_attribute("step") == "1"
    assert page.find_elements(By.CSS_SELECTOR, '.field[data-key="sim.solver"] select')


def test_engineering_units_round_trip(page, tmp_path):
    key = "plant.pocv.pilot_pressure"
    page.find_element(By.CSS_SELECTOR, '[data-group="plant.pocv"] > summary').click()
    unit = page.find_element(By.CSS_SELECTOR, f'.field[data-key="{key}"] .unit').text
    assert unit == "bar"
    si = page.execute_script("return window.studio.state.values[arguments[0]]", key)
    assert float(_text(page, key).get_attribute("value")) == pytest.approx(si / 1e5)
    # the SI-shown keys of the complaint, now in engineering units
    shown = page.execute_script(
        "return Object.fromEntries(window.studio.meta.keys.map(k => [k.key, k.dlabel]))")
    assert shown["plant.cylinder.stroke"] == "mm" and shown["plant.fluid.bulk_modulus"] == "GPa"
    assert shown["plant.pump.displacement"] == "cm³/rev"
    assert shown["controller.pid.kp"] == "rpm/mm" and shown["plant.servo.max_speed"] == "rpm"
    assert shown["controller.afsmc.observer_bandwidth"] == "rad/s"  # a frequency, not a speed
    for typed, want, field_text in [("3 bar", 3e5, "3"), ("2.5", 2.5e5, "2.5"),
                                    ("0.4 MPa", 4e5, "4")]:
        before = _counts(page)
        box = _text(page, key)
        box.clear()
        box.send_keys(typed, Keys.ENTER)
        _settled(page, *before)
        assert page.execute_script("return window.studio.error") is None
        assert page.execute_script("return window.studio.last.values[arguments[0]]", key) \
            == pytest.approx(want, rel=1e-12)
        assert _text(page, key).get_attribute("value") == field_text
    before = _counts(page)
    box = _text(page, key)
    box.clear()
    box.send_keys("3 bar", Keys.ENTER)
    _settled(page, *before)
    page.execute_script("window.studio.exports.toml = null")
    page.find_element(By.CSS_SELECTOR, '[data-export="toml"]').click()
    text = _wait(page, "const e = window.studio.exports.toml; return e && e.text")
    assert '"3 bar"' in text
    toml = tmp_path / "units.toml"
    toml.write_text(text)
    assert ehalab.load_scenario(toml)[key] == 3e5
    # a slider in display units: its window is the SI window over the factor (bar)
    sl = page.execute_script(
        "const r = document.querySelector(`.field[data-key='plant.load.mass'] input[type=range]`);"
        "return r && r.slider")
    assert sl is not None
    st = page.execute_script("return window.studio.state.sliders['plant.cylinder.stroke']")
    r = page.execute_script(
        "return document.querySelector(`.field[data-key='plant.cylinder.stroke'] "
        "input[type=range]`).slider")
    assert r["lo"] == pytest.approx(st["lo"] * 1e3) and r["hi"] == pytest.approx(st["hi"] * 1e3)


def test_circuit_drawing_beside_the_plots_opens_a_component(page):
    comps = page.execute_script(
        "return [...document.querySelectorAll('#drawing g.comp')].map(g => g.dataset.component)")
    net = [ln.split()[2] for ln in ehalab.load_scenario("case3-sine").circuit.netlist.splitlines()
           if ln.startswith("comp ")]
    assert set(net) <= set(comps)
    # beside the plots: the drawing's box is right of the metrics and above the charts
    fig = page.find_element(By.ID, "circuit-view").rect
    charts = page.find_element(By.ID, "charts").rect
    assert fig["width"] > 300 and fig["y"] + fig["height"] <= charts["y"] + 1
    page.execute_script("document.querySelector('#forms details[data-group=\"plant.pump\"]')"
                        ".open = false")
    page.find_element(By.CSS_SELECTOR, '#drawing g.comp[data-component="pump"]').click()
    assert page.execute_script("return window.studio.opened") == {
        "component": "pump", "groups": ["plant.pump"]}
    det = page.find_element(By.CSS_SELECTOR, '#forms details[data-group="plant.pump"]')
    assert det.get_attribute("open") is not None
    top, height = page.execute_script("return [arguments[0].getBoundingClientRect().top, "
                                      "window.innerHeight]", det)
    assert 40 <= top < height - 100  # scrolled into view, in the key panel only
    assert page.execute_script("return window.scrollY") == 0
    page.find_element(By.CSS_SELECTOR, '#drawing g.comp[data-component="line1"]').click()
    assert page.execute_script("return window.studio.opened.groups") == ["plant.line1",
                                                                          "plant.initial"]
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    assert page.save_screenshot(str(ARTIFACTS / "studio-circuit.png"))
    # another circuit: its own drawing
    before = _counts(page)
    Select(page.find_element(By.ID, "scenario")).select_by_value("valve-cylinder-step")
    _settled(page, *before)
    comps = page.execute_script(
        "return [...document.querySelectorAll('#drawing g.comp')].map(g => g.dataset.component)")
    assert "valve" in comps and "pump" not in comps
    cells = _metric_cells(page)
    assert cells["total_variation_u"][0] == "TV(u) [-]"  # the spool command's own unit
    before = _counts(page)
    Select(page.find_element(By.ID, "scenario")).select_by_value("case3-sine")
    _settled(page, *before)
