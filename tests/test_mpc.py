"""The linear MPC (core/src/eha_ctrl_mpc.c, docs/controllers.md section 20).

Known truths: the prediction model and its ZOH discretisation against scipy's
``expm`` of the same equations written here again; the condensed QP matrices
against numpy; the FISTA solver against scipy's bounded least squares; the
closed loop on the paper's cases against the bounds the docs derive; the box
constraint on the pump speed.
"""
import ctypes as C
import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import lsq_linear

import ehalab
from ehalab.model import core as _core
from ehalab.sim.controllers import Builtin

_dp = C.POINTER(C.c_double)
_lib = _core.lib
_lib.eha_mpc_model.argtypes = [_dp, _dp]
_lib.eha_mpc_discretise.argtypes = [_dp, C.c_double, _dp]
_lib.eha_mpc_inv_lipschitz.argtypes = [_dp, C.c_int]
_lib.eha_mpc_inv_lipschitz.restype = C.c_double
_lib.eha_mpc_fista.argtypes = [_dp, _dp, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double,
                               _dp]
_lib.eha_mpc_qp.argtypes = [C.c_void_p, C.POINTER(_dp), C.POINTER(_dp), C.POINTER(_dp), _dp,
                            C.POINTER(C.c_int)]


def _params(**kw):
    table = _core.ctrl_table("mpc")
    vals = {k[0]: k[2] for k in table}
    vals.update(kw)
    return vals, np.ascontiguousarray([vals[k[0]] for k in table], dtype=float)


def _model(v):
    """The continuous model of the docs, written again: states x, v, F, d_F, d_q."""
    v1 = v["dead_volume_cap"] + v["piston_area"] * v["position_nominal"]
    beta, ap, m = v["bulk_modulus"], v["piston_area"], v["mass"]
    a = np.zeros((5, 5))
    a[0, 1] = 1.0
    a[1, 1:4] = -v["viscous_damping"] / m, 1.0 / m, -1.0 / m
    a[2, 1] = -beta * ap ** 2 / v1
    a[2, 2] = -beta / (v1 * v["leakage_resistance"])
    a[2, 4] = 1.0
    b = np.zeros(5)
    b[2] = beta * v["volumetric_efficiency"] * v["displacement"] / (2 * math.pi) * ap / v1
    return a, b


def _zoh(a, b, h):
    m = np.zeros((6, 6))
    m[:5, :5], m[:5, 5] = a * h, b * h
    e = expm(m)
    return e[:5, :5], e[:5, 5]


@pytest.mark.parametrize("h", [0.001, 0.01, 0.02])
def test_prediction_model_matches_scipy_expm(h):
    vals, p = _params(mass=130.0, viscous_damping=700.0)
    ab = np.zeros((5, 6))
    _lib.eha_mpc_model(_core.dptr(p), _core.dptr(ab))
    a, b = _model(vals)
    np.testing.assert_allclose(ab[:, :5], a, rtol=1e-14, atol=0)
    np.testing.assert_allclose(ab[:, 5], b, rtol=1e-14, atol=0)
    e = np.zeros((5, 6))
    _lib.eha_mpc_discretise(_core.dptr(ab), h, _core.dptr(e))
    ad, bd = _zoh(a, b, h)
    scale = np.abs(ad).max(axis=1, keepdims=True)
    # (the F row is 1e6 times the others: 16 squarings leave ~1e-12 relative)
    np.testing.assert_allclose(e[:, :5] / scale, ad / scale, rtol=0, atol=1e-10)
    np.testing.assert_allclose(e[:, 5], bd, rtol=1e-10, atol=1e-20)


def test_qp_matrices_match_numpy():
    kw = {"horizon": 15.0, "prediction_step": 0.02, "w_u": 1e-3, "preview": 3.0}
    vals, _ = _params(**kw)
    c = Builtin("mpc", params=kw, dt=0.01)
    h, fz, fr, invl, n = _dp(), _dp(), _dp(), C.c_double(), C.c_int()
    assert _lib.eha_mpc_qp(C.cast(c.buffer, C.c_void_p), C.byref(h), C.byref(fz), C.byref(fr),
                           C.byref(invl), C.byref(n)) == 0
    n = n.value
    assert n == 15
    H = np.ctypeslib.as_array(h, (n, n))
    Fz = np.ctypeslib.as_array(fz, (n, 5))
    Fr = np.ctypeslib.as_array(fr, (n, 4))
    ad, bd = _zoh(*_model(vals), 0.02)   # prediction step = max(dt, 0.02)
    # x_i = C Ad^i z0 + sum_j C Ad^(i-1-j) Bd u_j, i = 1..n
    psi = np.array([np.linalg.matrix_power(ad, i)[0] for i in range(1, n + 1)])
    G = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            G[i, j] = (np.linalg.matrix_power(ad, i - j) @ bd)[0]
    D = np.eye(n) - np.eye(n, k=-1)
    wx, wdu, wu = vals["w_x"], vals["w_du"], vals["w_u"]
    Hn = wx * G.T @ G + wdu * D.T @ D + wu * np.eye(n)
    ti = 0.02 * np.arange(1, n + 1)
    T = np.stack([ti ** k / math.factorial(k) for k in range(4)], axis=1)
    np.testing.assert_allclose(H, Hn, rtol=1e-9, atol=1e-12 * np.abs(Hn).max())
    np.testing.assert_allclose(Fz, wx * G.T @ psi, rtol=1e-8, atol=1e-10 * np.abs(Fz).max())
    np.testing.assert_allclose(Fr, -wx * G.T @ T, rtol=1e-9, atol=1e-12 * np.abs(Fr).max())
    lam = np.linalg.eigvalsh(Hn).max()
    assert lam <= 1.0 / invl.value <= 1.03 * lam   # a true Lipschitz bound, 2 % margin


