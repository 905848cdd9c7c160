"""The model Jacobian (``eha_model_jacobian``): the components' analytic blocks
against central differences of the right-hand side, on every bundled circuit,
along simulated runs and across the valve, cavitation, end-stop and friction
regions; the finite-difference fallback (a circuit with more active states than
the analytic path takes)."""

from __future__ import annotations

import ctypes as C

import numpy as np
import pytest

import ehalab
from ehalab.model import core as _core
from ehalab.sim.controllers import Builtin
from ehalab.sim.plant import Plant

ACTIVE = 2  # EHA_COUNT_ACTIVE


def _jacobian(buf, y, inp, nd):
    ns = len(y)
    jac, n = np.zeros((ns, nd)), C.c_int(-1)
    rc = _core.lib.eha_model_jacobian(buf, 0.0, _core.dptr(y), _core.dptr(inp), None,
                                      _core.dptr(jac), nd, C.byref(n))
    assert rc == 0, _core.status_name(rc)
    return jac, n.value


def _central(buf, y, inp, nom, na, nd):
    def rhs(yy):
        d = np.zeros(len(y))
        assert _core.lib.eha_model_rhs(buf, 0.0, _core.dptr(yy), _core.dptr(inp), _core.dptr(d)) == 0
        return d[:nd]

    # the fourth-order stencil: the smooth steps' cubic ends (a state a few steps from a
    # band's edge, as the cavity's) defeat the second-order one's truncation
    jc = np.zeros((nd, na))
    for j in range(na):
        h = 1e-7 * (abs(y[j]) + nom[j])
        f = []
        for k in (2, 1, -1, -2):
            yk = y.copy()
            yk[j] += k * h
            f.append(rhs(yk))
        jc[:, j] = (-f[0] + 8 * f[1] - 8 * f[2] + f[3]) / (12 * h)
    return jc


def _worst(buf, model, y, inp):
    """(largest difference analytic - central, scaled by each row's largest
    entry in the nominal units, rhs evaluations used)"""
    nd, ns = model.n_dyn, model.n_state
    na = _core.lib.eha_model_count(buf, ACTIVE)
    nom = np.array([s[2] for s in model.states])
    jac, n = _jacobian(buf, np.asarray(y, float), np.asarray(inp, float), nd)
    assert not jac[nd:].any() and not jac[:, na:].any(), "only dynamic rows, active columns"
    assert ns == len(y)
    ja = jac[:nd, :na] * nom[:na] / nom[:nd, None]
    jc = _central(buf, np.asarray(y, float), np.asarray(inp, float), nom, na, nd) \
        * nom[:na] / nom[:nd, None]
    scale = np.maximum(np.abs(jc).max(axis=1, keepdims=True), 1e-12)
    return float((np.abs(ja - jc) / scale).max()), n


# (scenario, controller, overrides): every circuit, the valve and fluid options
RUNS = [
    ("case3-sine", "pid", []),
    ("case1-step-100kg", "afsmc", ["plant.pocv.pilot_ratio=2"]),
    ("eha-paper-openloop", "openloop", ["plant.fluid.air_fraction=0.01",
                                        "plant.cylinder.coulomb_friction=50",
                                        "plant.cylinder.static_friction=80",
                                        "plant.servo.natural_frequency=300"]),
    ("openloop-speed-profile", "openloop", ["plant.servo.time_constant=0.01"]),
    ("eha-double-rod-openloop", "openloop", []),
    ("eha-accumulator-step", "pid", []),
    ("valve-cylinder-step", "pid", []),
    ("valve-cylinder-openloop", "openloop", []),
    ("eha-drive-openloop", "openloop", ["plant.motor.current_limit=12", "plant.motor.bus_voltage=60",
                                        "plant.pump.external_leakage_coefficient=1e-12",
                                        "plant.pump.fill_pressure=1.2bar"]),
    ("eha-drive-sine", "afsmc", ["plant.motor.inductance=10mH", "plant.motor.bus_voltage=120"]),
    ("eha-accumulator-sine", "pid", ["plant.pocv.flow_law=1", "plant.pocv.pilot_clip=1",
                                     "plant.relief.flow_law=1", "plant.relief.reference=1"]),
    ("valve-cylinder-step", "afsmc", ["plant.valve.lap=0.05", "plant.valve.damping_ratio=0.3"]),
    ("eha-double-rod-sine", "pid", ["plant.check.flow_law=1", "plant.relief.flow_law=1"]),
]


