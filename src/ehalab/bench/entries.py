"""The bench as data: its entries (which controller, tuned how, with which nominal model
and measured signals), the robustness variants, the Monte Carlo distributions, the cases,
the training cases and the tuning setup. :mod:`ehalab.bench.league` runs them (and
re-exports them); :mod:`ehalab.bench.tuning` tunes them."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources

__all__ = ["MM", "KV", "PREFILTER_TAU", "Entry", "TUNED", "TUNED_FILE", "SMC", "PUMP_FORCE",
           "CONTROLLERS", "entry", "Variant", "VARIANTS", "MC_DISTS", "MC_CIRCUIT_DISTS", "PAPER_CASES",
           "CIRCUIT_CASES", "CASES", "T_STEADY", "QUICK_CASES", "TRAINING", "TUNING",
           "CLASS_FEEDBACK", "CLASS_PERIODIC"]


MM = 1e-3
KV = 0.011549296585513720  # m/s per rad/s: eta_v D / (2 pi A_p) of the paper plant
#: s, the step prefilter every controller once shared on step cases. No longer applied:
#: each entry's own prefilter is tuned (``Entry.step_gains``); kept for older readers
PREFILTER_TAU = 0.3

#: the ranking classes: pure feedback, and entries that know the reference period
CLASS_FEEDBACK = "feedback"
CLASS_PERIODIC = "periodic: knows the reference period"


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
        The paper's controller structure (its literal law; its gains are tuned like
        every entry's, :mod:`ehalab.bench.tuning`).
    model : str
        Its nominal plant model, a key of :data:`ehalab.bench.circuits.MODELS`
        (``"none"``, ``"velocity"``, ``"third-order"``, ``"pump-force"``): decides
        the circuits it applies to (docs/bench.md, "Circuits").
    needs : tuple of str
        The measured signals it reads under ideal sensing.
    step_gains : dict
        ``controller.<builtin>.<key>`` values applied on step cases only: its own
        reference shaping (``prefilter_tau``, 0 = none), tuned.
    knows_period : bool
        It is given the reference period (the ASMC / AFSMC Fourier basis, keys
        ``period`` and ``harmonics`` > 0): knowledge no feedback entry has.
    cls : str
        Its ranking class (:data:`CLASS_FEEDBACK` or :data:`CLASS_PERIODIC`), set
        from ``knows_period``.
    """

    name: str
    builtin: str
    label: str
    gains: dict = field(default_factory=dict)
    position_only: dict | None = field(default_factory=dict)
    paper: bool = False
    model: str = "none"
    needs: tuple[str, ...] = ("x",)
    step_gains: dict = field(default_factory=dict)
    knows_period: bool = False
    cls: str = ""

    def __post_init__(self) -> None:
        if not self.cls:
            object.__setattr__(self, "cls", CLASS_PERIODIC if self.knows_period
                               else CLASS_FEEDBACK)


def _k(builtin: str, **kw) -> dict:
    return {f"controller.{builtin}.{k}": v for k, v in kw.items()}


#: the package's tuned gains with their provenance (``ehalab bench --tune-gains``,
#: :mod:`ehalab.bench.tuning`)
TUNED_FILE = "tuned.json"


def _load_tuned() -> dict:
    """``{entry: {"gains": {...}, "step_gains": {...}, ...provenance}}`` from the
    package's :data:`TUNED_FILE` (empty when it is absent)."""
    try:
        text = resources.files(__package__).joinpath(TUNED_FILE).read_text()
    except FileNotFoundError:
        return {}
    return json.loads(text).get("entries", {})


#: per entry: its tuned gains (``gains``, ``step_gains``: ``{key: SI value}``) and their
#: provenance, as stored in :data:`TUNED_FILE`; an entry missing here runs on its fixed
#: settings and the scenario's (its league row says 0 tuning trials)
TUNED: dict[str, dict] = _load_tuned()


def _tuned(name: str, builtin: str) -> dict:
    return _k(builtin, **TUNED.get(name, {}).get("gains", {}))


def _tuned_steps(name: str, builtin: str) -> dict:
    return _k(builtin, **TUNED.get(name, {}).get("step_gains", {}))


#: the SMC family's nominal model (the third-order x(3) = f + g_n u) and what it reads
SMC = {"model": "third-order", "needs": ("x", "v", "a")}
#: the pressure-feedback controllers' nominal model (the pump's flow drives the hydraulic
#: force) and what they read
PUMP_FORCE = {"model": "pump-force", "needs": ("x", "v", "p1", "p2")}


