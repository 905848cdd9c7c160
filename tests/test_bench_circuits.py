"""``ehalab bench`` on every bundled circuit (issue 12 point 4): the
applicability rule, the nominal model each controller gets from the circuit
(against open-loop runs and the linearised plant), the per-circuit robustness
set and Monte Carlo, and the settings that carry an entry to a circuit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ehalab
from ehalab.bench import circuits as bench_circuits
from ehalab.bench import league as bench
from ehalab.model.scenario import load_scenario, schema


def test_every_bundled_circuit_has_a_step_and_a_sine_case():
    from ehalab.model.circuit import list_circuits

    got = {}
    for case in bench.CASES:
        sc = load_scenario(case)
        got.setdefault(sc.circuit.name, set()).add(sc["reference.kind"])
    # valve-cylinder-fixed-pump is valve-cylinder with another supply (the energy
    # comparison of docs/energy.md): the same valve control, which the league runs on
    # valve-cylinder; its supply changes the energy, not the tracking
    assert set(got) == set(list_circuits()) - {"valve-cylinder-fixed-pump"}
    assert all(kinds == {"steps", "sine"} for kinds in got.values()), got


@pytest.mark.parametrize("case", bench.CASES)
def test_the_applicability_rule(case):
    # the rule of docs/bench.md, restated: on a valve-controlled circuit a controller does
    # not apply if its nominal model is a pump's (arc) or its gains are the paper's literal
    # pump speeds; on every pump circuit all apply
    valve = load_scenario(case).circuit.name == "valve-cylinder"
    for e in bench.CONTROLLERS:
        why = bench.not_applicable(e.name, case)
        expect = valve and (e.model == "pump-force" or e.paper)
        assert (why is not None) == expect, (case, e.name, why)
        assert why is None or ("\n" not in why and len(why) > 20)


def test_the_rule_reads_the_entry_not_its_name():
    pid = bench.entry("pid")
    omega = dataclasses.replace(pid, name="x", needs=("x", "omega"))
    assert "omega" in bench_circuits.not_applicable(omega, "valve-cylinder-sine")
    assert bench_circuits.not_applicable(omega, "eha-double-rod-sine") is None
    pumped = dataclasses.replace(pid, name="y", model="pump-force")
    assert "pump" in bench_circuits.not_applicable(pumped, "valve-cylinder-step")
    with pytest.raises(ValueError, match="model 'nope'"):
        bench_circuits.not_applicable(dataclasses.replace(pid, model="nope"), "case3-sine")


def _steady_velocity(scenario, t0, t1, **ov):
    r = ehalab.simulate(scenario, overrides=ov)
    t, v = np.asarray(r["t"]), np.asarray(r["v"])
    return float(np.mean(v[(t > t0) & (t < t1)]))


def test_paper_nominal_model_is_the_controllers_defaults():
    nm = bench_circuits.nominal_model("case3-sine")
    sch = schema()
    assert nm.g_n == pytest.approx(sch["controller.afsmc.g_n"].default, rel=1e-5)
    assert nm.g_f == pytest.approx(sch["controller.arc.g_f"].default, rel=1e-5)
    assert nm.sigma == 1.0
    # the paper cases run unchanged: no circuit overrides
    for e in bench.CONTROLLERS:
        assert bench_circuits.circuit_overrides(e, "case4-afsmc-vs-asmc", e.gains) == {}


@pytest.mark.parametrize(("case", "openloop", "cmd"), [
    ("eha-double-rod-step", "eha-double-rod-openloop", 100 * 2 * np.pi / 60),
    ("eha-accumulator-step", "eha-accumulator-openloop", 100 * 2 * np.pi / 60),
    ("valve-cylinder-step", "valve-cylinder-openloop", 0.2)])
def test_velocity_gain_is_the_open_loop_steady_velocity(case, openloop, cmd):
    # k_v against the C plant's steady velocity in the open-loop profile's first phase
    # (+100 rpm or spool +0.2, 0.2 ... 0.5 s); for the valve, whose flow depends on the
    # force, viscous friction off (the nominal model takes the load at rest)
    ov = {"plant.cylinder.viscous_damping": 0.0} if cmd < 1 else {}
    v = _steady_velocity(openloop, 0.4, 0.5, **ov)
    assert v / cmd == pytest.approx(bench_circuits.nominal_model(case).k_v, rel=0.01)


def test_double_rod_input_gain_is_the_linearised_plant():
    # both lines sealed: x''' = ... + g u, g = C A^2 B of the linearised C plant
    case = "eha-double-rod-sine"
    ss = ehalab.linearize(case)
    a, b, c = (np.asarray(m) for m in (ss.A, ss.B, ss.C))
    g = float(c[0] @ a @ a @ b[:, 0])
    nm = bench_circuits.nominal_model(case)
    assert g == pytest.approx(nm.g_n, rel=0.02)
    assert nm.g_f == pytest.approx(nm.g_n * load_scenario(case)["plant.load.mass"])


def test_command_units_carry_the_gains_to_the_spool():
    case = "valve-cylinder-sine"
    nm = bench_circuits.nominal_model(case)
    e = bench.entry("afsmc-ff")
    ov, t0 = bench._case_overrides(case, e, quick=False)
    k = "controller.afsmc."
    # nominal model from the circuit, command limit the full opening
    assert ov[k + "g_n"] == nm.g_n and ov[k + "k_v"] == nm.k_v and ov[k + "u_max"] == 1.0
    # rad/s -> spool at equal velocity: r0 (rad/s) x sigma, delta_2 (1/rad^2) x sigma^-2
    sch = schema()
    assert ov[k + "r0"] == pytest.approx(sch[k + "r0"].default * nm.sigma)
    assert ov[k + "delta_2"] == pytest.approx(sch[k + "delta_2"].default / nm.sigma ** 2)
    # not command units: the tuned lambda and the observer's bandwidth stay
    assert ov[k + "lambda"] == e.gains[k + "lambda"]
    assert ov.get(k + "observer_bandwidth") == e.gains.get(k + "observer_bandwidth")
    assert t0 == 5.0  # the second half of the 10 s run
    adrc = bench._case_overrides(case, bench.entry("adrc"), quick=False)[0]
    # b0 from the circuit; the bandwidth omega_c is a frequency, not a command: unscaled
    assert adrc["controller.adrc.b0"] == nm.k_v
    assert adrc.get("controller.adrc.omega_c") == bench.entry("adrc").gains.get(
        "controller.adrc.omega_c")
    # a pump circuit keeps the pump-speed gains; its nominal model is its own
    dr = bench._case_overrides("eha-double-rod-step", bench.entry("vffpi"), quick=False)[0]
    vg = bench.entry("vffpi").gains   # the tuned pump-speed gains, unscaled
    assert all(dr.get(f"controller.vffpi.{g}") == vg.get(f"controller.vffpi.{g}")
               for g in ("kp", "ki"))
    assert dr["controller.vffpi.k_v"] == pytest.approx(
        bench_circuits.nominal_model("eha-double-rod-step").k_v)


@pytest.mark.parametrize("case", bench.CASES)
def test_robustness_set_and_monte_carlo_per_circuit(case):
    circuit = load_scenario(case).circuit.name
    keys = set(schema(load_scenario(case).circuit))
    names = [v.name for v in bench.case_variants(case)]
    valve, drive = circuit == "valve-cylinder", circuit == "eha-drive"
    assert ("servo" in names) != (valve or drive) and ("spool" in names) == valve
    assert ("drive" in names) == drive
    # the plant variants (the sensing variants are bench.sensing's, on every circuit)
    assert set(names) - {"servo", "spool", "drive"} == {"nominal", "mass", "beta", "coulomb",
                                               "leakage", "sample-time"}
    dists = bench.mc_dists(case)
    assert all(d.split("=")[0] in keys for d in dists)
    if circuit == "eha-paper":
        assert dists == bench.MC_DISTS
    else:
        assert set(bench.MC_CIRCUIT_DISTS.get(circuit, [])) <= set(dists)
    assert len(dists) >= 5


def test_valve_circuit_energy_is_what_its_supply_delivers():
    # no pump: the C batch's energy metric is the supply's int Q_s p_s dt (the result's
    # energy_supply column), and the pump's hydraulic_energy is not defined (NaN)
    from ehalab import studies

    r = studies.sweep("valve-cylinder-step", "pid", [("sensor.seed", [1])], executor="serial",
                      progress=False)
    row = r.df.iloc[0]
    e = np.asarray(ehalab.simulate("valve-cylinder-step", "pid")["energy_supply"])
    assert row["energy_pump"] == pytest.approx(e[-1] - e[0], rel=1e-9)
    assert row["energy_pump"] > 0 and np.isnan(row["hydraulic_energy"])
