"""Scenarios: TOML files (or dicts) of dotted keys with units, validated
against one schema built from the C core's parameter tables plus the
simulation, signal and sensor keys defined here.

Every key is listed in ``docs/scenario-reference.md`` (generated from
:func:`schema`, and tested against it).
"""

from __future__ import annotations

import copy
import math
import re
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from . import core as _core
from .circuit import DEFAULT_CIRCUIT, Circuit, CircuitError, load_circuit
from .units import UnitError, to_si

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scenario", "ScenarioError", "load_scenario", "list_scenarios", "bundled_text",
           "schema", "Key", "BUILTIN_CONTROLLERS", "reference_markdown", "relief_hold",
           "start_warnings"]

BUILTIN_CONTROLLERS = tuple(_core.CTRL_TYPES)
_INDEXED = re.compile(r"^(?P<key>[\w.]+)\[(?P<i>\d+)\]$")
SOLVERS = {"rk4": 0, "dopri5": 1, "extrapolation": 3}
# 2 was "rosenbrock" (ode23s): wrong at its default tolerance (1 mm, 50 bar on
# case3-sine), removed; a scenario naming it gets this one line
REMOVED_SOLVERS = {"rosenbrock": "it was inaccurate at its default tolerance (about 1 mm and "
                   "50 bar off on case3-sine); use extrapolation (stiff, the default), dopri5 or rk4"}


#: largest scenario file read: far above any real one (the bundled ones are ~2 kB),
#: far below what makes parsing slow (a 12 M-entry array is ~100 MB)
MAX_FILE_BYTES = 1_000_000


class ScenarioError(ValueError):
    """Invalid scenario: the message names the key, the value and the limit."""


@dataclass(frozen=True)
class Key:
    """One scenario key of the schema.

    Attributes
    ----------
    key : str
        Dotted key.
    unit : str
        SI unit (pint syntax; ``""`` if dimensionless).
    default : object
        Default value (SI).
    lo, hi : float or None
        Admissible range (inclusive).
    doc : str
        Meaning.
    kind : str
        ``float``, ``int``, ``str``, ``list`` or ``strlist``.
    choices : tuple of str
        Admissible values of a ``str`` key.
    """

    key: str
    unit: str
    default: Any
    lo: float | None
    hi: float | None
    doc: str
    kind: str = "float"  # float | int | str | list | strlist
    choices: tuple[str, ...] = ()


def _signal_keys(prefix: str, unit: str, what: str) -> list[Key]:
    return [
        Key(f"{prefix}.kind", "", "const", None, None,
            f"{what}: const | steps | sine | table", "str", tuple(_core.SIG_KINDS)),
        Key(f"{prefix}.offset", unit, 0.0, -1e12, 1e12,
            f"{what}: constant value, initial value of steps, or sine offset"),
        Key(f"{prefix}.amplitude", unit, 0.0, -1e12, 1e12, f"{what}: sine amplitude"),
        Key(f"{prefix}.frequency", "Hz", 0.0, 0.0, 1e6, f"{what}: sine frequency"),
        Key(f"{prefix}.phase", "rad", 0.0, -1e6, 1e6,
            f"{what}: sine phase (a value 90 deg ahead of a sine reference has phase +pi/2)"),
        Key(f"{prefix}.start", "s", 0.0, -1e9, 1e9,
            f"{what}: time origin t0 of the sine (value held before it)"),
        Key(f"{prefix}.times", "s", [], None, None,
            f"{what}: switching times (steps) or breakpoints (table), increasing", "list"),
        Key(f"{prefix}.values", unit, [], None, None,
            f"{what}: values from each switching time on (steps) or at each breakpoint (table)",
            "list"),
    ]


def schema(circuit: str | Circuit = DEFAULT_CIRCUIT) -> dict[str, Key]:
    """All scenario keys of a circuit's scenarios, in documentation order.

    Parameters
    ----------
    circuit : str or Circuit
        Bundled circuit name or circuit file (default: the paper's).

    Returns
    -------
    dict of str to Key
        Dotted key -> its unit, default, admissible range and description.
    """
    return dict(circuit_schema(circuit if isinstance(circuit, Circuit) else load_circuit(circuit)))


