"""An independent Python transcription of the component library (docs/model.md,
"the component library"), assembled from a circuit's netlist: the right-hand
side of any circuit written from the documented equations, not from the C code,
to cross-check the C components (tests/test_circuits.py) the way
:func:`ehalab.reference.refmodel.python_rhs` checks the paper circuit as a whole.

Only the circuit's structure (the netlist) and the parameter values come from
ehalab; the state layout follows the documented rule (dynamic states in
component order, servo and motor states last, then the quadratures), named
``<component>_<state>`` as the core names them before aliases.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.circuit import Circuit

__all__ = ["CircuitRHS"]

# per component type: (dynamic states, quadratures, states last)
_LAYOUT = {
    "volume": (["p"], ["vol_ref"], False), "tank": ([], [], False),
    "cavity_volume": (["p", "cav"], ["vol_ref"], False),
    "accumulator": (["p"], ["vol_in"], False), "supply": ([], ["vol", "energy"], False),
    "pump": ([], ["vol", "vol_abs", "energy"], False),
    "servo": (["omega", "omega_dot"], [], True), "mass": (["x", "v"], [], False),
    "cylinder": ([], ["vol_leak"], False), "double_rod_cylinder": ([], ["vol_leak"], False),
    "pocv": ([], ["vol"], False), "check_valve": ([], ["vol"], False),
    "relief": ([], ["vol"], False), "orifice": ([], ["vol"], False),
    "valve43": (["spool", "spool_rate"], [], False),
    "motor": (["omega", "z", "i"], ["e_el", "e_regen"], True),
    "shaft_pump": ([], ["vol", "vol_abs", "energy", "vol_drain"], False),
    "speed_source": ([], [], False),
}
_PORTS = {"volume": ["n"], "cavity_volume": ["n"], "tank": ["n"], "accumulator": ["n"], "supply": ["n"],
          "pump": ["a", "b", "shaft"], "servo": ["in", "out"], "mass": ["rod", "force"],
          "cylinder": ["a", "b", "rod"], "double_rod_cylinder": ["a", "b", "rod"],
          "pocv": ["line", "low", "pilot"], "check_valve": ["in", "out"],
          "relief": ["in", "out"], "orifice": ["a", "b"], "valve43": ["p", "t", "a", "b", "cmd"],
          "motor": ["in", "shaft"], "shaft_pump": ["a", "b", "shaft", "drain"],
          "speed_source": ["out"]}


def _s(z: float) -> float:
    """The quintic smooth step of docs/model.md [M5]."""
    return 0.0 if z <= 0 else 1.0 if z >= 1 else z ** 3 * (z * (6 * z - 15) + 10)


def _land(k, dp, tr):
    """The regularised square-root law of a land or orifice (docs/model.md [O1], [V1])."""
    return k * dp / (dp * dp + tr * tr) ** 0.25


def _bulk(p, f):
    pa = p + f["fluid.atmospheric_pressure"]
    b = f["fluid.bulk_modulus"]
    if f["fluid.air_fraction"] > 0:
        pc = max(pa, f["fluid.vapour_pressure"])
        n, a = f["fluid.polytropic_index"], f["fluid.air_fraction"]
        r = a / (1 - a) * (f["fluid.atmospheric_pressure"] / pc) ** (1 / n)
        b = b * (1 + r) / (1 + r * b / (n * pc))
    return b * _s((pa - f["fluid.vapour_pressure"]) / f["fluid.cavitation_transition"])


#: components whose flows are valve laws (the rest: pumps, servos, cylinders)
_VALVES = ("pocv", "relief", "check_valve", "orifice", "valve43")


def _add(d: dict, k: str, val: float) -> None:
    d[k] = d.get(k, 0.0) + val


class CircuitRHS:
    """``f(t, y, u, f_ext)`` of a circuit from the documented component equations.

    Parameters
    ----------
    circuit : Circuit
        The circuit (its netlist is read here).
    values : dict
        Scenario values (``plant.*`` keys, SI).
    """

    def __init__(self, circuit: Circuit, values: dict[str, float]):
        comps, keys = [], {}
        for line in circuit.netlist.splitlines():
            w = line.split()
            if w and w[0] == "comp":
                comps.append((w[1], w[2], w[3], dict(zip(_PORTS[w[1]], w[4:], strict=True))))
            elif w and w[0] == "key":
                keys[(w[1], w[2])] = w[3]
        from ..model.circuit import components

        lib = components()
        self.comps = []
        dyn_first, dyn_last, quads = [], [], []
        for cls, name, group, ports in comps:
            par = {}
            for key, *_ in lib[cls]["params"]:
                short = key.lstrip(".")
                full = keys.get((name, short), f"{group}{key}" if key.startswith(".") else key)
                par[short if key.startswith(".") else key] = values[f"plant.{full}"]
            st, qu, last = _LAYOUT[cls]
            (dyn_last if last else dyn_first).extend(f"{name}_{s}" for s in st)
            quads.extend(f"{name}_{q}" for q in qu)
            self.comps.append((cls, name, par, ports))
        #: state names in this transcription's order
        self.names = dyn_first + dyn_last + quads
        self.index = {n: i for i, n in enumerate(self.names)}

    def __call__(self, t: float, y: np.ndarray, u: float, f_ext: float) -> np.ndarray:
        dy = np.zeros(len(y))
        self._y = y  # the states the integrating components read (cavity, motor)
        p, x, v, s = {}, {}, {}, {"@u": u, "@f": f_ext}
        q, qd, vol, force = ({} for _ in range(4))
        for comp in self.comps:  # nodes defined by states or parameters
            self._potential(comp, y, p, x, v, s)
        for comp in self.comps:  # flows, volumes, forces
            if comp[0] in _VALVES:
                self._valve_flows(comp, y, dy, p, s, q)
            else:
                self._actuator_flows(comp, y, dy, p, x, v, s, q, qd, vol, force)
        for comp in self.comps:  # states that integrate the sums
            self._integrate(comp, dy, p, v, s, q, qd, vol, force, y)
        return dy

    def _potential(self, comp, y, p, x, v, s) -> None:
        cls, name, par, po = comp
        ix = self.index
        if cls in ("volume", "accumulator", "cavity_volume"):
            p[po["n"]] = y[ix[f"{name}_p"]]
        elif cls == "motor":
            v[po["shaft"]] = y[ix[f"{name}_omega"]]
        elif cls == "tank":
            p[po["n"]] = par["pressure"]
        elif cls == "supply":
            p[po["n"]] = par["pressure"]
        elif cls == "mass":
            x[po["rod"]], v[po["rod"]] = y[ix[f"{name}_x"]], y[ix[f"{name}_v"]]
        elif cls == "servo":
            uc = min(max(s[po["in"]], -par["max_speed"]), par["max_speed"])
            dynamic = par["natural_frequency"] > 0 or par["time_constant"] > 0
            s[po["out"]] = y[ix[f"{name}_omega"]] if dynamic else uc
        elif cls == "motor":
            v[po["shaft"]] = y[ix[f"{name}_omega"]]
        elif cls == "speed_source":  # a shaft at a fixed speed (docs/energy.md)
            s[po["out"]] = par["speed"]

    def _actuator_flows(self, comp, y, dy, p, x, v, s, q, qd, vol, force) -> None:
        cls, name, par, po = comp
        ix = self.index
        add = _add
        if cls == "shaft_pump":
            _shaft_pump(par, po, p, v, dy, [ix[f"{name}_{k}"] for k in
                                            ("vol", "vol_abs", "energy", "vol_drain")],
                        lambda d, k, val: add({"q": q, "f": force}[d], k, val))
        elif cls == "pump":
            dp = p[po["a"]] - p[po["b"]]
            w = s[po["shaft"]]
            fill = _fill(par, p[po["a"]], p[po["b"]], w, 0.5) if par["fill_pressure"] > 0 else 1.0
            qp = fill * par["volumetric_efficiency"] * par["displacement"] / (2 * math.pi) \
                * w - par["leakage_coefficient"] * dp
            add(q, po["a"], qp)
            add(q, po["b"], -qp)
            dy[ix[f"{name}_vol"]], dy[ix[f"{name}_vol_abs"]] = qp, abs(qp)
            dy[ix[f"{name}_energy"]] = qp * dp
        elif cls == "servo":
            uc = min(max(s[po["in"]], -par["max_speed"]), par["max_speed"])
            w = y[ix[f"{name}_omega"]]
            if par["natural_frequency"] > 0:
                wn, wd = par["natural_frequency"], y[ix[f"{name}_omega_dot"]]
                dy[ix[f"{name}_omega"]] = wd
                dy[ix[f"{name}_omega_dot"]] = wn * wn * (uc - w) - 2 * par["damping_ratio"] * wn * wd
            elif par["time_constant"] > 0:
                dy[ix[f"{name}_omega"]] = (uc - w) / par["time_constant"]
        elif cls in ("cylinder", "double_rod_cylinder"):
            ap = math.pi / 4 * par["piston_diameter"] ** 2
            ar = ap - math.pi / 4 * par["rod_diameter"] ** 2
            if cls == "double_rod_cylinder":
                ap = ar
            xx, vv = x[po["rod"]], v[po["rod"]]
            va = par["dead_volume_cap"] + ap * xx
            vb = par["dead_volume_rod"] + ar * (par["stroke"] - xx)
            if va <= 0 or vb <= 0:
                raise FloatingPointError("chamber volume not positive")
            add(vol, po["a"], va)
            add(vol, po["b"], vb)
            add(qd, po["a"], -ap * vv)
            add(qd, po["b"], ar * vv)
            ql = (p[po["a"]] - p[po["b"]]) / par["leakage_resistance"]
            add(q, po["a"], -ql)
            add(q, po["b"], ql)
            fc = par["coulomb_friction"]
            fs = par["static_friction"] or fc
            ffr = par["viscous_damping"] * vv
            if fc > 0 or fs > 0:
                ffr += (fc + (fs - fc) * math.exp(-(vv / par["stribeck_velocity"]) ** 2)) \
                    * math.tanh(vv / par["friction_smoothing_velocity"])
            k, d, L = par["end_stop_stiffness"], par["end_stop_damping"], par["stroke"]
            fst = max(0.0, -k * xx - d * vv) if xx < 0 else \
                min(0.0, -k * (xx - L) - d * vv) if xx > L else 0.0
            add(force, po["rod"], ap * p[po["a"]] - ar * p[po["b"]] - ffr + fst)
            dy[ix[f"{name}_vol_leak"]] = ql

    def _valve_flows(self, comp, y, dy, p, s, q) -> None:
        cls, name, par, po = comp
        ix = self.index
        add = _add
        if cls == "pocv":
            pl, plo, pp = p[po["line"]], p[po["low"]], p[po["pilot"]]
            tr, phi = par["transition_pressure"], par["pilot_ratio"]
            if phi > 0:
                pil = _pilot_clip(pp - plo) if par["pilot_clip"] else pp - plo
                lam = _s(((plo - pl) + phi * pil - par["cracking_pressure"]) / tr)
            else:
                lc = _s((plo - pl - par["cracking_pressure"]) / tr)
                lp = _s((pp - plo - par["pilot_pressure"]) / tr)
                lam = 1 - (1 - lc) * (1 - lp)
            fl = _law(par, lam, plo - pl)
            add(q, po["line"], fl)
            add(q, po["low"], -fl)
            dy[ix[f"{name}_vol"]] = fl
        elif cls in ("relief", "check_valve"):
            dp = p[po["in"]] - p[po["out"]]
            opening = par["pressure"] if cls == "relief" else par["cracking_pressure"]
            dpo = p[po["in"]] if cls == "relief" and par["reference"] else dp
            lam = _s((dpo - opening) / par["transition_pressure"])
            fl = _law(par, lam, dp)
            add(q, po["in"], -fl)
            add(q, po["out"], fl)
            dy[ix[f"{name}_vol"]] = fl
        elif cls == "orifice":
            dp = p[po["a"]] - p[po["b"]]
            k = par["discharge_coefficient"] * par["area"] * math.sqrt(2 / par["fluid.density"])
            fl = k * dp / (dp * dp + par["transition_pressure"] ** 2) ** 0.25
            add(q, po["a"], -fl)
            add(q, po["b"], fl)
            dy[ix[f"{name}_vol"]] = fl
        elif cls == "valve43":
            sp, sd = y[ix[f"{name}_spool"]], y[ix[f"{name}_spool_rate"]]
            k = par["rated_flow"] / math.sqrt(par["rated_pressure_drop"])
            e, tr, lap = par["lap_leakage"], par["transition_pressure"], par["lap"]
            op, on = _openings(sp, e, lap, par["stroke_limit"])

            pp, pt, pa, pb = (p[po[n]] for n in ("p", "t", "a", "b"))
            qpa, qbt = _land(k * op, pp - pa, tr), _land(k * op, pb - pt, tr)
            qpb, qat = _land(k * on, pp - pb, tr), _land(k * on, pa - pt, tr)
            add(q, po["a"], qpa - qat)
            add(q, po["b"], qpb - qbt)
            add(q, po["p"], -(qpa + qpb))
            add(q, po["t"], qbt + qat)
            cmd = min(max(s[po["cmd"]], -1.0), 1.0)
            wn = par["natural_frequency"]
            dy[ix[f"{name}_spool"]] = sd
            dy[ix[f"{name}_spool_rate"]] = wn * wn * (cmd - sp) - 2 * par["damping_ratio"] * wn * sd

    def _integrate(self, comp, dy, p, v, s, q, qd, vol, force, y) -> None:
        cls, name, par, po = comp
        ix = self.index
        if cls == "volume":
            n = po["n"]
            pn, vn = p[n], par["volume"] + vol.get(n, 0.0)
            qnet = q.get(n, 0.0) + qd.get(n, 0.0)
            b = _bulk(pn, par)
            if qnet > 0 and b < 1e-3 * par["fluid.bulk_modulus"]:
                b = 1e-3 * par["fluid.bulk_modulus"]
            below = par["fluid.vapour_pressure"] - (pn + par["fluid.atmospheric_pressure"])
            dy[ix[f"{name}_p"]] = b / vn * qnet + (below / 1e-4 if below > 0 else 0.0)
            dy[ix[f"{name}_vol_ref"]] = math.exp(pn / par["fluid.bulk_modulus"]) * q.get(n, 0.0)
        elif cls == "cavity_volume":
            n = po["n"]
            _cavity_volume(par, self._y, dy, p[n], q.get(n, 0.0) + qd.get(n, 0.0),
                           par["volume"] + vol.get(n, 0.0), q.get(n, 0.0),
                           [ix[f"{name}_{k}"] for k in ("p", "cav", "vol_ref")])
        elif cls == "motor":
            _motor(par, po, self._y, dy, s, force.get(po["shaft"], 0.0),
                   [ix[f"{name}_{k}"] for k in ("omega", "z", "i", "e_el", "e_regen")])
        elif cls == "accumulator":
            n, beta = po["n"], par["fluid.bulk_modulus"]
            pn, patm = p[n], par["fluid.atmospheric_pressure"]
            pa, p0 = pn + patm, par["precharge_pressure"] + patm
            vg = par["volume"] * (p0 / pa) ** (1 / par["polytropic_index"]) if pa > p0 \
                else par["volume"]
            cap = par["port_volume"] / beta + vol.get(n, 0.0) / beta
            z, band = (pn - par["precharge_pressure"]) / par["transition_pressure"], \
                par["transition_pressure"]
            # d/dp of the oil held, S(z) (V0 - V_g): the smooth step's own slope included
            ds = 30 * z * z * (1 - z) ** 2 if 0 < z < 1 else 0.0
            cap += _s(z) * vg / (par["polytropic_index"] * pa) + ds / band * (par["volume"] - vg)
            dy[ix[f"{name}_p"]] = (q.get(n, 0.0) + qd.get(n, 0.0)) / cap
            dy[ix[f"{name}_vol_in"]] = q.get(n, 0.0)
        elif cls == "supply":
            qs = -q.get(po["n"], 0.0)
            dy[ix[f"{name}_vol"]], dy[ix[f"{name}_energy"]] = qs, qs * par["pressure"]
        elif cls == "motor":
            _motor(par, po, y, dy, s, force.get(po["shaft"], 0.0),
                   [ix[f"{name}_{k}"] for k in ("omega", "z", "i", "e_el", "e_regen")])
        elif cls == "mass":
            n = po["rod"]
            dy[ix[f"{name}_x"]] = v[n]
            dy[ix[f"{name}_v"]] = (force.get(n, 0.0) - s[po["force"]]) / par["mass"]


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _motor(par, po, y, dy, s, torque, ix):
    """The servo drive of docs/model.md [D1]-[D4]: shaft, PI speed loop, current, limits."""
    kt, r, ind, imax, vb = (par[k] for k in ("torque_constant", "resistance", "inductance",
                                             "current_limit", "bus_voltage"))
    jt = par["tuning_inertia"] or par["inertia"]
    wp = par["speed_bandwidth"] / math.sqrt(3 + math.sqrt(10))
    kp, ki = 2 * jt * wp / kt, jt * wp * wp / kt
    w, z = y[ix[0]], y[ix[1]]
    e = _clip(s[po["in"]], -par["max_speed"], par["max_speed"]) - w
    iref = kp * e + ki * z
    isat = _clip(iref, -imax, imax)
    if ind > 0:
        i = y[ix[2]]
        vcmd = kt * w + r * i + ind * par["current_bandwidth"] * (isat - i)
        vv = _clip(vcmd, -vb, vb)
        dy[ix[1]] = e + (isat - iref) / kp + (vv - vcmd) / (ind * par["current_bandwidth"] * kp)
        dy[ix[2]] = (vv - r * i - kt * w) / ind
    else:
        i = _clip(isat, (-vb - kt * w) / r, (vb - kt * w) / r)
        vv = r * i + kt * w
        dy[ix[1]] = e + (i - iref) / kp
    dy[ix[0]] = (kt * i - par["viscous_friction"] * w
                 - par["coulomb_friction"] * math.tanh(w / par["friction_smoothing_speed"])
                 + torque) / par["inertia"]
    dy[ix[3]], dy[ix[4]] = vv * i, max(-vv * i, 0.0)


def _shaft_pump(par, po, p, v, dy, ix, add):
    """The pump on a shaft of docs/model.md [P2]-[P4]: fill, slip, case drain, torque."""
    w, pa, pb, pd = v[po["shaft"]], p[po["a"]], p[po["b"]], p[po["drain"]]
    dp, k = pa - pb, par["displacement"] / (2 * math.pi)
    fill = _fill(par, pa, pb, w, par["friction_smoothing_speed"])
    qp = fill * par["volumetric_efficiency"] * k * w - par["leakage_coefficient"] * dp
    ce = par["external_leakage_coefficient"]
    qea, qeb = ce * (pa - pd), ce * (pb - pd)
    add("q", po["a"], qp - qea)
    add("q", po["b"], -qp - qeb)
    add("q", po["drain"], qea + qeb)
    th = math.tanh(w / par["friction_smoothing_speed"])
    tau = k * (dp + (1 / par["hydromechanical_efficiency"] - 1) * abs(dp) * th) \
        + par["viscous_friction"] * w + par["coulomb_friction"] * th
    add("f", po["shaft"], -tau)
    dy[ix[0]], dy[ix[1]], dy[ix[2]], dy[ix[3]] = qp, abs(qp), qp * dp, qea + qeb


def _fill(par, pa, pb, w, ws):
    """A pump's fill ratio [P1]: the suction port's smooth step, blended over ``ws``."""
    pv = par["fluid.vapour_pressure"]
    fa, fb = (_s((pn + par["fluid.atmospheric_pressure"] - pv) / (par["fill_pressure"] - pv))
              for pn in (pa, pb))
    sg = (1 + math.tanh(w / ws)) / 2
    return sg * fb + (1 - sg) * fa


def _cavity_volume(par, y, dy, pn, qnet, vtot, qports, ix):
    """The cavity volume of docs/model.md [K1]: the oil balance split between the
    liquid's compression and the vapour cavity."""
    vc = y[ix[1]]
    z = (pn + par["fluid.atmospheric_pressure"] - par["fluid.vapour_pressure"]) \
        / par["fluid.cavitation_transition"]
    sg = _s(0.5 - qnet / 1e-6)
    g = sg + (1 - sg) * _s(vc / par["fluid.cavity_band"])
    mu = _s(1 - z) * g  # 1 - lambda; S(z) + S(1 - z) = 1
    lam = 1 - mu
    bm = par["fluid.bulk_modulus"]
    if par["fluid.air_fraction"] > 0:  # the mixture's modulus of _bulk, without the fade
        pc = max(pn + par["fluid.atmospheric_pressure"], par["fluid.vapour_pressure"])
        n, a = par["fluid.polytropic_index"], par["fluid.air_fraction"]
        r = a / (1 - a) * (par["fluid.atmospheric_pressure"] / pc) ** (1 / n)
        bm = bm * (1 + r) / (1 + r * bm / (n * pc))
    vl = vtot - vc
    below = par["fluid.vapour_pressure"] - (pn + par["fluid.atmospheric_pressure"])
    dy[ix[0]] = lam * bm / vl * qnet + (below / 1e-4 if below > 0 else 0.0)
    dy[ix[1]] = -mu * qnet
    dy[ix[2]] = math.exp(pn / par["fluid.bulk_modulus"]) * qports