def _with_tuned(name: str, builtin: str, label: str, fixed: dict | None = None, **kw) -> Entry:
    """An entry with its fixed settings, then its tuned gains (:data:`TUNED`) on top."""
    return Entry(name, builtin, label, {**(fixed or {}), **_tuned(name, builtin)},
                 step_gains=_tuned_steps(name, builtin), **kw)


#: the league's controllers, in one place: a new one is one line here and its search
#: space in TUNING["params"] (every entry is tuned by the same procedure)
CONTROLLERS: list[Entry] = [
    _with_tuned("pid-paper", "pid", "the paper's PID (literal: derivative of e, no filter)",
           paper=True),
    _with_tuned("pid", "pid", "PID, derivative on measurement, 20 ms derivative filter, anti-windup",
           _k("pid", derivative_on_measurement=1.0, derivative_filter=0.02, anti_windup=1.0)),
    _with_tuned("vffpi", "vffpi", "velocity feed-forward + PI", model="velocity"),
    _with_tuned("adrc", "adrc", "linear ADRC, first-order ESO", model="velocity"),
    _with_tuned("arc", "arc", "backstepping adaptive robust control (Yao), pressure feedback",
           position_only=None, **PUMP_FORCE),
    _with_tuned("mpc", "mpc", "linear MPC, condensed QP by FISTA, pressure feedback",
           position_only=None, **PUMP_FORCE),
    _with_tuned("afsmc-const", "afsmc", "the paper's AFSMC law with a constant basis (harmonics 0: "
           "not given the reference period)", _k("afsmc", harmonics=0.0),
           position_only=_k("afsmc", sensing=1.0), **SMC),
    _with_tuned("asmc-paper", "asmc", "the paper's ASMC (sign law, Fourier basis on the reference "
           "period)", _k("asmc", psi=0.0), position_only=_k("asmc", sensing=1.0),
           paper=True, knows_period=True, **SMC),
    _with_tuned("asmc-bl", "asmc", "ASMC with a boundary layer (Fourier basis on the reference "
           "period)", position_only=_k("asmc", sensing=1.0), knows_period=True, **SMC),
    _with_tuned("afsmc-paper", "afsmc", "the paper's AFSMC (fuzzy hitting law, adaptive r, Fourier "
           "basis on the reference period)", position_only=_k("afsmc", sensing=1.0),
           paper=True, knows_period=True, **SMC),
    _with_tuned("afsmc-ff", "afsmc", "AFSMC with velocity feed-forward (k_v), Fourier basis on the "
           "reference period", _k("afsmc", k_v=KV), position_only=_k("afsmc", sensing=1.0),
           knows_period=True, **SMC),
]


def entry(name: str) -> Entry:
    """The league entry called ``name``.

    Parameters
    ----------
    name : str
        An entry's name (:data:`CONTROLLERS`).

    Returns
    -------
    Entry
        That entry.

    Raises
    ------
    ValueError
        No entry has that name (the message lists the names).
    """
    for e in CONTROLLERS:
        if e.name == name:
            return e
    raise ValueError(f"bench controller {name!r}: not one of "
                     f"{', '.join(e.name for e in CONTROLLERS)}")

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