def _schema_list(circ: Circuit) -> list[Key]:
    cmd_unit, cmd_doc = circ.command
    keys = [
        Key("name", "", "", None, None, "scenario name", "str"),
        Key("circuit", "", DEFAULT_CIRCUIT, None, None,
            "the circuit simulated: a bundled name (`ehalab circuits`) or a circuit file", "str"),
        Key("description", "", "", None, None, "what the scenario shows", "str"),
        Key("preset", "", "paper", None, None,
            "parameter preset the plant keys override (only `paper`: Table 1 + our choices)",
            "str", ("paper",)),
        Key("default_controller", "", "pid", None, None,
            "controller run when none is named (--controller)", "str",
            BUILTIN_CONTROLLERS),
        Key("compare", "", [], None, None,
            "controllers compared by `ehalab reproduce` (the paper's pairing)", "strlist"),
        Key("sim.duration", "s", 5.0, 1e-6, 1e7, "simulated time"),
        Key("sim.sample_time", "s", 0.01, 1e-6, 100.0,
            "control sample time (zero-order hold on the command)"),
        Key("sim.solver", "", "extrapolation", None, None,
            ("integrator between samples: rk4 (fixed step) | dopri5 (explicit, adaptive) | "
             "extrapolation (linearly implicit Euler extrapolation, order 4, adaptive, stiff)"),
            "str", tuple(SOLVERS)),
        Key("sim.step", "s", 1e-5, 1e-9, 100.0,
            "RK4 step (the sample time must be an integer multiple of it); initial step of "
            "the adaptive solvers"),
        Key("sim.rtol", "", 1e-6, 1e-13, 1e-2, "relative tolerance of the adaptive solvers"),
        Key("sim.max_steps", "", 1_000_000, 1, 1e12,
            "most integrator steps in one sample before the run fails", "int"),
        Key("sensor.position_noise", "m", 0.0, 0.0, 1.0,
            "standard deviation of Gaussian position-sensor noise"),
        Key("sensor.position_quantum", "m", 0.0, 0.0, 1.0,
            "position-sensor quantisation step (0 = none)"),
        Key("sensor.seed", "", 1, 0, 2**63, "seed of the sensor-noise generator", "int"),
    ]
    keys += _signal_keys("reference", "m", "position reference x_ref")
    keys += _signal_keys("load", "N", "external force F opposing extension (eq. 1)")
    keys += _signal_keys("command", cmd_unit, cmd_doc)
    for k, unit, d, lo, hi, doc in circ.params:
        keys.append(Key(f"plant.{k}", unit, d, lo, hi, doc))
    for name in BUILTIN_CONTROLLERS:
        for k, unit, d, lo, hi, doc in _core.ctrl_table(name):
            keys.append(Key(f"controller.{name}.{k}", unit, d, lo, hi, doc))
    return keys


_SCHEMAS: dict[str, dict[str, Key]] = {}


def circuit_schema(circ: Circuit | None = None) -> dict[str, Key]:
    """The schema of a loaded circuit, remembered (not a copy: do not modify it).

    Parameters
    ----------
    circ : Circuit, optional
        The circuit (default: the paper's).
    """
    if circ is None:
        circ = load_circuit(DEFAULT_CIRCUIT)
    tag = circ.netlist + circ.command[0]
    if tag not in _SCHEMAS:
        _SCHEMAS[tag] = {k.key: k for k in _schema_list(circ)}
    return _SCHEMAS[tag]


def _flatten(d: dict, prefix: str = "", source: str = "<dict>",
             seen: dict[str, str] | None = None) -> dict[str, Any]:
    """Nested tables -> dotted keys. One key given twice, in any two spellings
    (``"plant.load.mass"`` at the top and ``load.mass`` in ``[plant]``), is an
    error: TOML refuses plain duplicates, and two spellings must not let the
    last one win silently."""
    out: dict[str, Any] = {}
    seen = {} if seen is None else seen
    if not isinstance(d, dict):
        raise ScenarioError(f"{source}: expected a table of keys, got {type(d).__name__}")
    for k, v in d.items():
        if not isinstance(k, str):
            raise ScenarioError(f"{source}: key {k!r} is not a string")
        key = f"{prefix}{k}"
        spelled = f"{k!r} in [{prefix[:-1]}]" if prefix else repr(k)
        if isinstance(v, dict):
            out.update(_flatten(v, key + ".", source, seen))
            continue
        if key in seen:
            raise ScenarioError(f"{source}: key {key!r} is given twice, as {seen[key]} and as "
                                f"{spelled}: keep one")
        seen[key] = spelled
        out[key] = v
    return out


def _plain(value: Any, key: str) -> Any:
    """numpy scalars, 0-d and 1-d arrays and tuples as plain Python values."""
    if isinstance(value, np.ndarray):
        if value.ndim > 1:
            raise ScenarioError(f"{key}: a {value.ndim}-d array of shape {value.shape}; a value "
                                "is a number, a string or a 1-d list")
        if value.ndim == 1 and value.size > _core.MAXPTS:
            raise ScenarioError(f"{key} has {value.size} entries, the limit is {_core.MAXPTS}")
        return value.tolist() if value.ndim == 1 else value[()].item()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        if len(value) > _core.MAXPTS:  # before converting any entry
            raise ScenarioError(f"{key} has {len(value)} entries, the limit is {_core.MAXPTS}")
        return [_plain(v, f"{key}[{i}]") for i, v in enumerate(value)]
    return value


