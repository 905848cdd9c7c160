"""Property-based fuzzing (Hypothesis) of circuit files and of the studio's JSON
API (issue 23): every input ends in a clear error or a correct result, never
another exception, a hang, a crash or a mislabelled output.

- circuit files: the paper's circuit as a table, mutated (ports rewired to
  other or junk nodes, types swapped, components dropped, `[outputs]` aliases
  of any name, reserved ones included, `[defaults]` of any key in any spelling
  with any quantity, `[command]` units, names and descriptions of any text,
  `keys` of any type), and the file's text with random edits. A loaded
  circuit's columns are unique, carry every alias once, and a short run of
  it ends in a result or a ScenarioError / SimulationError.
- the studio: request bodies of any shape (fields, nested values, huge
  integers, unit strings, unknown keys) through Starlette's test client: the
  answer is JSON, a 200 or a 4xx naming what is wrong, never a 500.

Run in ``.ci/run`` with the suite: ``max_examples`` and the limits below keep
this file to a few tens of seconds."""

from __future__ import annotations

import sys
import time
from importlib import resources
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
tomli_w = pytest.importorskip("tomli_w")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import ehalab  # noqa: E402
from ehalab.model.circuit import RESERVED_COLUMNS, CircuitError, _parse  # noqa: E402
from ehalab.model.scenario import ScenarioError  # noqa: E402
from ehalab.sim.result import SimulationError  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# the paper's circuit, as text and as a table
TEXT = Path(str(resources.files("ehalab") / "circuits" / "eha-paper.toml")).read_text()
BASE = tomllib.loads(TEXT)

BOUND_S = 10.0  # per example: a hang bound on a loaded machine, not a speed claim
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck),
                database=None)
NODES = ["A", "B", "T", "piston", "shaft", "@u", "@f", "X", "", "a b", "A\n", "@x", "9", "-"]
COMPS = sorted(BASE["components"])
TYPES = ["mass", "volume", "cylinder", "pump", "servo", "tank", "pocv", "relief", "orifice",
         "accumulator", "supply", "valve43", "check_valve", "nope", ""]
TEXTS = st.one_of(st.text(max_size=60), st.sampled_from(["", "a\x1b[2Jb", "x\ny", "é" * 200]),
                  st.integers(), st.none().map(lambda _: {"a": 1}), st.lists(st.integers(),
                                                                             max_size=2))
