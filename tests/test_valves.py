"""Valve laws (issue 19, point 5; docs/model.md [M5c], [V1]): the turbulent
law at its rated flow and its square root beyond, the POCV's pilot clipped at
zero, the relief's reference, the 4/3 valve's rating, its dead band from the lap
and its stroke limit; all against hand calculations on one-valve netlists."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ehalab.model import core as _core


def _model(lines, values):
    """A netlist model with parameters ``values`` (key below plant. -> SI)."""
    m = _core.Model("\n".join(lines) + "\n")
    p = np.array([values.get(k[0], k[2]) for k in m.params])
    return m, m.instance(p)


def _outputs(m, buf, y, u=0.0):
    out = np.zeros(m.n_out)
    yy, inp = np.ascontiguousarray(y, float), np.array([u, 0.0])
    assert _core.lib.eha_model_outputs(buf, 0.0, _core.dptr(yy), _core.dptr(inp),
                                       _core.dptr(out)) == 0
    return dict(zip([o[0] for o in m.outputs], out))


def _state(m, **p):
    y = np.zeros(m.n_state)
    for k, v in p.items():
        y[m.state_names.index(k)] = v
    return y


TWO = ["comp tank tank tank T", "comp volume a a A", "default a.volume 1e-4"]


@pytest.mark.parametrize("cls,extra", [("check_valve", {}), ("relief", {"v.pressure": 1e4})])
def test_turbulent_valve_at_its_rated_flow_and_the_square_root_beyond(cls, extra):
    g, dpr = 2.7e-9, 1.5e5
    vals = {"v.flow_law": 1.0, "v.conductance": g, "v.rated_pressure_drop": dpr,
            "v.transition_pressure": 1e3, "v.cracking_pressure": 0.0, **extra}
    m, buf = _model(TWO + [f"comp {cls} v v A T"], vals)
    crack = extra.get("v.pressure", 0.0) + 1e3   # fully open beyond cracking + band
    for dp, hand in ((dpr + crack, None), (4 * dpr, 2 * g * dpr), (16 * dpr, 4 * g * dpr)):
        q = _outputs(m, buf, _state(m, a_p=dp))["v_q"]
        hand = hand or g * math.sqrt(dpr * dp)
        assert q == pytest.approx(hand, rel=1e-2)
    # at the rated drop itself (fully open): the rated flow G dp_r within 1 %
    q = _outputs(m, buf, _state(m, a_p=dpr))["v_q"] if cls == "check_valve" else None
    if q is not None:
        assert q == pytest.approx(g * dpr, rel=1e-2)
    # the laminar law passes 4x at 16 dp_r where the turbulent one passes 4 G dp_r / 4
    vals["v.flow_law"] = 0.0
    m0, b0 = _model(TWO + [f"comp {cls} v v A T"], vals)
    assert _outputs(m0, b0, _state(m0, a_p=16 * dpr))["v_q"] == pytest.approx(g * 16 * dpr, rel=1e-9)


def test_relief_reference_outlet_or_atmosphere():
    # outlet at 10 bar: drained to the outlet it opens at 50 + 10 bar, vented at 50 bar
    lines = ["comp volume a a A", "comp volume b b B", "comp relief v v A B",
             "default a.volume 1e-4", "default b.volume 1e-4"]
    base = {"v.pressure": 50e5, "v.transition_pressure": 1e5}
    for ref, opens in ((0.0, 61.1e5), (1.0, 51.1e5)):
        m, buf = _model(lines, {**base, "v.reference": ref})
        shut = _outputs(m, buf, _state(m, a_p=opens - 1.2e5, b_p=10e5))["v_q"]
        open_ = _outputs(m, buf, _state(m, a_p=opens, b_p=10e5))["v_q"]
        assert abs(shut) < 1e-8 and open_ > 1e-3, (ref, shut, open_)


def test_pocv_pilot_term_clipped_at_zero():
    # line at -0.5 bar, low side at 0: the check direction opens by 0.5 bar alone; a
    # pilot at -0.9 bar (below the low side) must not hold it shut when clipped
    lines = ["comp tank tank tank T", "comp volume a a A", "comp volume p p P",
             "comp pocv v v A T P", "default a.volume 1e-4", "default p.volume 1e-4"]
    vals = {"v.pilot_ratio": 3.0, "v.cracking_pressure": 0.2e5, "v.transition_pressure": 0.2e5}
    y = None
    for clip, opened in ((1.0, True), (0.0, False)):
        m, buf = _model(lines, {**vals, "v.pilot_clip": clip})
        y = _state(m, a_p=-0.5e5, p_p=-0.9e5)
        q = _outputs(m, buf, y)["v_q"]
        g = dict((k[0], k[2]) for k in m.params)["v.conductance"]
        if opened:   # (0.5 bar - 0.2 bar) / 0.2 bar > 1: fully open, G x 0.5 bar
            assert q == pytest.approx(g * 0.5e5, rel=1e-6)
        else:        # 0.5 - 3 x 0.9 bar: shut
            assert q < 1e-6 * g * 0.5e5


VALVE = ["comp supply s s P", "comp tank tank tank T", "comp volume a a A", "comp volume b b B",
         "comp valve43 valve valve P T A B @u", "default a.volume 1e-4", "default b.volume 1e-4"]


def _valve(**vals):
    return _model(VALVE, {"s.pressure": 100e5, **{f"valve.{k}": v for k, v in vals.items()}})


def test_valve43_rated_flow_within_one_percent():
    qr, dpr = 1e-4, 35e5
    for lap in (0.0, 0.1, -0.05):
        m, buf = _valve(rated_flow=qr, rated_pressure_drop=dpr, lap=lap)
        # spool at full opening, 35 bar across P -> A; B -> T idle
        out = _outputs(m, buf, _state(m, valve_spool=1.0, a_p=100e5 - dpr, b_p=0.0))
        assert out["valve_q_a"] == pytest.approx(qr, rel=1e-2), lap


def test_valve43_spool_stroke_limit():
    m, buf = _valve(rated_flow=1e-4)
    q1 = _outputs(m, buf, _state(m, valve_spool=1.02, a_p=65e5))["valve_q_a"]
    q2 = _outputs(m, buf, _state(m, valve_spool=1.046, a_p=65e5))["valve_q_a"]
    # beyond full opening (and the 0.02 band the stop sets in over): the rated flow, no more
    assert q2 == pytest.approx(q1, rel=1e-12) and q2 == pytest.approx(1e-4, rel=1e-3)
    m, buf = _valve(rated_flow=1e-4, stroke_limit=2.0)  # a longer stroke meters on
    q1 = _outputs(m, buf, _state(m, valve_spool=1.0, a_p=65e5))["valve_q_a"]
    q3 = _outputs(m, buf, _state(m, valve_spool=1.046, a_p=65e5))["valve_q_a"]
    assert q3 == pytest.approx(1.046 * q1, rel=1e-6)


def test_valve43_dead_band_from_its_lap():
    lap, qr = 0.1, 1e-4
    m, buf = _valve(rated_flow=qr, lap=lap)
    dp = 35e5
    for s in (0.0, 0.05, 0.095):   # inside the overlap: only the lap leakage
        q = _outputs(m, buf, _state(m, valve_spool=s, a_p=100e5 - dp))["valve_q_a"]
        assert abs(q) < 1e-3 * qr, s
    for s in (0.3, 0.6):           # beyond it: (s - lap) / (1 - lap) of the rated flow
        q = _outputs(m, buf, _state(m, valve_spool=s, a_p=100e5 - dp))["valve_q_a"]
        assert q == pytest.approx(qr * (s - lap) / (1 - lap), rel=2e-3), s
    # underlap: open at centre, both lands P -> A and A -> T pass (s = 0)
    m, buf = _valve(rated_flow=qr, lap=-0.05)
    out = _outputs(m, buf, _state(m, valve_spool=0.0, a_p=50e5, b_p=50e5))
    assert out["valve_q_p"] == pytest.approx(2 * qr * 0.05 / 1.05 * math.sqrt(50 / 35), rel=5e-3)