def _suggest(key: str, sch: dict[str, Key] | None = None) -> str:
    import difflib

    m = difflib.get_close_matches(key, list(sch or circuit_schema()), n=1)
    return f" (did you mean {m[0]!r}?)" if m else ""


def convert_value(k: Key, value: Any) -> Any:
    """One value of key ``k`` checked and converted to SI (a :class:`ScenarioError` naming
    the key, the value and the limit otherwise).

    Parameters
    ----------
    k : Key
        The key.
    value : object
        Number, quantity string, string or list, as in a scenario file.
    """
    if k.kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(f"{k.key} = {value!r}: expected a string")
        if k.key == "sim.solver" and value in REMOVED_SOLVERS:
            raise ScenarioError(f"{k.key} = {value!r} was removed: {REMOVED_SOLVERS[value]}")
        if k.choices and value not in k.choices:
            raise ScenarioError(f"{k.key} = {value!r}: must be one of {', '.join(k.choices)}")
        return value
    if k.kind == "strlist":
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ScenarioError(f"{k.key} = {value!r}: expected a list of names")
        return list(value)
    if k.kind == "list":
        if isinstance(value, str):
            value = [v for v in value.split(",") if v.strip()]
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{k.key} = {value!r}: expected a list")
        if len(value) > _core.MAXPTS:  # before converting any entry
            raise ScenarioError(f"{k.key} has {len(value)} entries, the limit is {_core.MAXPTS}")
        out = []
        for i, v in enumerate(value):
            try:
                x = to_si(v, k.unit, f"{k.key}[{i}]")
            except UnitError as exc:
                raise ScenarioError(str(exc)) from None
            if not math.isfinite(x):
                raise ScenarioError(f"{k.key}[{i}] = {v!r}: must be finite")
            out.append(x)
        return out
    try:
        x = to_si(value, k.unit, k.key)
    except UnitError as exc:
        raise ScenarioError(str(exc)) from None
    if math.isnan(x) or math.isinf(x):
        raise ScenarioError(f"{k.key} = {value!r}: must be a finite number")
    unit = f" {k.unit}" if k.unit else ""
    if k.lo is not None and x < k.lo:
        raise ScenarioError(f"{k.key} = {value!r} ({x:g}{unit}) is below the minimum {k.lo:g}{unit}")
    if k.hi is not None and x > k.hi:
        raise ScenarioError(f"{k.key} = {value!r} ({x:g}{unit}) is above the maximum {k.hi:g}{unit}")
    if k.kind == "int":
        if isinstance(value, int) and not isinstance(value, bool):
            return value  # exact, also beyond 2**53
        if x != int(x):
            raise ScenarioError(f"{k.key} = {value!r}: must be an integer")
        return int(x)
    return x


def _parse_override(item: str) -> tuple[str, Any]:
    if not isinstance(item, str):
        raise ScenarioError(f"override {item!r}: expected a 'KEY=VALUE' string")
    if "=" not in item:
        raise ScenarioError(f"override {item!r}: expected KEY=VALUE")
    k, v = item.split("=", 1)
    k, v = k.strip(), v.strip()
    try:  # plain numbers stay numbers; everything else goes through pint
        return k, float(v)
    except ValueError:
        pass
    if v.startswith("[") and v.endswith("]"):
        return k, [s.strip().strip("'\"") for s in v[1:-1].split(",") if s.strip()]
    return k, v.strip("'\"")