@pytest.mark.parametrize("case,ctl,over", RUNS)
def test_analytic_jacobian_matches_central_differences_along_a_run(case, ctl, over):
    sc = ehalab.load_scenario(case, over)
    pl, b = Plant(sc), Builtin(ctl, sc)
    buf = pl.model.instance(sc.plant_vector())
    worst, n_rhs, k, seen = 0.0, -1, 0, 0
    while k < min(pl.n_samples - 1, 600):
        m = pl.measure()
        u = b.step(m.t, m)
        if k % 3 == 0:
            f = _core.lib.eha_signal_value(C.byref(pl._sigs[1]), pl.time())
            w, n_rhs = _worst(buf, pl.model, pl.state(), [u, f])
            worst, seen = max(worst, w), seen + 1
        pl.advance(u)
        k += 1
    assert seen > 30
    assert n_rhs == 1, "analytic: one evaluation of the circuit"
    assert worst < 1e-6, worst


def _grid_states(model, rng):
    """States across the valve bands, the cavitation band, beyond the end stops
    and through zero velocity, around the paper circuit's initial state."""
    names = model.state_names
    ix, iv = names.index("x"), names.index("v")
    ip = [i for i, s in enumerate(model.states[: model.n_dyn]) if s[1] == "Pa"]
    for _ in range(150):
        y = np.zeros(model.n_state)
        y[ix] = rng.uniform(-2e-3, 0.102)
        y[iv] = rng.choice([0.0, rng.normal(0, 0.05), rng.normal(0, 2e-3)])
        for i in ip:
            y[i] = rng.choice([rng.uniform(-0.97e5, 0.6e5), rng.uniform(2e5, 4e5),
                               rng.uniform(48e5, 53e5), rng.uniform(0, 60e5)])
        yield y


@pytest.mark.parametrize("circuit_case", ["eha-paper-openloop", "eha-double-rod-openloop",
                                          "eha-accumulator-openloop"])
def test_analytic_jacobian_across_valve_bands_stops_and_cavitation(circuit_case):
    over = ["plant.cylinder.coulomb_friction=40", "plant.cylinder.static_friction=60"]
    sc = ehalab.load_scenario(circuit_case, over)
    model = sc.circuit.model
    buf = model.instance(sc.plant_vector())
    rng = np.random.default_rng(7)
    worst = 0.0
    for y in _grid_states(model, rng):
        w, n = _worst(buf, model, y, [rng.uniform(-100, 100), rng.uniform(-2e3, 2e3)])
        assert n == 1
        worst = max(worst, w)
    assert worst < 1e-6, worst


def test_finite_difference_fallback_beyond_the_analytic_size():
    """17 volume nodes in a chain of orifices from a tank: more active states
    than EHA_JACMAX (16), so forward differences, one rhs per column."""
    n = 17
    lines = ["comp tank tank tank T"]
    for i in range(n):
        lines += [f"comp volume v{i} v{i} N{i}", f"default v{i}.volume {1e-6 * (i + 1):g}",
                  f"comp orifice o{i} o{i} {'T' if i == 0 else f'N{i - 1}'} N{i}"]
    model = _core.Model("\n".join(lines) + "\n")
    buf = model.instance()
    assert _core.lib.eha_model_count(buf, ACTIVE) == n
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = np.zeros(model.n_state)
        y[:n] = rng.uniform(-0.5e5, 50e5, n)
        w, nrhs = _worst(buf, model, y, [0.0, 0.0])
        assert nrhs == n + 1  # f0 (not given) and one per column
        assert w < 1e-4, w