QUANTITIES = st.one_of(
    st.sampled_from(["200 mm", "1 m**9**9", "1/0", "1 blorf", "nan", "inf", "-1 mm", "0",
                     "2**2**2 m", "1e400 m", "10 cm**3", "1 (((m)))", "1 m)"]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
    st.text(max_size=20))
KEYS = ["cylinder.stroke", "plant.cylinder.stroke", "load.mass", "plant.load.mass",
        "relief.pressure", "nope.x", "fluid.bulk_modulus", "line1.volume", "cylinder"]


def _mutation():
    comp = st.sampled_from(COMPS)
    return st.one_of(
        st.tuples(st.just("port"), comp, st.sampled_from(["a", "b", "n", "in", "out", "rod",
                                                          "force", "shaft", "line", "low",
                                                          "pilot", "extra"]),
                  st.sampled_from(NODES)),
        st.tuples(st.just("type"), comp, st.sampled_from(TYPES)),
        st.tuples(st.just("drop"), comp),
        st.tuples(st.just("group"), comp, st.one_of(st.sampled_from(["g", "load", "x" * 45,
                                                                     "a.b", ""]), TEXTS)),
        st.tuples(st.just("keys"), comp, st.one_of(
            TEXTS, st.dictionaries(st.sampled_from(["initial_pressure", "volume", "mass", "x"]),
                                   st.one_of(st.sampled_from(["initial.p1", "k\n", "a" * 60]),
                                             TEXTS), max_size=2))),
        st.tuples(st.just("alias"), st.one_of(st.sampled_from([*RESERVED_COLUMNS, "x", "p1",
                                                               "mine", "9x", "a-b"]),
                                              st.text(max_size=8)),
                  st.sampled_from(["pump.q", "mass.x", "nope.q", "pump.nope", "pump", 5])),
        st.tuples(st.just("default"), st.sampled_from(KEYS), QUANTITIES),
        st.tuples(st.just("command"), st.sampled_from(["unit", "doc", "other"]),
                  st.one_of(st.sampled_from(["rad/s", "", "m**9**9**9", "1/0", "blorf", "%",
                                             "m)", "degC"]), TEXTS)),
        st.tuples(st.just("label"), st.sampled_from(["name", "description"]), TEXTS),
    )


def _apply(data: dict, m: tuple) -> None:
    kind, *args = m
    comps = data["components"]
    if kind == "port" and args[0] in comps:
        comps[args[0]][args[1]] = args[2]
    elif kind == "type" and args[0] in comps:
        comps[args[0]]["type"] = args[1]
    elif kind == "drop":
        comps.pop(args[0], None)
    elif kind in ("group", "keys") and args[0] in comps:
        comps[args[0]][kind] = args[1]
    elif kind == "alias":
        data.setdefault("outputs", {})[str(args[0])] = args[1]
    elif kind == "default":
        data.setdefault("defaults", {})[args[0]] = args[1]
    elif kind == "command":
        data.setdefault("command", {})[args[0]] = args[1]
    elif kind == "label":
        data[args[0]] = args[1]


def _load(text: str):
    t0 = time.perf_counter()
    try:
        return _parse(text, "fuzz.toml")
    except CircuitError as exc:
        msg = str(exc)
        assert msg.startswith("fuzz.toml") or "fuzz.toml" in msg, msg
        return None
    finally:
        assert time.perf_counter() - t0 < BOUND_S


def _check_columns(c) -> None:
    cols = c.columns
    assert len(cols) == len(set(cols)), cols
    assert cols[:9] == ["t", "x_ref", "x", "v", "p1", "p2", "omega", "u", "f_ext"]
    for line in c.netlist.splitlines():
        if line.startswith("alias "):
            col = line.split()[1]
            assert col not in RESERVED_COLUMNS and cols.count(col) == 1, (col, cols)


@FUZZ
@given(st.lists(_mutation(), min_size=1, max_size=4))
def test_mutated_circuit_tables_load_or_are_refused(muts):
    import copy

    data = copy.deepcopy(BASE)
    for m in muts:
        _apply(data, m)
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):  # not representable in TOML: nothing to load
        return
    c = _load(text)
    if c is not None:
        _check_columns(c)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck),
          database=None)
@given(st.lists(st.tuples(st.integers(0, len(TEXT) - 1), st.integers(0, 3),
                          st.text(min_size=0, max_size=4)), min_size=1, max_size=5))
def test_edited_circuit_text_loads_or_is_refused(edits):
    text = TEXT
    for pos, n, ins in edits:
        pos = min(pos, len(text))
        text = text[:pos] + ins + text[pos + n:]
    c = _load(text)
    if c is not None:
        _check_columns(c)


@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck),
          database=None)
@given(st.lists(st.one_of(
    st.tuples(st.just("default"), st.sampled_from(["cylinder.stroke", "load.mass",
                                                   "relief.pressure", "fluid.bulk_modulus"]),
              st.sampled_from(["150 mm", "50 kg", "30 bar", "0.8 GPa", "2 GPa"])),
    st.tuples(st.just("alias"), st.sampled_from(["mine", "q1", "x"]),
              st.sampled_from(["pump.q", "relief1.q", "mass.v"]))), max_size=3),
    st.sampled_from(["pid", "openloop"]))