@dataclass
class Scenario:
    """A validated scenario: every schema key has an SI value.

    Attributes
    ----------
    values : dict
        Dotted key -> value in the key's SI unit (lists for ``times``/``values``).
    source : str
        Where it came from (bundled name or file path).
    raw : dict
        The user-given keys before defaults were filled in.
    """

    values: dict[str, Any]
    source: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> Scenario:
        """Build and validate a scenario from a nested or flat dict.

        Parameters
        ----------
        data : dict
            Nested tables (as read from TOML) or dotted keys.
        source : str
            Label used in messages.
        """
        flat = _flatten(data, source=source)
        circ = _circuit_of(flat.get("circuit", DEFAULT_CIRCUIT), source)
        sch = circuit_schema(circ)
        vals = {k: copy.deepcopy(v.default) for k, v in sch.items()}
        for key, value in flat.items():
            if key not in sch:
                raise ScenarioError(f"{source}: unknown key {key!r}{_suggest(key, sch)}"
                                    + (f" for circuit {circ.name}" if key.startswith("plant.")
                                       else ""))
            flat[key] = value = _plain(value, key)
            vals[key] = convert_value(sch[key], value)
        sc = cls(vals, source, dict(flat))
        sc._circuit = circ
        sc._finish()
        return sc

    def with_overrides(self, overrides: dict[str, Any] | list[str] | None) -> Scenario:
        """A copy with dotted-key overrides applied (``{"plant.load.mass": "130 kg"}`` or
        ``["plant.load.mass=130kg"]``; ``KEY[i]`` sets one entry of a list key,
        ``reference.values[0]=60mm``), validated like the file.

        Parameters
        ----------
        overrides : dict or list of str or None
            Key -> value (units accepted), or ``KEY=VALUE`` strings.
        """
        if overrides is None or (isinstance(overrides, (dict, list, tuple)) and not overrides):
            return self
        if isinstance(overrides, (list, tuple)):
            overrides = dict(_parse_override(o) for o in overrides)
        elif not isinstance(overrides, dict):
            hint = f" (for one override write [{overrides!r}])" if isinstance(overrides, str) \
                else ""
            raise ScenarioError(f"overrides = {overrides!r}: expected a dict {{key: value}} or a "
                                f"list of 'KEY=VALUE' strings{hint}")
        raw = dict(self.raw)
        for key, val in _flatten(overrides, source="overrides").items():
            m = _INDEXED.match(key)
            if m is None:
                raw[key] = val
                continue
            name, i = m["key"], int(m["i"])  # one entry of a list key: KEY[i]=VALUE
            k = circuit_schema().get(name)
            if k is None or k.kind != "list":
                raise ScenarioError(f"{key}: {name!r} is not a list-valued key{_suggest(name)}")
            lst = list(raw.get(name, self.values[name]))
            if i >= len(lst):
                raise ScenarioError(f"{key}: {name} has {len(lst)} entries (indices 0 to "
                                    f"{len(lst) - 1})")
            lst[i] = val
            raw[name] = lst
        return Scenario.from_dict(raw, self.source)

    def _finish(self) -> None:
        v = self.values
        # a reference left at its defaults holds the initial position
        if "reference.offset" not in self.raw and v["reference.kind"] == "const":
            v["reference.offset"] = v["plant.initial.position"]
        for name in BUILTIN_CONTROLLERS:
            if (f"controller.{name}.u_max" not in self.raw and f"controller.{name}.u_max" in v
                    and "plant.servo.max_speed" in v):
                v[f"controller.{name}.u_max"] = v["plant.servo.max_speed"]
        for name in [v["default_controller"], *v["compare"]]:
            if name not in BUILTIN_CONTROLLERS and ":" not in name:
                raise ScenarioError(
                    f"default_controller/compare: {name!r} is not a built-in "
                    f"({', '.join(BUILTIN_CONTROLLERS)}) nor a path/to/file.py:ClassName")
        for key in [k for k in v if k.endswith("initial.equilibrium")]:
            if v[key] not in (0.0, 1.0):  # a switch: 0.7 was taken as 1
                raise ScenarioError(f"{key} = {v[key]!r}: a switch, 0 (initial.p1/p2 as given) "
                                    "or 1 (pressures from the static force balance)")
        for key in getattr(self.circuit, "bare_volumes", ()):
            if v.get(f"plant.{key}") == 0.0:  # the node's whole capacity (docs/circuits.md)
                raise ScenarioError(
                    f"plant.{key} = 0: this volume is the whole capacity of its node (no "
                    f"cylinder chamber on it), so it must be > 0: set plant.{key} (in the "
                    "scenario, or in the circuit's [defaults])")
        ts, h = v["sim.sample_time"], v["sim.step"]
        if v["sim.solver"] == "rk4":
            n = ts / h
            if abs(n - round(n)) > 1e-6:
                raise ScenarioError(
                    f"sim.step = {h:g} s: sim.sample_time = {ts:g} s must be an integer multiple"
                    f" of it (ratio {n:.6g})")
        nd = v["sim.duration"] / ts
        if abs(nd - round(nd)) > 1e-6:
            raise ScenarioError(
                f"sim.duration = {v['sim.duration']:g} s must be an integer multiple of "
                f"sim.sample_time = {ts:g} s (ratio {nd:.6g}): the run ends on a sample")
        if v["sim.duration"] < ts:
            raise ScenarioError(
                f"sim.duration = {v['sim.duration']:g} s is shorter than sim.sample_time = {ts:g} s")
        if v.get("plant.cylinder.rod_diameter", 0.0) >= v.get("plant.cylinder.piston_diameter",
                                                               math.inf):
            raise ScenarioError(
                f"plant.cylinder.rod_diameter = {v['plant.cylinder.rod_diameter']:g} m must be "
                f"smaller than plant.cylinder.piston_diameter = "
                f"{v['plant.cylinder.piston_diameter']:g} m")
        p_abs_tank = v.get("plant.tank.pressure", 0.0) + v.get("plant.fluid.atmospheric_pressure",
                                                                math.inf)
        if not v.get("plant.fluid.vapour_pressure", 0.0) < p_abs_tank:
            raise ScenarioError(
                f"plant.fluid.vapour_pressure = {v['plant.fluid.vapour_pressure']:g} Pa (absolute) "
                f"must be below the absolute tank pressure, plant.tank.pressure + "
                f"plant.fluid.atmospheric_pressure = {p_abs_tank:g} Pa")
        if not 0.0 <= v.get("plant.initial.position", 0.0) <= v.get("plant.cylinder.stroke",
                                                                      math.inf):
            raise ScenarioError(
                f"plant.initial.position = {v['plant.initial.position']:g} m must lie within the "
                f"stroke [0, {v['plant.cylinder.stroke']:g}] m")
        _check_start(v)
        for sig in ("reference", "load", "command"):
            kind = v[f"{sig}.kind"]
            t, vv = v[f"{sig}.times"], v[f"{sig}.values"]
            for key, lst in ((f"{sig}.times", t), (f"{sig}.values", vv)):
                if len(lst) > _core.MAXPTS:
                    raise ScenarioError(f"{key} has {len(lst)} entries, the limit is "
                                        f"{_core.MAXPTS}")
            if kind in ("steps", "table"):
                if len(t) != len(vv) or not t:
                    raise ScenarioError(
                        f"{sig}.times has {len(t)} entries and {sig}.values {len(vv)}: a {kind} "
                        "signal needs the same number, at least one")
                if any(b <= a for a, b in zip(t, t[1:])):
                    raise ScenarioError(f"{sig}.times = {t}: must be strictly increasing")

    # ---- accessors ------------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    @property
    def name(self) -> str:
        """Scenario name (the bundled name or the file stem when not given)."""
        return self.values["name"] or Path(self.source).stem

    def __getstate__(self) -> dict:
        # the compiled circuit (ctypes memory) is rebuilt from its name after unpickling
        d = dict(self.__dict__)
        d.pop("_circuit", None)
        return d

    @property
    def circuit(self) -> Circuit:
        """The circuit this scenario simulates (key ``circuit``)."""
        circ = getattr(self, "_circuit", None)
        if circ is None:
            circ = self._circuit = _circuit_of(self.values["circuit"], self.source)
        return circ

    def plant_vector(self) -> list[float]:
        """Plant parameters in the circuit's table order."""
        return [self.values[f"plant.{k[0]}"] for k in self.circuit.params]

    def controller_vector(self, name: str) -> list[float]:
        """Parameters of built-in controller ``name`` in the core's table order.

        Parameters
        ----------
        name : str
            A built-in controller.
        """
        return [self.values[f"controller.{name}.{k[0]}"] for k in _core.ctrl_table(name)]

    def signal(self, prefix: str) -> _core.Signal:
        """The core signal struct for ``reference``, ``load`` or ``command``.

        Parameters
        ----------
        prefix : str
            ``reference``, ``load`` or ``command``.
        """
        v = self.values
        s = _core.Signal()
        s.kind = _core.SIG_KINDS[v[f"{prefix}.kind"]]
        s.offset = v[f"{prefix}.offset"]
        s.amplitude = v[f"{prefix}.amplitude"]
        s.frequency = v[f"{prefix}.frequency"]
        s.phase = v[f"{prefix}.phase"]
        s.t0 = v[f"{prefix}.start"]
        t, vv = v[f"{prefix}.times"], v[f"{prefix}.values"]
        s.n = len(t)
        for i, (a, b) in enumerate(zip(t, vv)):
            s.t[i] = a
            s.v[i] = b
        return s

    def to_toml(self) -> str:
        """The user-given keys as a flat TOML document (quoted dotted keys), written
        by tomli-w: :func:`load_scenario` reads it back to the same scenario."""
        import tomli_w

        return tomli_w.dumps(dict(self.raw))


