"""ehalab studio, the server side (issue 14): the API against ehalab.simulate
and the scenario schema, the security checks, the limits, the exports, the
robustness view against a direct Monte Carlo study, and the command line."""

import base64
import io
import json
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
pytest.importorskip("tomli_w")
pytest.importorskip("httpx")

import httpx  # noqa: E402

import ehalab  # noqa: E402
from conftest import subprocess_env  # noqa: E402
from ehalab import studies  # noqa: E402
from ehalab.model.scenario import schema  # noqa: E402
from ehalab.studio import Limits, api, background  # noqa: E402


def _f64(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f8")


@pytest.fixture(scope="module")
def live():
    with background() as (st, url):
        yield st, url


@pytest.fixture(scope="module")
def studio(live):
    return live[0]


@pytest.fixture(scope="module")
def client(live):
    st, url = live
    with httpx.Client(base_url=url, headers={"X-Studio-Token": st.token}, timeout=60) as c:
        yield c


def _run(c, **body):
    return c.post("/api/run", json=body)


# ---------------------------------------------------------------------------
# the page and its forms come from the schema
# ---------------------------------------------------------------------------
def test_index_carries_the_token_and_loads_only_local_assets(client, studio):
    r = client.get("/")
    assert r.status_code == 200
    assert studio.token in r.text
    assert "http://" not in r.text and "https://" not in r.text  # nothing from a CDN
    assert "default-src 'self'" in r.headers["content-security-policy"]
    for path in ("/static/studio.js", "/static/studio.css", "/static/vendor/uPlot.iife.min.js",
                 "/static/vendor/uPlot.min.css", "/static/vendor/uPlot.LICENSE"):
        assert client.get(path).status_code == 200, path
    assert "MIT" in client.get("/static/vendor/uPlot.LICENSE").text


def test_forms_list_every_schema_key(client):
    m = client.get("/api/meta").json()
    keys = client.get("/api/scenario?name=case3-sine").json()["keys"]
    menus = {"name", "description", "preset", "circuit", "default_controller", "compare"}
    assert {k["key"] for k in keys} == set(schema()) - menus
    lam = next(k for k in keys if k["key"] == "controller.afsmc.lambda")
    assert (lam["unit"], lam["group"], lam["lo"], lam["hi"]) == ("1/s", "controller.afsmc", 1e-6, 1e6)
    assert "case3-sine" in m["scenarios"] and m["first"] == "case3-sine"
    assert set(m["controllers"]) == {"openloop", "pid", "smc", "asmc", "afsmc", "adrc", "arc",
                                     "vffpi", "mpc"}
    assert "eha-paper" in m["circuits"]


def test_circuits_are_picked_from_the_bundled_ones(client, tmp_path):
    from ehalab.model.circuit import list_circuits

    for name in list_circuits():
        st = client.get(f"/api/scenario?name=case3-sine&circuit={name}").json()
        assert st["circuit"] == name and st["keys"]
        assert _run(client, scenario="case3-sine", set={"circuit": name,
                                                       "sim.duration": "0.1 s"}).status_code == 200
    evil = tmp_path / "c.toml"
    evil.write_text("x = 1\n")
    for bad in (str(evil), "../../etc/passwd", "no-such-circuit"):
        r = _run(client, scenario="case3-sine", set={"circuit": bad})
        assert r.status_code == 400 and r.json()["key"] == "circuit", r.text
        err = r.json()["error"]
        assert "the studio offers " in err and all(n in err for n in list_circuits()), err
        r = client.get(f"/api/scenario?name=case3-sine&circuit={bad}")
        assert r.status_code == 400


@pytest.mark.parametrize("key, value, expect", [
    ("controller.afsmc.lambda", 10.0, {"lo": 1.0, "hi": 100.0, "log": True}),   # 12 decades
    ("controller.afsmc.sensing", 0.0, {"lo": 0.0, "hi": 1.0, "log": False}),    # a flag
    ("plant.pump.volumetric_efficiency", 0.95, {"lo": 0.01, "hi": 1.0, "log": False}),
    ("controller.pid.kp", -5.0, {"lo": -50.0, "hi": -0.5, "log": True}),        # sign kept
    ("controller.afsmc.sigma_r", 0.0, None),                                      # 0 on [0, 1e6]
    ("plant.load.mass", 100.0, {"lo": 10.0, "hi": 1000.0, "log": True}),
    ("plant.fluid.bulk_modulus", 2e10, {"lo": 2e9, "hi": 1e11, "log": True}),    # clipped to hi
    ("plant.cylinder.rod_diameter", 0.01, {"lo": 0.001, "hi": 0.1, "log": True}),  # [0, 10] m
    ("sensor.position_noise", 0.0, None),                                         # 0 m on [0, 1]
    ("plant.fluid.air_fraction", 0.0, {"lo": 0.0, "hi": 0.5, "log": False}),     # a fraction
])
def test_slider_ranges_follow_the_schema(key, value, expect):
    assert api._slider(schema()[key], value) == expect


# ---------------------------------------------------------------------------
# runs: the same numbers as ehalab.simulate
# ---------------------------------------------------------------------------
def test_run_equals_simulate_exactly(client):
    over = {"controller.afsmc.lambda": 12.5, "plant.load.mass": "130 kg"}
    r = _run(client, scenario="case3-sine", controllers=["afsmc", "pid"], set=over, seq=1)
    assert r.status_code == 200, r.text
    j = r.json()
    assert [run["controller"] for run in j["runs"]] == ["afsmc", "pid"]
    assert j["values"]["plant.load.mass"] == 130.0
    for run in j["runs"]:
        ref = ehalab.simulate("case3-sine", run["controller"], overrides=over)
        assert set(run["series"]) == {c for c in api.SERIES if c in ref.data}
        for col in run["series"]:
            np.testing.assert_array_equal(_f64(run["series"][col]), ref[col], err_msg=col)
        assert run["metrics"] == ref.metrics()


def test_reference_and_load_editors_go_through_the_schema(client):
    over = {"reference.kind": "steps", "reference.times": [0, "2 s"],
            "reference.values": ["50 mm", "70 mm"], "load.kind": "const", "load.offset": "500 N",
            "sim.duration": "4 s"}
    j = _run(client, scenario="case3-sine", controllers=["pid"], set=over).json()
    assert j["values"]["reference.values"] == [0.05, 0.07]
    x_ref = _f64(j["runs"][0]["series"]["x_ref"])
    t = _f64(j["runs"][0]["series"]["t"])
    assert x_ref[t < 2].max() == 0.05 and x_ref[t >= 2].min() == 0.07


@pytest.mark.parametrize("over, key, words", [
    ({"plant.load.mass": "-5 kg"}, "plant.load.mass", ["below the minimum", "0.001 kg"]),
    ({"controller.afsmc.lambda": "fast"}, "controller.afsmc.lambda", ["fast"]),
    ({"plant.load.mas": 100}, "plant.load.mas", ["unknown key", "plant.load.mass"]),
    ({"plant.load.mass": True}, "plant.load.mass", ["expected a number"]),
    ({"plant.load.mass": None}, "plant.load.mass", ["expected a number"]),
    ({"reference.times": [[1]]}, "reference.times", ["expected a number"]),
    ({"plant.cylinder.rod_diameter": "30 mm"}, "plant.cylinder.rod_diameter", ["smaller than"]),
    ({"sim.duration": "1e6 s"}, "sim.duration", ["above the studio's limit", "120 s"]),
    ({"sim.duration": "100 s", "sim.sample_time": "1 ms"}, "sim.sample_time", ["samples"]),
    ({"default_controller": "pid"}, "default_controller", ["menus"]),
])
def test_bad_values_give_one_clear_message(client, over, key, words):
    r = _run(client, scenario="case3-sine", set=over)
    assert r.status_code == 400
    j = r.json()
    assert j["key"] == key
    for w in words:
        assert w in j["error"], j["error"]
    assert "Traceback" not in r.text


@pytest.mark.parametrize("body, words", [
    ({"scenario": "../../etc/passwd"}, ["not one of", "case3-sine"]),
    ({"controllers": ["examples/custom_controller.py:FeedforwardPI"]}, ["built-in"]),
    ({"controllers": ["pid", "pid"]}, ["two different"]),
    ({"controllers": ["pid", "smc", "afsmc"]}, ["one or two"]),
    ({"set": [1, 2]}, ["must be an object"]),
    ({"evil": 1}, ["unknown request field"]),
    ({"seq": -1}, ["seq"]),
])
def test_bad_requests_are_refused(client, body, words):
    r = _run(client, **body)
    assert r.status_code == 400
    for w in words:
        assert w in r.json()["error"]


def test_a_failed_run_names_time_and_state(client):
    # one integrator step per sample cannot reach the next sample: the core stops the run
    r = _run(client, scenario="case1-step-100kg", controllers=["pid"],
             set={"sim.max_steps": 1, "sim.duration": "1 s"})
    assert r.status_code == 422
    msg = r.json()["error"]
    assert msg.startswith("pid: simulation failed at t = ") and "state: x = " in msg, msg


# ---------------------------------------------------------------------------
# security
# ---------------------------------------------------------------------------
def test_token_origin_host_and_content_type_are_checked(client, studio):
    ok = {"scenario": "case3-sine", "set": {"sim.duration": "0.1 s"}}
    assert client.post("/api/run", json=ok).status_code == 200
    assert client.post("/api/run", json=ok, headers={"X-Studio-Token": "x"}).status_code == 403
    r = client.post("/api/run", json=ok, headers={"Origin": "http://evil.example"})
    assert r.status_code == 403 and "cross-site" in r.json()["error"]
    own = str(client.base_url).rstrip("/")
    assert client.post("/api/run", json=ok, headers={"Origin": own}).status_code == 200
    r = client.post("/api/run", json=ok, headers={"Host": "evil.example:8765"})
    assert r.status_code == 403 and "rebinding" in r.json()["error"]
    assert client.get("/", headers={"Host": "evil.example"}).status_code == 403
    r = client.post("/api/run", content=json.dumps(ok), headers={"Content-Type": "text/plain"})
    assert r.status_code == 415
    r = client.post("/api/run", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 400 and "not JSON" in r.json()["error"]


def test_request_size_is_limited(client, studio):
    big = {"set": {"reference.times": list(range(20000))}}
    r = client.post("/api/run", json=big)
    assert r.status_code == 413 and str(studio.limits.max_body) in r.json()["error"]

    def chunks():  # no Content-Length: the stream is cut at the limit
        yield b'{"set": {"description": "'
        for _ in range(100):
            yield b"x" * 1024

    r = client.post("/api/run", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413


def test_concurrent_runs_are_limited():
    with background(limits=Limits(max_concurrent=1)) as (st, url):
        assert st.slots.acquire(timeout=1)  # one run in progress
        try:
            r = httpx.post(url + "/api/run", json={"set": {"sim.duration": "0.1 s"}},
                           headers={"X-Studio-Token": st.token}, timeout=30)
        finally:
            st.slots.release()
        assert r.status_code == 429 and "busy" in r.json()["error"]


def test_superseded_requests_are_dropped(client):
    new = _run(client, set={"sim.duration": "0.1 s"}, client="page1", seq=10).json()
    assert "runs" in new
    old = _run(client, set={"sim.duration": "0.1 s"}, client="page1", seq=9).json()
    assert (old["seq"], old["superseded"], "runs" in old) == (9, True, False)


# ---------------------------------------------------------------------------
# exports
# ---------------------------------------------------------------------------
OVER = {"controller.afsmc.lambda": 13.7, "reference.amplitude": "25 mm", "plant.load.mass": 111.5}


def test_toml_export_reproduces_the_run(client, tmp_path):
    r = client.post("/api/export/toml", json={"scenario": "case3-sine", "controllers": ["afsmc"],
                                              "set": OVER})
    assert r.status_code == 200
    assert r.headers["content-disposition"] == 'attachment; filename="case3-sine-afsmc.toml"'
    path = tmp_path / "s.toml"
    path.write_bytes(r.content)
    sc = ehalab.load_scenario(path)
    page = _run(client, scenario="case3-sine", controllers=["afsmc"], set=OVER).json()
    assert sc.values == page["values"] | {k: sc.values[k] for k in sc.values if k not in page["values"]}
    res = ehalab.simulate(path)  # default_controller = the page's controller
    assert res.controller == "afsmc"
    for col in page["runs"][0]["series"]:
        np.testing.assert_array_equal(res[col], _f64(page["runs"][0]["series"][col]))


def test_csv_parquet_png_svg_exports(client):
    body = {"scenario": "case3-sine", "controllers": ["afsmc"], "set": OVER}
    ref = ehalab.simulate("case3-sine", "afsmc", overrides=OVER).to_dataframe()
    r = client.post("/api/export/csv", json=body)
    df = pd.read_csv(io.BytesIO(r.content))
    assert list(df.columns) == list(ref.columns)
    np.testing.assert_allclose(df["x"], ref["x"], rtol=1e-9)
    pytest.importorskip("pyarrow")
    r = client.post("/api/export/parquet", json=body)
    pd.testing.assert_frame_equal(pd.read_parquet(io.BytesIO(r.content)), ref)
    pin = {"scenario": "case3-sine", "controllers": ["pid"], "set": {}}
    r = client.post("/api/export/png", json={**body, "controllers": ["afsmc", "pid"], "pin": pin})
    assert r.status_code == 200 and r.content[:8] == b"\x89PNG\r\n\x1a\n"
    r = client.post("/api/export/svg", json=body)
    assert r.status_code == 200 and b"<svg" in r.content[:1000]
    assert r.headers["content-type"].startswith("image/svg+xml")
    # the energy ledger as a Sankey diagram (docs/energy.md)
    r = client.post("/api/export/energy", json=body)
    assert r.status_code == 200 and r.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert "energy.png" in r.headers["content-disposition"]


def test_figure_export_draws_the_robustness_band(client):
    body = {"scenario": "case1-step-100kg", "controllers": ["pid"], "set": {"sim.duration": "1 s"}}
    plain = client.post("/api/export/svg", json=body)
    mc = {**body, "dists": ["plant.load.mass=uniform(80kg,130kg)"], "runs": 4, "seed": 1}
    banded = client.post("/api/export/svg", json=mc)
    assert plain.status_code == banded.status_code == 200
    assert banded.content.count(b"<path") > plain.content.count(b"<path")  # the two bands
    r = client.post("/api/export/png", json={**mc, "dists": ["plant.load.mass=gauss(1,2)"]})
    assert r.status_code == 400 and "dists" in r.json()["error"]


# ---------------------------------------------------------------------------
# robustness view
# ---------------------------------------------------------------------------
def test_robustness_band_is_the_monte_carlo_study(studio):
    body = {"scenario": "case1-step-100kg", "controllers": ["pid"],
            "set": {"sim.duration": "2 s"}, "runs": 12, "seed": 3,
            "dists": ["plant.load.mass=uniform(80kg,130kg)",
                      "plant.fluid.bulk_modulus=normal(1.5GPa,10%)"]}
    req = api.parse_request(body, studio.catalogue, studio.limits, robust=True)
    out = api.robustness_payload(req, studies.SerialExecutor())
    assert (out["runs"], out["ok"]) == (12, 12)
    mc = studies.montecarlo(req.scenario, "pid", runs=12, dists=body["dists"], seed=3,
                            executor="serial", progress=False)
    runs = [ehalab.simulate(req.scenario, "pid", overrides={
        "plant.load.mass": row["plant.load.mass"],
        "plant.fluid.bulk_modulus": row["plant.fluid.bulk_modulus"],
        "sensor.seed": int(row["seed"])}) for _, row in mc.df.iterrows()]
    xs = np.array([r["x"] for r in runs])
    np.testing.assert_allclose(_f64(out["band"]["p95"]), np.percentile(xs, 95, axis=0), rtol=1e-12)
    np.testing.assert_allclose(_f64(out["band"]["min"]), xs.min(axis=0), rtol=1e-12)
    np.testing.assert_allclose(out["metrics"]["iae"]["mean"], mc.df["iae"].mean(), rtol=1e-12)


def test_robustness_request_limits(client, studio):
    for body, word in [({"dists": []}, "dists"), ({"dists": ["x"], "runs": 10_000}, "runs"),
                       ({"dists": ["plant.load.mass=gauss(1,2)"], "runs": 5}, "dists")]:
        r = client.post("/api/robustness", json=body)
        assert r.status_code == 400 and word in r.json()["error"], r.text


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------
def test_cli_serves_on_loopback_and_stops_on_ctrl_c():
    p = subprocess.Popen([sys.executable, "-m", "ehalab", "studio", "case1-step-100kg",
                          "--no-browser", "--port", "0"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=subprocess_env())
    try:
        line = p.stdout.readline()
        assert line.startswith("ehalab studio: http://127.0.0.1:"), line
        url = line.split()[2]
        for _ in range(100):
            try:
                r = httpx.get(url + "api/meta", timeout=2)
                break
            except httpx.TransportError:
                time.sleep(0.1)
        assert r.json()["first"] == "case1-step-100kg"
    finally:
        p.send_signal(2)  # SIGINT, as Ctrl+C
        try:
            rc = p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            raise
    assert rc == 0, p.stderr.read()


def test_cli_warns_when_opened_to_a_network(monkeypatch, capsys):
    import ehalab.studio as studio_mod

    bound = []
    real_bind = studio_mod._bind

    def fake_bind(host, port):  # the test itself listens on loopback only
        bound.append(host)
        return real_bind("127.0.0.1", 0)

    monkeypatch.setattr(studio_mod, "_bind", fake_bind)
    monkeypatch.setattr(studio_mod.uvicorn.Server, "run", lambda self, sockets=None: None)
    from ehalab.cli import main

    assert main(["studio", "--host", "0.0.0.0", "--no-browser"]) == 0
    err = capsys.readouterr().err
    assert bound == ["0.0.0.0"] and "WARNING" in err and "open to the network" in err


def test_cli_port_in_use_is_a_clear_error(capsys):
    import socket

    from ehalab.cli import main

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        rc = main(["studio", "--no-browser", "--port", str(s.getsockname()[1])])
    assert rc == 2
    assert "cannot listen there" in capsys.readouterr().err


def test_missing_extra_is_one_line(monkeypatch, capsys):
    from ehalab.cli import main

    for mod in [m for m in sys.modules if m.startswith("ehalab.studio")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "uvicorn", None)
    with pytest.raises(ImportError, match=r'pip install "ehalab\[studio\]"'):
        import ehalab.studio  # noqa: F401
    assert main(["studio", "--no-browser"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['ehalab: error: ehalab studio needs uvicorn: pip install "ehalab[studio]"']


def test_a_scenario_file_given_on_the_command_line_comes_first(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\ndefault_controller = "pid"\n[sim]\nduration = "1 s"\n')
    cat = api.Catalogue(path)
    assert cat.labels()[0] == "mine" and "case3-sine" in cat.labels()
    req = api.parse_request({"scenario": "mine", "set": {"plant.load.mass": "90 kg"}}, cat,
                            Limits())
    assert req.controllers == ["pid"] and req.scenario["sim.duration"] == 1.0
    ref = ehalab.simulate(path, overrides={"plant.load.mass": "90 kg"})
    np.testing.assert_array_equal(_f64(api.run_payload(req)["runs"][0]["series"]["x"]), ref["x"])


def test_cli_unknown_scenario_is_a_clear_error_before_serving(capsys):
    from ehalab.cli import main

    assert main(["studio", "no-such-case", "--no-browser", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "no-such-case" in err and "case3-sine" in err


def test_panels_follow_the_circuit(client):
    def titles(name):
        return [p["title"] for p in client.get(f"/api/scenario?name={name}").json()["panels"]]

    assert "Pump speed" in titles("case3-sine")
    valve = titles("valve-cylinder-step")  # its command is the normalised spool position
    assert "Command" in valve and "Pump speed" not in valve
    for name in ("valve-cylinder-step", "eha-accumulator-step"):
        r = client.post("/api/export/png", json={"scenario": name, "set": {"sim.duration": "1 s"}})
        assert r.status_code == 200 and r.content[:4] == b"\x89PNG", r.text[:200]