@pytest.mark.parametrize("seed", range(8))
def test_fista_matches_scipy_bounded_least_squares(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 25))
    A = rng.normal(size=(n + 5, n))
    b = 3.0 * rng.normal(size=n + 5)
    umax = 1.0
    ref = lsq_linear(A, b, bounds=(-umax, umax), tol=1e-14, lsmr_tol=1e-14).x
    H = np.ascontiguousarray(A.T @ A)
    f = np.ascontiguousarray(-A.T @ b)
    x = np.zeros(n)
    invl = _lib.eha_mpc_inv_lipschitz(_core.dptr(H), n)
    assert 0 < invl <= 1.0 / np.linalg.eigvalsh(H).max()
    it = _lib.eha_mpc_fista(_core.dptr(H), _core.dptr(f), n, invl, umax, 100000, 1e-13,
                            _core.dptr(x))
    assert 1 <= it < 100000
    assert np.all(np.abs(x) <= umax)
    assert np.any(np.abs(ref) >= umax - 1e-9), "the test problem should have active bounds"
    np.testing.assert_allclose(x, ref, atol=1e-7)


def _err(r):
    return r["x_ref"] - r["x"]


@pytest.mark.parametrize("case", ["case1-step-100kg", "case1-step-130kg"])
def test_case1_step_settles_without_overshoot(case):
    # the bench's step reference for every controller: the 0.3 s prefilter; the
    # MPC previews the prefiltered reference, so it should follow it (no overshoot)
    r = ehalab.simulate(case, "mpc", overrides={"controller.mpc.prefilter_tau": 0.3})
    x, t = r["x"], r.t
    assert x.max() - 0.05 < 0.05e-3                       # overshoot < 0.05 mm (0.1 %)
    late = np.abs(_err(r))[t >= 2.5]
    assert late.max() < 0.02 * 0.04                       # inside 2 % of the step by 2.5 s
    assert abs(x[-1] - 0.05) < 1e-6                       # offset-free against the 1 kN load


def test_case3_sine_steady_error_bound():
    # docs: max |e| for t >= 10 s, 0.015 mm measured at 60 and 100 kg; bound 0.05 mm
    for mass in (60.0, 100.0):
        r = ehalab.simulate("case3-sine", "mpc", overrides={"plant.load.mass": mass})
        e = np.abs(_err(r))[r.t >= 10.0]
        assert e.max() < 0.05e-3, mass


@pytest.mark.parametrize("umax, w_du", [(104.71975511965977, 1e-3), (20.0, 2.41)])
def test_box_constraint_is_respected(umax, w_du):
    # a raw 40 mm step drives the command into the box (the servo limit needs a
    # light move weight to be reached)
    r = ehalab.simulate("case1-step-100kg", "mpc",
                        overrides={"controller.mpc.u_max": umax, "controller.mpc.w_du": w_du,
                                   "sim.duration": 2.0})
    u = r["u"]
    assert np.all(np.abs(u) <= umax * (1 + 1e-15))
    assert r["saturated"].sum() >= 3
    assert np.isclose(np.abs(u).max(), umax, rtol=1e-12)


def test_iterations_stay_below_the_cap():
    # the worst case of a run stays under max_iter (the QP converges to tol)
    for case in ("case3-sine", "case4-afsmc-vs-asmc"):
        r = ehalab.simulate(case, "mpc")
        it = r["r_hat"]
        assert 1 <= it.max() < _params()[0]["max_iter"], case


def test_at_rest_the_observer_holds_the_load_and_the_leakage_command():
    # at a rest point the model's predictions are exact (docs: why two disturbances):
    # d_F = F_h = the 1 kN load, and the command is u_ss, the flow the leakage takes
    r = ehalab.simulate("case1-step-130kg", "mpc",
                        overrides={"sim.duration": "8 s", "controller.mpc.prefilter_tau": 0.3})
    k = r.t >= 6.0
    ap = math.pi / 4 * 0.02 ** 2
    fh = ap * r["p1"][k] - (ap - math.pi / 4 * 0.01 ** 2) * r["p2"][k]
    np.testing.assert_allclose(r["f_hat"][k], fh, rtol=1e-4)
    np.testing.assert_allclose(r["f_hat"][k], 1000.0, rtol=1e-3)
    np.testing.assert_allclose(r["u"][k], r["u_eq"][k], atol=2e-3)   # QP tol 1e-3 rad/s
    assert np.max(np.abs(r["v"][k])) < 1e-5