def piston_areas(v: dict[str, Any]) -> tuple[float, float]:
    """Piston areas [m^2]: (cap side A_p, rod side A_r = A_p - rod).

    Parameters
    ----------
    v : dict
        Scenario values (SI): ``plant.cylinder.piston_diameter``, ``rod_diameter``.
    """
    ap = 0.25 * math.pi * v["plant.cylinder.piston_diameter"] ** 2
    return ap, ap - 0.25 * math.pi * v["plant.cylinder.rod_diameter"] ** 2


def relief_hold(v: dict[str, Any], full_open: bool = False) -> tuple[float, float]:
    """Largest static loads [N] the relief valve holds: (pushing, pulling).

    A load F opposing extension is held by the cap chamber, A_p p1 - A_r p_t = F,
    and p1 cannot stay above the relief setting p_set (fully open at
    p_set + p_tr); a pulling load by the rod chamber, A_r p2 - A_p p_t = -F.

    Parameters
    ----------
    v : dict
        Scenario values (SI).
    full_open : bool
        Use the fully open pressure p_set + p_tr instead of the setting.
    """
    ap, ar = piston_areas(v)
    pr = v["plant.relief.pressure"] + (v["plant.relief.transition_pressure"] if full_open else 0.0)
    pt = v["plant.tank.pressure"]
    return ap * pr - ar * pt, ar * pr - ap * pt