def _ramp(z: float) -> float:
    """The integral of the smooth step: 0, ``z^4 (z^2 - 3 z + 5/2)``, ``z - 1/2``."""
    return 0.0 if z <= 0 else z - 0.5 if z >= 1 else z ** 4 * (z * z - 3 * z + 2.5)


def _pilot_clip(x: float) -> float:
    """max(x, 0) smoothed over 10 mbar (the POCV's pilot clip, [M5a'])."""
    return 1e3 * _ramp(x / 1e3 + 0.5)


def _law(par, lam, dp):
    """The flow law of a check valve, relief or POCV [M5c]: laminar or turbulent."""
    g, gl = par["conductance"], par["leak_conductance"]
    if not par["flow_law"]:
        return (gl + (g - gl) * lam) * dp
    f = math.sqrt(par["rated_pressure_drop"]) * dp / (dp * dp + par["laminar_transition"] ** 2) ** 0.25
    return gl * dp + (g - gl) * lam * f


def _openings(sp, e, lap, lim):
    """The 4/3 valve's land openings [V1]: the metering travel saturated at the stroke
    limit (over 0.02), the lap, the lap leakage."""
    b = 0.02
    sm = sp - b * _ramp((sp - lim) / b + 0.5) + b * _ramp((-sp - lim) / b + 0.5)
    op = (sm - lap + math.hypot(sm - lap, e)) / 2 / (1 - lap)
    on = (-sm - lap + math.hypot(-sm - lap, e)) / 2 / (1 - lap)
    return op, on