def test_loaded_circuits_run_or_fail_clearly(tmp_path_factory, muts, controller):
    import copy

    data = copy.deepcopy(BASE)
    for m in muts:
        _apply(data, m)
    d = tmp_path_factory.mktemp("c")
    (d / "c.toml").write_text(tomli_w.dumps(data))
    (d / "s.toml").write_text('name = "s"\ncircuit = "c.toml"\n')
    if _load((d / "c.toml").read_text()) is None:
        return
    t0 = time.perf_counter()
    try:
        r = ehalab.simulate(d / "s.toml", controller, {"sim.duration": "0.05 s"})
    except (ScenarioError, SimulationError):
        return
    assert time.perf_counter() - t0 < BOUND_S
    assert list(r.data) == r.scenario.circuit.columns
    same = {"pump.q": "q_pump", "relief1.q": "q_relief1", "mass.v": "v"}
    outs = data.get("outputs") or {}
    for name, ref in outs.items():  # an alias is its component's output, bitwise
        twin = same.get(ref)
        if twin is None:
            continue
        if twin != name and outs.get(twin, ref) == ref:
            assert (r.data[name] == r.data[twin]).all(), (name, ref)


# ---------------------------------------------------------------------------
# the studio's JSON API
# ---------------------------------------------------------------------------
starlette = pytest.importorskip("starlette")
from starlette.testclient import TestClient  # noqa: E402

from ehalab.studio import Limits, Studio, create_app  # noqa: E402

_OK = {200, 400, 413, 422, 429}
_JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
              st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=20),
              st.sampled_from(["30 mm", "1 m**9**9", "1e400", "nan", "pid", "case3-sine"])),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8)
_KEYS = ["plant.load.mass", "sim.duration", "sim.step", "sim.solver", "sim.max_steps",
         "controller.pid.kp", "reference.values", "reference.times", "circuit",
         "plant.initial.equilibrium", "sensor.seed", "nope", "sim.sample_time"]
_VALUES = st.one_of(_JSON, st.sampled_from(["0.2 s", "1e-9 s", "rk4", "dopri5", 10**12,
                                            "100 kg", "0.7", "eha-accumulator", [0.01, 0.02],
                                            "1 kg**99"]))
_BODY = st.fixed_dictionaries(
    {}, optional={
        "scenario": st.one_of(st.sampled_from(["case3-sine", "case1-step-100kg", "nope"]), _JSON),
        "controllers": st.one_of(st.lists(st.sampled_from(["pid", "afsmc", "smc", "x"]),
                                          max_size=3), _JSON),
        "set": st.one_of(st.dictionaries(st.sampled_from(_KEYS), _VALUES, max_size=4), _JSON),
        "seq": st.one_of(st.integers(-5, 2**60), _JSON),
        "client": _JSON, "runs": _JSON, "seed": _JSON, "dists": _JSON, "pin": _JSON,
        "junk": _JSON})


@pytest.fixture(scope="module")
def studio_client():
    # short runs only: the properties are about answers, not about long simulations
    st_ = Studio(limits=Limits(max_duration=0.5, max_seconds=5.0, max_runs=4))
    with TestClient(create_app(st_), base_url="http://127.0.0.1") as c:
        yield st_, c


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck),
          database=None)
@given(body=_BODY, route=st.sampled_from(["run", "run", "export/toml", "export/csv"]))
def test_studio_answers_every_body_with_json_and_never_a_500(studio_client, body, route):
    st_, c = studio_client
    if body.get("scenario") == "case3-sine" and "set" not in body:
        body["set"] = {"sim.duration": "0.2 s"}  # the bundled 20 s would be refused anyway
    t0 = time.perf_counter()
    r = c.post(f"/api/{route}", json=body, headers={"X-Studio-Token": st_.token})
    assert time.perf_counter() - t0 < BOUND_S
    assert r.status_code in _OK, (r.status_code, r.text[:300])
    if r.status_code != 200:
        msg = r.json()["error"]
        assert isinstance(msg, str) and msg and "Traceback" not in msg


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck),
          database=None)
@given(raw=st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode),
                     st.integers(1, 3000).map(lambda n: b"[" * n + b"]" * n),
                     st.integers(1, 6000).map(lambda n: b'{"seq": ' + b"7" * n + b"}")))
def test_studio_raw_bodies_are_400s(studio_client, raw):
    st_, c = studio_client
    r = c.post("/api/run", content=raw, headers={"X-Studio-Token": st_.token,
                                                 "Content-Type": "application/json"})
    assert r.status_code in _OK, (r.status_code, r.text[:300])
    assert "error" in r.json() or r.status_code == 200