def load_at_start(v: dict[str, Any]) -> float:
    """The external load f_ext(0) [N] of a scenario's load signal.

    Parameters
    ----------
    v : dict
        Scenario values (SI): the ``load.*`` keys.
    """
    kind, off, t, vals = (v[f"load.{k}"] for k in ("kind", "offset", "times", "values"))
    if kind == "steps":
        return next((b for a, b in reversed(list(zip(t, vals))) if a <= 0.0), off)
    if kind == "table":
        return vals[0] if vals else off
    if kind == "sine":
        return off + v["load.amplitude"] * math.sin(v["load.phase"])
    return off


#: the keys the relief-valve start checks need (circuits with a tank, a relief
#: valve and the paper's initial keys)
_RELIEF_KEYS = ("plant.relief.pressure", "plant.relief.transition_pressure", "plant.tank.pressure",
                "plant.cylinder.piston_diameter", "plant.initial.equilibrium", "plant.initial.p1",
                "plant.initial.p2")


def _check_start(v: dict[str, Any]) -> None:
    """Refuse a starting state the plant cannot be in: an equilibrium load beyond
    what the fully open relief valve holds, or given pressures outside
    [vapour pressure, relief fully open]."""
    if not all(k in v for k in _RELIEF_KEYS):
        return
    p_vap = v["plant.fluid.vapour_pressure"] - v["plant.fluid.atmospheric_pressure"]
    p_full = v["plant.relief.pressure"] + v["plant.relief.transition_pressure"]
    full = (f"the relief valve's full opening, plant.relief.pressure + "
            f"plant.relief.transition_pressure = {p_full:g} Pa")
    if v["plant.initial.equilibrium"] > 0.5:
        f = load_at_start(v) + v["plant.cylinder.viscous_damping"] * v["plant.initial.velocity"]
        ap, ar = piston_areas(v)
        pt = v["plant.tank.pressure"]
        p1 = (f + ar * pt) / ap
        side, p = ("p1 (cap side)", p1) if p1 >= pt else ("p2 (rod side)", (ap * pt - f) / ar)
        x0, stroke = v["plant.initial.position"], v["plant.cylinder.stroke"]
        on_stop = x0 <= 0.0 if p1 >= pt else x0 >= stroke
        if p > p_full and not on_stop:  # on its end stop the stop carries the load
            push, pull = relief_hold(v)
            raise ScenarioError(
                f"plant.relief.pressure = {v['plant.relief.pressure']:g} Pa holds a static load of "
                f"at most {push:.4g} N pushing (opposing extension) and {pull:.4g} N pulling, but "
                f"the load at t = 0 is {f:g} N (load.*, plus plant.cylinder.viscous_damping x "
                f"plant.initial.velocity) and would start the run with {side} = {p:.4g} Pa, above "
                f"{full}: lower the load, raise plant.relief.pressure, or start the piston on "
                f"the end stop the load pushes it to (plant.initial.position = "
                f"{0.0 if p1 >= pt else stroke:g} m)")
        return
    for key in ("plant.initial.p1", "plant.initial.p2"):
        if v[key] < p_vap:
            raise ScenarioError(
                f"{key} = {v[key]:g} Pa (gauge) is below the vapour pressure, "
                f"plant.fluid.vapour_pressure - plant.fluid.atmospheric_pressure = {p_vap:g} Pa "
                "gauge: no chamber pressure can start there")
        if v[key] > p_full:
            raise ScenarioError(f"{key} = {v[key]:g} Pa (gauge) is above {full}: the valve "
                                "cannot hold it")