#: the training cases of the tuning, held apart from the test cases (:data:`CASES`): the
#: paper circuit with other masses, amplitudes, frequencies, loads and frictions, each a
#: few seconds long. ``base``: the bundled scenario they override; sine cases are scored
#: over their second half, step cases over the whole run (as the league does)
TRAINING: list[dict] = [
    {"name": "sine-0.25Hz-25mm-80kg-coulomb50", "base": "case3-sine",
     "why": "slow large sine, light load, Coulomb friction the test cases lack",
     "overrides": {"plant.load.mass": "80 kg", "plant.initial.position": "45 mm",
                   "plant.cylinder.coulomb_friction": "50 N",
                   "reference.offset": "45 mm", "reference.amplitude": "25 mm",
                   "reference.frequency": "0.25 Hz",
                   "load.amplitude": "600 N", "load.frequency": "0.25 Hz",
                   "sim.duration": "8 s"}},
    {"name": "sine-1Hz-8mm-140kg-servo150", "base": "case4-afsmc-vs-asmc",
     "why": "fast small sine, heavy mass, the load in phase with the reference, a slow "
            "2nd-order servo (150 rad/s, damping 0.7) the test cases lack: gains must keep "
            "a margin against actuator lag (the drive's speed loop, a valve's spool)",
     "overrides": {"plant.load.mass": "140 kg", "plant.initial.position": "55 mm",
                   "plant.servo.natural_frequency": "150 rad/s",
                   "plant.servo.damping_ratio": 0.7,
                   "reference.offset": "55 mm", "reference.amplitude": "8 mm",
                   "reference.frequency": "1 Hz",
                   "load.amplitude": "500 N", "load.frequency": "1 Hz", "load.phase": "0 deg",
                   "sim.duration": "5 s"}},
    {"name": "multistep-1.2kN-120kg", "base": "case2-multistep",
     "why": "steps of other heights both ways under a larger constant load (the relief "
            "valve holds 1.57 kN: 1.2 kN leaves the controller room)",
     "overrides": {"plant.load.mass": "120 kg", "plant.initial.position": "20 mm",
                   "reference.offset": "20 mm", "reference.times": ["0 s", "2.5 s", "5 s"],
                   "reference.values": ["45 mm", "30 mm", "70 mm"],
                   "load.offset": "1.2 kN", "sim.duration": "7.5 s"}},
    {"name": "step-load-step-90kg", "base": "case1-step-100kg",
     "why": "disturbance rejection: a 0.9 kN load step during the hold",
     "overrides": {"plant.load.mass": "90 kg", "plant.initial.position": "30 mm",
                   "plant.cylinder.coulomb_friction": "30 N",
                   "reference.offset": "30 mm", "reference.values": ["60 mm"],
                   "load.kind": "steps", "load.offset": "300 N", "load.times": ["3 s"],
                   "load.values": ["1.2 kN"], "sim.duration": "6 s"}},
]

_SMC_COMMON = ["lambda=2:30:log", "q_a=1e-5:1e-1:log", "observer_bandwidth=5:150:log"]
_PREFILTER = "prefilter_tau=0:1"

#: one tuning procedure for every entry: the same searches, seed, trial count, training set
#: and objective (:func:`ehalab.bench.score.objective` over the training runs), the best
#: point of two independent TPE searches of 150 trials: Optuna's defaults (10 random
#: start-up trials), and one started wide (the entry's untuned gains first, then 49 random
#: trials: ``tpe-explore``); docs/controllers.md section 18. Each entry's search space
#: (``controller.<builtin>.`` keys, SI) in ``params``, its step reference shaping
#: (``prefilter_tau``, applied on step cases only) included
TUNING = {
    "trials": 300, "seed": 0,
    "sampler": "optuna TPESampler: the best of 150 trials with its defaults and 150 started "
               "wide (the untuned gains, 49 random, then TPE)",
    "searches": [{"sampler": "tpe", "trials": 150, "start": "none"},
                 {"sampler": "tpe-explore", "trials": 150, "start": "untuned"}],
    "objective": "ehalab.bench.score.objective",
    "training": [c["name"] for c in TRAINING],
    "step_keys": ["prefilter_tau"],
    "params": {
        "pid-paper": ["kp=50:5000:log", "ki=1:1e5:log", "kd=0:20", _PREFILTER],
        "pid": ["kp=50:5000:log", "ki=1:1e5:log", "kd=0:20", _PREFILTER],
        "vffpi": ["kp=50:5000:log", "ki=1:1e5:log", _PREFILTER],
        "adrc": ["omega_c=1:50:log", "omega_o=5:300:log", _PREFILTER],
        "arc": ["k1=2:50:log", "k2=100:5000:log", "k3=2:50:log",
                "observer_bandwidth=20:400:log", _PREFILTER],
        "mpc": ["w_du=1e-4:10:log", "observer_bandwidth=5:50:log",
                "velocity_observer_bandwidth=20:400:log", _PREFILTER],
        "afsmc-const": [*_SMC_COMMON, _PREFILTER],
        "asmc-paper": [*_SMC_COMMON, "eta=0.05:10:log", _PREFILTER],
        "asmc-bl": [*_SMC_COMMON, "eta=0.05:10:log", "psi=0.01:10:log", _PREFILTER],
        "afsmc-paper": [*_SMC_COMMON, _PREFILTER],
        "afsmc-ff": [*_SMC_COMMON, _PREFILTER],
    },
}
