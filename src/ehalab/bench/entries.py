"""The bench as data: its entries (which controller, tuned how, with which nominal model
and measured signals), the robustness variants, the Monte Carlo distributions, the cases
and the tuning setup. :mod:`ehalab.bench.league` runs them (and re-exports them)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["MM", "KV", "PREFILTER_TAU", "Entry", "TUNED", "SMC", "PUMP_FORCE", "CONTROLLERS",
           "Variant", "VARIANTS", "MC_DISTS", "MC_CIRCUIT_DISTS", "PAPER_CASES", "CIRCUIT_CASES",
           "CASES", "T_STEADY", "QUICK_CASES", "TUNING"]


MM = 1e-3
KV = 0.011549296585513720  # m/s per rad/s: eta_v D / (2 pi A_p) of the paper plant
PREFILTER_TAU = 0.3  # s, the AFSMC's step prefilter, given to every controller on step cases


@dataclass(frozen=True)
class Entry:
    """A controller of the league: a built-in with its settings.

    Parameters
    ----------
    name : str
        League name.
    builtin : str
        Built-in controller (:func:`ehalab.sim.controllers.builtin_controllers`).
    label : str
        What it is, in a few words.
    gains : dict
        ``controller.<builtin>.<key>`` values (SI) on top of the scenario's.
    position_only : dict or None
        Extra settings under position-only sensing (the observer switch);
        None: the controller needs more than the position (not applicable).
    paper : bool
        The paper's controller as the paper gives it (not tuned here).
    model : str
        Its nominal plant model, a key of :data:`ehalab.bench.circuits.MODELS`
        (``"none"``, ``"velocity"``, ``"third-order"``, ``"pump-force"``): decides
        the circuits it applies to (docs/bench.md, "Circuits").
    needs : tuple of str
        The measured signals it reads under ideal sensing.
    """

    name: str
    builtin: str
    label: str
    gains: dict = field(default_factory=dict)
    position_only: dict | None = field(default_factory=dict)
    paper: bool = False
    model: str = "none"
    needs: tuple[str, ...] = ("x",)


def _k(builtin: str, **kw) -> dict:
    return {f"controller.{builtin}.{k}": v for k, v in kw.items()}


#: the tuned gains, from :func:`tune_gains` (``ehalab bench --tune-gains``), budget and
#: objective in :data:`TUNING`; the values are also the C defaults of adrc, arc, vffpi
TUNED: dict[str, dict[str, float]] = {
    "pid": {"kp": 709.0, "ki": 19400.0, "kd": 5.58},
    "asmc-bl": {"lambda": 29.7, "eta": 0.767, "psi": 0.542},
    "afsmc-ff": {"lambda": 27.2, "q_a": 3.42e-4},
    "adrc": {},    # omega_c 9.85, omega_o 26.7: the C defaults
    "arc": {},     # k1 46.2, k2 4690, k3 45.4: the C defaults
    "vffpi": {},   # kp 453, ki 18600: the C defaults
    "mpc": {},     # the C defaults
}

#: the SMC family's nominal model (the third-order x(3) = f + g_n u) and what it reads
SMC = {"model": "third-order", "needs": ("x", "v", "a")}
#: the pressure-feedback controllers' nominal model (the pump's flow drives the hydraulic
#: force) and what they read
PUMP_FORCE = {"model": "pump-force", "needs": ("x", "v", "p1", "p2")}

#: the league's controllers, in one place: a new one is one line here (and its
#: search space in TUNING["params"] if it is tuned)
CONTROLLERS: list[Entry] = [
    Entry("pid-paper", "pid", "the paper's PID (Kp 0.43 rpm/mm, literal: derivative of e, no "
          "filter)", paper=True),
    Entry("pid", "pid", "PID, derivative on measurement, 20 ms derivative filter, anti-windup",
          {**_k("pid", derivative_on_measurement=1.0, derivative_filter=0.02, anti_windup=1.0),
           **_k("pid", **TUNED["pid"])}),
    Entry("vffpi", "vffpi", "velocity feed-forward + PI", _k("vffpi", **TUNED["vffpi"]),
          model="velocity"),
    Entry("adrc", "adrc", "linear ADRC, first-order ESO", _k("adrc", **TUNED["adrc"]),
          model="velocity"),
    Entry("arc", "arc", "backstepping adaptive robust control (Yao), pressure feedback",
          _k("arc", **TUNED["arc"]), position_only=None, **PUMP_FORCE),
    Entry("mpc", "mpc", "linear MPC, condensed QP by FISTA, pressure feedback",
          _k("mpc", **TUNED["mpc"]), position_only=None, **PUMP_FORCE),
    Entry("asmc-paper", "asmc", "the paper's ASMC (sign law, eta = 1.5 rad/s)",
          position_only=_k("asmc", sensing=1.0), paper=True, **SMC),
    Entry("asmc-bl", "asmc", "ASMC with a boundary layer",
          _k("asmc", **TUNED["asmc-bl"]), position_only=_k("asmc", sensing=1.0), **SMC),
    Entry("afsmc-paper", "afsmc", "the paper's AFSMC (our defaults, docs/controllers.md)",
          position_only=_k("afsmc", sensing=1.0), paper=True, **SMC),
    Entry("afsmc-ff", "afsmc", "AFSMC with velocity feed-forward (k_v), gains tuned like the "
          "others", {**_k("afsmc", k_v=KV), **_k("afsmc", **TUNED["afsmc-ff"])},
          position_only=_k("afsmc", sensing=1.0), **SMC),
]


@dataclass(frozen=True)
class Variant:
    """A robustness variant: one study axis (values = the variant's points)."""

    name: str
    key: str
    values: tuple
    labels: tuple[str, ...]
    overrides: dict = field(default_factory=dict)
    sensing: bool = False   # position-only sensing: each controller's observer switch


VARIANTS: list[Variant] = [
    Variant("nominal", "sensor.seed", (1,), ("nominal",)),
    Variant("mass", "plant.load.mass", (60.0, 160.0), ("mass 60 kg", "mass 160 kg")),
    Variant("beta", "plant.fluid.bulk_modulus", (1.0e9,), ("beta 1.0 GPa",)),
    Variant("coulomb", "plant.cylinder.coulomb_friction", (100.0,), ("Coulomb 100 N",)),
    Variant("servo", "plant.servo.natural_frequency", (200.0,), ("servo 2nd order 200 rad/s",),
            {"plant.servo.damping_ratio": 0.7}),
    # in the servo's place on the valve circuit (no servo there): its spool, already
    # 2nd order at 188 rad/s (30 Hz), slowed to about half (a 16 Hz proportional valve)
    Variant("spool", "plant.valve.natural_frequency", (100.0,), ("spool 2nd order 100 rad/s",),
            {"plant.valve.damping_ratio": 0.7}),
    # in the servo's place on eha-drive (a motor and its drive): its speed loop slowed
    # from 50 Hz to 16 Hz
    Variant("drive", "plant.motor.speed_bandwidth", (100.0,), ("drive speed loop 100 rad/s",)),
    Variant("leakage", "plant.cylinder.leakage_resistance", (1e13,), ("leakage x10",)),
    Variant("position-only", "sensor.position_noise", (5e-6,),
            ("position only, 5 um noise, 1 um quantum",), {"sensor.position_quantum": 1e-6},
            sensing=True),
    Variant("sample-time", "sim.sample_time", (1e-3, 2e-2), ("sample 1 ms", "sample 20 ms")),
]

#: plausible ranges of the unstated plant parameters (as ehalab.paper's ranges) and of the load
MC_DISTS = [
    "plant.load.mass=uniform(60kg,160kg)",
    "plant.fluid.bulk_modulus=uniform(1.0GPa,1.8GPa)",
    "plant.cylinder.viscous_damping=uniform(500,2000)",
    "plant.cylinder.leakage_resistance=loguniform(1e13,1e15)",
    "plant.pump.volumetric_efficiency=uniform(0.90,0.98)",
    "plant.cylinder.coulomb_friction=uniform(0N,100N)",
    "plant.servo.time_constant=uniform(0s,5ms)",
    # real POCVs (docs/model.md [M5a']); the paper's fixed pilot (0) is another model,
    # checked by the claims' range ends, not drawn here
    "plant.pocv.pilot_ratio=uniform(2,5)",
]

#: what the Monte Carlo draws on another circuit: MC_DISTS' keys that the circuit has, plus
#: these (the valve circuit has no pump or servo: the valve's flow gain and spool bandwidth
#: stand in for eta_v and the servo lag; an accumulator loses pre-charge in service)
MC_CIRCUIT_DISTS = {
    "eha-accumulator": ["plant.accumulator.precharge_pressure=uniform(4bar,6bar)"],
    # the drive's speed loop in the servo lag's place; the pump's slip in eta_v's
    "eha-drive": ["plant.motor.speed_bandwidth=uniform(150,450)",
                  "plant.pump.leakage_coefficient=uniform(1e-12,4e-12)"],
    "valve-cylinder": ["plant.valve.rated_flow=uniform(9L/min,11L/min)",
                       "plant.valve.natural_frequency=uniform(150,250)",
                       "plant.supply.pressure=uniform(90bar,110bar)"],
}

PAPER_CASES = ["case1-step-100kg", "case1-step-130kg", "case2-multistep", "case3-sine",
               "case4-afsmc-vs-asmc"]
#: a step and a sine tracking case on each other bundled circuit
CIRCUIT_CASES = ["eha-accumulator-step", "eha-accumulator-sine", "eha-double-rod-step",
                 "eha-double-rod-sine", "eha-drive-step", "eha-drive-sine", "valve-cylinder-step",
                 "valve-cylinder-sine"]
CASES = PAPER_CASES + CIRCUIT_CASES
#: start of the steady window of the paper's sine cases [s]: the second half of every sine
#: case's run
T_STEADY = 10.0
QUICK_CASES = ["case1-step-100kg", "case3-sine", "valve-cylinder-step"]

#: one tuning procedure for every tuned controller: the same budget and objective
TUNING = {
    "scenarios": ["case3-sine", "case4-afsmc-vs-asmc"],
    "objective": "rmse", "t_start": 2.0, "aggregate": "max", "trials": 40, "seed": 0,
    "dists": ["plant.load.mass=uniform(60kg,160kg)"], "samples": 3,
    "params": {
        "pid": ["kp=50:5000:log", "ki=1:20000:log", "kd=0:20"],
        "vffpi": ["kp=50:5000:log", "ki=1:20000:log"],
        "mpc": ["w_du=1e-4:10:log", "observer_bandwidth=5:50:log"],
        "adrc": ["omega_c=1:50:log", "omega_o=5:300:log"],
        "arc": ["k1=2:50:log", "k2=100:5000:log", "k3=2:50:log"],
        "asmc-bl": ["lambda=2:30:log", "eta=0.05:10:log", "psi=0.01:10:log"],
        "afsmc-ff": ["lambda=2:30:log", "q_a=1e-5:1e-1:log"],
    },
}