def start_warnings(sc: Scenario) -> list[str]:
    """Legal but physically pinned scenarios: a load that, during the run,
    exceeds what the relief valve holds drives the piston onto its end stop,
    so every controller gives the same (meaningless) result.

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    list of str
        One sentence per problem (empty when none).
    """
    v = sc.values
    if not all(k in v for k in _RELIEF_KEYS):
        return []
    kind, off, t, vals = (v[f"load.{k}"] for k in ("kind", "offset", "times", "values"))
    cand = [(0.0, load_at_start(v))]
    if kind in ("steps", "table"):
        cand += [(a, b) for a, b in zip(t, vals) if a <= v["sim.duration"]]
    elif kind == "sine" and v["load.frequency"] > 0 and v["load.amplitude"] != 0:
        cand += [(math.nan, off + abs(v["load.amplitude"])), (math.nan, off - abs(v["load.amplitude"]))]
    push, pull = relief_hold(v)
    out = []
    t_hi, f_hi = max(cand, key=lambda c: c[1])
    t_lo, f_lo = min(cand, key=lambda c: c[1])
    when = (lambda tt: "" if math.isnan(tt) else f" at t = {tt:g} s")  # noqa: E731
    if f_hi > push:
        out.append(f"the load reaches {f_hi:g} N{when(t_hi)}, more than the {push:.4g} N the relief "
                   f"valve holds at plant.relief.pressure = {v['plant.relief.pressure']:g} Pa: the "
                   "piston is driven onto (or held on) its end stop, and the run shows the relief "
                   "valve, not the controller")
    if -f_lo > pull:
        out.append(f"the load reaches {f_lo:g} N{when(t_lo)}, a pull beyond the {pull:.4g} N the "
                   f"relief valve holds at plant.relief.pressure = {v['plant.relief.pressure']:g} "
                   "Pa: the piston is drawn onto (or held on) its end stop, and the run shows the "
                   "relief valve, not the controller")
    return out


def _circuit_of(name: Any, source: str) -> Circuit:
    """The circuit a scenario names: bundled, a path, or a path relative to the
    scenario file."""
    if not isinstance(name, str):
        raise ScenarioError(f"{source}: circuit = {name!r}: expected a circuit name or file")
    try:
        rel = Path(source).parent / name
        if not Path(name).is_absolute() and source.endswith(".toml") and rel.is_file():
            return load_circuit(rel)
        return load_circuit(name)
    except CircuitError as exc:
        raise ScenarioError(f"{source}: circuit: {exc}") from None


def _bundled() -> dict[str, Any]:
    d = resources.files("ehalab") / "scenarios"
    return {p.name[:-5]: p for p in d.iterdir() if p.name.endswith(".toml")}


def bundled_text(name: str) -> str:
    """The TOML text of a bundled scenario, comments included (to copy and edit).

    Parameters
    ----------
    name : str
        A name of :func:`list_scenarios`.
    """
    bundled = _bundled()
    if name not in bundled:
        raise ScenarioError(f"scenario {name!r}: not a bundled name ({', '.join(sorted(bundled))})"
                            f"{_close(name, list(bundled))}")
    return bundled[name].read_text(encoding="utf-8")


def _close(name: str, names: list[str]) -> str:
    import difflib

    m = difflib.get_close_matches(name, names, n=1)
    return f" (did you mean {m[0]!r}?)" if m else ""


def list_scenarios() -> list[str]:
    """Names of the bundled scenarios, sorted."""
    return sorted(_bundled())


def scenario_descriptions() -> dict[str, str]:
    """Bundled scenario name -> its ``description``, read from the TOML alone
    (no unit conversion: listing the scenarios does not load pint)."""
    return {name: str(tomllib.loads(p.read_text(encoding="utf-8")).get("description", ""))
            for name, p in sorted(_bundled().items())}


def load_scenario(name_or_path: str | Path | Scenario | dict,
                  overrides: dict[str, Any] | list[str] | None = None) -> Scenario:
    """Load a bundled scenario by name, a TOML file by path, or a dict.

    Parameters
    ----------
    name_or_path : str, Path, Scenario or dict
        Bundled name (see :func:`list_scenarios`), path to a ``.toml`` file, an
        existing scenario, or a dict of (nested or dotted) keys.
    overrides : dict or list of str, optional
        Dotted-key overrides, as ``ehalab run --set``.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        Unknown name or key, or a value outside its limits.
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path.with_overrides(overrides)
    if isinstance(name_or_path, dict):
        return Scenario.from_dict(name_or_path).with_overrides(overrides)
    s = str(name_or_path)
    bundled = _bundled()
    if s in bundled:
        path, label = bundled[s], s
        text = path.read_text(encoding="utf-8")
    else:
        p = Path(s)
        if not p.is_file():
            raise ScenarioError(
                f"scenario {s!r}: neither a bundled name ({', '.join(sorted(bundled))}) "
                "nor an existing file")
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(
                f"scenario file {s!r} is {size / 1e6:.1f} MB; the limit is "
                f"{MAX_FILE_BYTES / 1e6:g} MB (a scenario holds a few hundred keys and at most "
                f"{_core.MAXPTS} points per signal)")
        try:
            # utf-8-sig: a byte-order mark some editors write is not TOML
            text, label = p.read_text(encoding="utf-8-sig"), str(p)
        except (UnicodeDecodeError, OSError) as exc:
            raise ScenarioError(f"scenario file {s!r}: cannot be read as UTF-8 text "
                                f"({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{label}: invalid TOML ({exc})") from None
    sc = Scenario.from_dict(data, label)
    if not sc.values["name"]:
        sc.values["name"] = Path(label).stem if label.endswith(".toml") else label
        sc.raw.setdefault("name", sc.values["name"])
    return sc.with_overrides(overrides)


def reference_markdown() -> str:
    """``docs/scenario-reference.md``, generated from :func:`schema` (a test
    keeps the file and the schema identical)."""
    out = ["# Scenario reference", "",
           "Every key a scenario file (TOML) or `--set KEY=VALUE` accepts. Values are plain",
           "numbers in the unit shown (SI) or strings of a number followed by a unit pint knows",
           '(`"24 cc/rev"`, `"1.5 GPa"`, `"1000 rpm"`, `"90 deg"`, `"2.7e-9 m^3/(s*Pa)"`): unit',
           "names joined by `*`, `/`, a space, parentheses and whole powers up to 12 (`m**3`,",
           "`m^3`); no other arithmetic is evaluated. Pressures are gauge unless",
           "the key says absolute. A bare number, also inside a string, is taken in the unit",
           "shown. Angles are explicit: the power of the angle in the value must be the one of",
           'the unit (`"24 cc/rev"`, `"1000 rpm"`, not `"24 cc"`, `"24 cc*rev"` or `"10 Hz"`;',
           '`"90 deg"`, not `"90 deg**2"`): pint alone would silently lose factors of 2 pi.',
           "numpy scalars and 1-d arrays are accepted as values; one key given twice, in any",
           "two spellings (`\"plant.load.mass\"` and `load.mass` under `[plant]`), is refused.",
           "Generated from `ehalab.model.scenario.schema()`: do not edit by",
           "hand, run `ehalab keys --markdown > docs/scenario-reference.md`.", "",
           "Cross-checks beyond the ranges: `plant.cylinder.rod_diameter` < piston diameter;",
           "`plant.initial.position` within the stroke; vapour pressure below tank pressure;",
           "`sim.sample_time` an integer multiple of `sim.step` for `rk4`; `sim.duration` an",
           "integer multiple of `sim.sample_time`; `steps`/`table` signals need as many `times` as `values`,",
           "strictly increasing (at most 64). The starting state must be one the plant can be in:",
           "with `plant.initial.equilibrium = 1` the load at t = 0 must not need a chamber",
           "pressure above the relief valve's full opening (`plant.relief.pressure` +",
           "`plant.relief.transition_pressure`; the message names the largest load the setting",
           "holds) unless the piston starts on the end stop the load pushes it to, and",
           "`plant.initial.p1`/`p2` must lie between the vapour pressure and that",
           "opening. A load that exceeds what the relief holds later in the run is legal but",
           "pins the piston on its end stop: `simulate` warns. Scenario files are at most 1 MB.", "",
           "One entry of a list key is set with an index: `--set reference.values[0]=60mm`",
           "(`ehalab sweep --vary` takes the same `KEY[i]`).", ""]
    section = None
    paper = schema()
    for k in paper.values():
        top = k.key.split(".")[0] if "." in k.key else ""
        if top == "controller" and k.key.count(".") >= 2:
            top = ".".join(k.key.split(".")[:2])
        if top != section:
            section = top
            out += ["", f"## `{section}`" if section else "## top level",
                    "", "| key | unit | default | range | meaning |", "|---|---|---|---|---|"]
        out.append(_reference_row(k))
    # the other bundled circuits: their keys beyond (or differing from) eha-paper's
    from .circuit import list_circuits

    for name in list_circuits():
        if name == DEFAULT_CIRCUIT:
            continue
        sch = schema(name)
        rows = [k for k in sch.values() if k.key not in paper or k != paper[k.key]]
        gone = [k for k in paper if k.startswith("plant.") and k not in sch]
        out += ["", f"## circuit `{name}` (`circuit = \"{name}\"`)", "",
                f"Keys that differ from or add to `eha-paper`'s; {len(gone)} `plant.*` keys of "
                f"`eha-paper` do not exist here ({', '.join(f'`{g}`' for g in gone) or 'none'}).",
                "", "| key | unit | default | range | meaning |", "|---|---|---|---|---|"]
        out += [_reference_row(k) for k in rows]
    return "\n".join(out).replace("\n\n\n", "\n\n") + "\n"


def _reference_row(k: Key) -> str:
    d = k.default
    if isinstance(d, float):
        d = f"{d:.6g}"
    elif isinstance(d, list):
        d = "[]"
    rng = ""
    if k.choices:
        rng = " \\| ".join(k.choices)
    elif k.lo is not None:
        rng = f"[{k.lo:.6g}, {k.hi:.6g}]"
    doc = k.doc.replace("|", "\\|")
    return f"| `{k.key}` | {k.unit or '-'} | {d} | {rng} | {doc} |"
