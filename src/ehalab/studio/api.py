"""What the studio's server does, without the web layer: the form description
built from the scenario schema, request validation, runs, the robustness
study and the exports. Every function takes and returns plain data (JSON-able
dicts, bytes), so the server stays a thin routing layer and the tests can
call these directly.

Every request goes through :func:`parse_request`, which checks the shape and
the limits, then through :meth:`ehalab.Scenario.with_overrides` (the schema's
validation, the same as ``ehalab run --set``).
"""

from __future__ import annotations

import base64
import io
import math
import numbers
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..model.scenario import (
    BUILTIN_CONTROLLERS,
    Key,
    Scenario,
    ScenarioError,
    list_scenarios,
    load_scenario,
    schema,
)
from . import display

__all__ = ["Limits", "Request", "StudioError", "Catalogue", "form_schema", "scenario_state",
           "parse_request", "run_one", "run_payload", "robustness", "robustness_payload",
           "scenario_toml", "run_file", "figure_file", "metric_units", "default_dists", "f64",
           "SERIES", "PANELS", "MENU_KEYS", "panels", "page_view"]

#: output columns sent to the page when the run has them (SI units, see :func:`f64`);
#: drawn in mm, bar, rpm
SERIES = ("t", "x_ref", "x", "u", "omega", "p1", "p2", "p_acc", "s", "r_hat", "f_hat",
          "saturated")

_RPM = 60.0 / (2.0 * math.pi)  # rad/s -> rpm

#: the plots, on the page and in the exported figure: title, y-axis labels
#: (``y2``: a right-hand axis, None if unused) and the columns drawn, each with
#: its scale from SI to the display unit and its axis; column ``e`` is x_ref - x
PANELS = [
    {"title": "Position", "y": "x [mm]", "y2": None,
     "cols": [("x_ref", 1e3, "reference", 0), ("x", 1e3, "x", 0)]},
    {"title": "Tracking error", "y": "e = x_ref - x [mm]", "y2": None,
     "cols": [("e", 1e3, "e", 0)]},
    {"title": "Pump speed", "y": "[rpm]", "y2": None,
     "cols": [("omega", _RPM, "omega", 0), ("u", _RPM, "command u", 0)]},
    {"title": "Pressures", "y": "[bar gauge]", "y2": None,
     "cols": [("p1", 1e-5, "p1", 0), ("p2", 1e-5, "p2", 0), ("p_acc", 1e-5, "p_acc", 0)]},
    {"title": "Sliding variable", "y": "s [m/s^2]", "y2": "saturated [0/1]",
     "cols": [("s", 1.0, "s", 0), ("saturated", 1.0, "saturated", 1)]},
    {"title": "Adaptive estimates", "y": "r_hat [rpm]", "y2": "f_hat [m/s^3]",
     "cols": [("r_hat", _RPM, "r_hat", 0), ("f_hat", 1.0, "f_hat", 1)]},
]

def panels(sc: Scenario) -> list[dict]:
    """:data:`PANELS` for ``sc``'s circuit: where the command is not a pump speed (the
    valve-cylinder's normalised spool command) the speed panel shows the command in its
    own unit. Columns a run lacks (``p_acc`` outside eha-accumulator) are skipped when
    drawn."""
    unit = sc.circuit.command[0]
    if unit == "rad/s":
        return PANELS
    cmd = {"title": "Command", "y": f"u [{unit or '-'}]", "y2": None,
           "cols": [("u", 1.0, "command u", 0)]}
    return [cmd if p["title"] == "Pump speed" else p for p in PANELS]


#: keys set by the page's menus (or fixed), not shown as fields
MENU_KEYS = ("name", "description", "preset", "circuit", "default_controller", "compare")

#: request fields the server accepts
_FIELDS = {"scenario", "controllers", "set", "seq", "client", "dists", "runs", "seed", "pin"}


class StudioError(ValueError):
    """A request the studio refuses: ``status`` is the HTTP status, ``key`` the
    scenario key at fault (or None)."""

    def __init__(self, message: str, status: int = 400, key: str | None = None):
        super().__init__(message)
        self.status = status
        self.key = key


@dataclass(frozen=True)
class Limits:
    """Bounds on what one request may ask for (a localhost server is still reachable
    from every page the browser opens).

    Attributes
    ----------
    max_body : int
        Bytes of one request body.
    max_duration : float
        Simulated seconds of one run.
    max_samples : int
        Control samples of one run.
    max_keys : int
        Overridden keys in one request.
    max_runs : int
        Monte Carlo draws of one robustness request.
    max_dists : int
        Distributions of one robustness request.
    max_concurrent : int
        Runs (or studies) in progress at once.
    max_steps : int
        Integration steps: ``sim.max_steps`` and, for rk4, ``duration / step``.
    max_seconds : float
        Wall-clock seconds of one request's work, after which it is stopped.
    header_timeout, body_timeout : float
        Seconds a client may take to send a request's headers, its body.
    max_connections : int
        Open connections at once (uvicorn answers 503 beyond).
    """

    max_body: int = 64 * 1024       #: bytes of one request body
    max_duration: float = 120.0     #: simulated seconds of one run
    max_samples: int = 60_001       #: control samples of one run
    max_keys: int = 400             #: overridden keys in one request
    max_runs: int = 200             #: Monte Carlo draws of one robustness request
    max_dists: int = 16             #: distributions of one robustness request
    max_concurrent: int = 2         #: runs (or studies) in progress at once
    max_steps: int = 2_000_000      #: integration steps of one run (about 7 s of rk4)
    max_seconds: float = 30.0       #: wall-clock seconds of one request's work
    header_timeout: float = 10.0    #: seconds to send a request's headers
    body_timeout: float = 10.0      #: seconds to send a request's body
    max_connections: int = 64       #: open connections at once


@dataclass
class Request:
    """A validated request: the scenario with its overrides applied and the controllers."""

    label: str
    scenario: Scenario
    controllers: list[str]
    overrides: dict[str, Any]
    seq: int = 0
    client: str = ""
    dists: list[str] = field(default_factory=list)
    runs: int = 50
    seed: int = 0
    pin: Request | None = None
    #: the server's cancellation check (deadline, client gone, shutdown); raises
    cancel: Any = None


class Catalogue:
    """The scenarios the page may pick: every bundled one plus, optionally, the file
    given on the command line (the page names scenarios by label, never by path)."""

    def __init__(self, extra: str | Path | None = None):
        self.paths: dict[str, str] = {n: n for n in list_scenarios()}
        self.first = "case3-sine" if "case3-sine" in self.paths else next(iter(self.paths))
        if extra is not None:
            sc = load_scenario(extra)  # a clear ScenarioError before the server starts
            label = str(extra) if str(extra) in self.paths else sc.name
            if label in self.paths and self.paths[label] != str(extra):
                label = f"{label} ({Path(str(extra)).name})"
            self.paths[label] = str(extra)
            self.first = label
        self._cache: dict[str, Scenario] = {}
        if extra is not None:
            self._cache[self.first] = sc

    def circuits(self) -> list[str]:
        """The circuits the page may pick: the bundled ones and those the scenarios name."""
        from ..model.circuit import list_circuits

        named = [sc["circuit"] for sc in self._cache.values()]
        return list(dict.fromkeys([*list_circuits(), *named]))

    def labels(self) -> list[str]:
        """Scenario labels in menu order (the command line's first)."""
        return [self.first] + [k for k in self.paths if k != self.first]

    def get(self, label: Any) -> Scenario:
        """The base scenario of ``label``."""
        if not isinstance(label, str) or label not in self.paths:
            raise StudioError(f"scenario {label!r}: not one of {', '.join(self.labels())}",
                              key="scenario")
        if label not in self._cache:
            self._cache[label] = load_scenario(self.paths[label])
        return self._cache[label]


# ---------------------------------------------------------------------------
# the form, from the schema
# ---------------------------------------------------------------------------
def _slider(k: Key, v: Any) -> dict | None:
    """Slider range for key ``k`` at value ``v`` (None: number field only).

    Linear over the schema range when it is narrow (at most 100 wide, at most
    two decades when it excludes 0, and at most 100 times the value, e.g.
    [0, 1], [0.01, 1]); otherwise logarithmic over one decade either side of
    the value, within the schema range. A value of 0 gets no slider when the
    key has a unit (a noise level, a time constant: there is no scale to
    guess) or a wide range; typing a value gives it one. Dimensionless
    0 ... 1 keys (flags, fractions) keep their linear slider.
    """
    if k.kind != "float" or k.lo is None or k.hi is None or not isinstance(v, (int, float)):
        return None
    lo, hi = float(k.lo), float(k.hi)
    narrow = hi - lo <= 100 and (lo <= 0 or hi / lo <= 100)
    if v == 0:
        return {"lo": lo, "hi": hi, "log": False} if narrow and not k.unit else None
    if narrow and hi - lo <= 100 * abs(v):
        return {"lo": lo, "hi": hi, "log": False}
    a, b = sorted((v / 10.0, v * 10.0))
    a, b = max(a, lo), min(b, hi)
    if not (a < b) or a * b <= 0:  # the window crosses 0: linear within it
        return {"lo": a, "hi": b, "log": False}
    return {"lo": a, "hi": b, "log": True}


def _group(key: str) -> str:
    parts = key.split(".")
    if parts[0] in ("plant", "controller") and len(parts) > 2:
        return ".".join(parts[:2])
    return parts[0] if len(parts) > 1 else "scenario"


def form_schema(sc: Scenario | None = None) -> dict[str, Any]:
    """Every scenario key the page can edit for ``sc``'s circuit (default: the paper's),
    in schema order, grouped by prefix.

    Returns
    -------
    dict
        ``keys``: list of ``{key, group, unit, default, lo, hi, kind, choices, doc}``;
        ``controllers``: the built-in controller names.
    """
    keys = []
    for k in (schema(sc.circuit) if sc is not None else schema()).values():
        if k.key in MENU_KEYS:
            continue
        d = k.default if not isinstance(k.default, float) or math.isfinite(k.default) else None
        g = _group(k.key)
        keys.append({"key": k.key, "group": g, "unit": k.unit, "default": d,
                     "lo": k.lo, "hi": k.hi, "kind": k.kind, "choices": list(k.choices),
                     "doc": k.doc, **display.key_meta(k, g)})
    return {"keys": keys, "controllers": list(BUILTIN_CONTROLLERS)}


def page_view(sc: Scenario, keys: list[dict]) -> dict[str, Any]:
    """What the page shows around the forms of ``sc``: the groups' titles, the circuit's
    drawing (SVG, or None and why), which groups each drawn component opens, and the
    metrics' human names in display units (the circuit's command unit for TV(u)).

    Parameters
    ----------
    sc : Scenario
        The scenario (its circuit).
    keys : list of dict
        :func:`form_schema`'s keys.

    Returns
    -------
    dict
        ``titles``, ``drawing``, ``drawing_note``, ``comp_groups``, ``metric_display``.
    """
    groups = list(dict.fromkeys(k["group"] for k in keys))
    svg, note = display.drawing(sc.circuit)
    return {"titles": display.group_titles(sc.circuit, groups), "drawing": svg,
            "drawing_note": note, "comp_groups": display.component_groups(sc.circuit, set(groups)),
            "metric_display": display.metric_display(sc.circuit.command[0])}


def scenario_state(sc: Scenario) -> dict[str, Any]:
    """A scenario's values (SI) and each float key's slider, for the page."""
    sch = schema(sc.circuit)
    vals = {k: v for k, v in sc.values.items() if k in sch}
    return {"values": vals, "sliders": {k: _slider(sch[k], v) for k, v in vals.items()
                                        if sch[k].kind == "float"},
            "description": sc["description"], "default_controller": sc["default_controller"],
            "compare": list(sc["compare"]), "circuit": sc["circuit"], "panels": panels(sc)}


# ---------------------------------------------------------------------------
# requests
# ---------------------------------------------------------------------------
def _value_ok(v: Any) -> bool:
    if isinstance(v, bool) or v is None:
        return False
    if isinstance(v, (int, float, str)):
        return True
    return isinstance(v, list) and all(_value_ok(x) and not isinstance(x, list) for x in v)


def _int_field(body: dict, name: str, default: int, lo: int, hi: int) -> int:
    v = body.get(name, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise StudioError(f"{name} = {v!r}: must be an integer in [{lo}, {hi}]", key=name)
    return v


def _key_in(msg: str, keys: list[str]) -> str | None:
    hits = [k for k in keys if k in msg]
    return max(hits, key=len) if hits else None


def _check_cost(sc: Scenario, limits: Limits) -> None:
    """Refuse a run whose integration steps alone exceed the studio's budget."""
    if sc["sim.max_steps"] > limits.max_steps:
        raise StudioError(f"sim.max_steps = {sc['sim.max_steps']:g} is above the studio's limit "
                          f"{limits.max_steps:,} (use ehalab run for such runs)",
                          key="sim.max_steps")
    if sc["sim.solver"] == "rk4":
        steps = sc["sim.duration"] / sc["sim.step"]
        if steps > limits.max_steps:
            raise StudioError(f"sim.step = {sc['sim.step']:g} s: rk4 over sim.duration = "
                              f"{sc['sim.duration']:g} s takes {steps:,.0f} steps, above the "
                              f"studio's limit {limits.max_steps:,} (a larger step, a shorter "
                              "run, an adaptive solver, or ehalab run)", key="sim.step")


def parse_request(body: Any, cat: Catalogue, limits: Limits, robust: bool = False,
                  _nested: bool = False) -> Request:
    """Validate a request body (the decoded JSON) and build its scenario.

    Parameters
    ----------
    body : Any
        ``{"scenario": label, "controllers": [a, b?], "set": {key: value}, "seq": int,
        "client": str}``; a robustness request adds ``dists``, ``runs``, ``seed``; an
        export request may add ``pin`` (another run request, drawn in the figure).
    cat : Catalogue
        The scenarios the page may name.
    limits : Limits
        The bounds checked.
    robust : bool
        Check ``dists``/``runs``/``seed`` too.

    Raises
    ------
    StudioError
        The message names the field or key, the value and the limit.
    """
    if not isinstance(body, dict):
        raise StudioError("the request must be a JSON object")
    unknown = sorted(set(body) - _FIELDS)
    if unknown:
        raise StudioError(f"unknown request field {unknown[0]!r} (fields: "
                          f"{', '.join(sorted(_FIELDS))})")
    base = cat.get(body.get("scenario", cat.first))
    ctrls = body.get("controllers", [base["default_controller"]])
    if (not isinstance(ctrls, list) or not 1 <= len(ctrls) <= 2
            or any(c not in BUILTIN_CONTROLLERS for c in ctrls) or len(set(ctrls)) != len(ctrls)):
        raise StudioError(f"controllers = {ctrls!r}: one or two different built-in controllers "
                          f"({', '.join(BUILTIN_CONTROLLERS)})", key="controllers")
    ov = body.get("set", {})
    if not isinstance(ov, dict):
        raise StudioError("set: must be an object of scenario key -> value", key="set")
    if len(ov) > limits.max_keys:
        raise StudioError(f"set: {len(ov)} keys, the limit is {limits.max_keys}", key="set")
    for k, v in ov.items():
        if k == "circuit":
            if v not in cat.circuits():
                raise StudioError(f"circuit = {v!r}: the studio offers {', '.join(cat.circuits())}"
                                  " (a circuit file: name it in the scenario given to "
                                  "ehalab studio)", key=k)
            continue
        if k in MENU_KEYS:
            raise StudioError(f"{k}: not editable from the studio (pick it in the menus)", key=k)
        if not _value_ok(v):
            raise StudioError(f"{k} = {v!r}: expected a number, a quantity string such as "
                              "\"30 mm\", or a list of them", key=k)
    try:
        sc = base.with_overrides(ov)
    except ScenarioError as exc:
        raise StudioError(str(exc), key=_key_in(str(exc), list(ov))) from None
    dur, ts = sc["sim.duration"], sc["sim.sample_time"]
    if dur > limits.max_duration:
        raise StudioError(f"sim.duration = {dur:g} s is above the studio's limit "
                          f"{limits.max_duration:g} s (use ehalab run for long runs)",
                          key="sim.duration")
    n = int(round(dur / ts)) + 1
    if n > limits.max_samples:
        raise StudioError(f"sim.duration / sim.sample_time = {n - 1} samples is above the studio's "
                          f"limit {limits.max_samples - 1}", key="sim.sample_time")
    _check_cost(sc, limits)
    req = Request(body.get("scenario", cat.first), sc, list(ctrls), dict(ov),
                  seq=_int_field(body, "seq", 0, 0, 2**53), client=str(body.get("client", ""))[:64])
    if robust or "dists" in body:  # a figure export may carry the band's study
        dists = body.get("dists", [])
        if (not isinstance(dists, list) or not 1 <= len(dists) <= limits.max_dists
                or not all(isinstance(d, str) and len(d) < 200 for d in dists)):
            raise StudioError(f"dists: 1 to {limits.max_dists} lines KEY=normal(mean,sd) | "
                              "uniform(lo,hi) | loguniform(lo,hi)", key="dists")
        req.dists = dists
        req.runs = _int_field(body, "runs", 50, 2, limits.max_runs)
        req.seed = _int_field(body, "seed", 0, 0, 2**31)
    if "pin" in body and body["pin"] is not None and not _nested:
        req.pin = parse_request(body["pin"], cat, limits, _nested=True)
    return req


# ---------------------------------------------------------------------------
# runs
# ---------------------------------------------------------------------------
def f64(a: np.ndarray) -> str:
    """A column for the page: float64 little-endian, base64 (exact, and 30x faster to
    write and read than JSON numbers)."""
    return base64.b64encode(np.ascontiguousarray(a, dtype="<f8").tobytes()).decode("ascii")


def _clean(m: dict[str, Any]) -> dict[str, float | None]:
    """Metrics for JSON: numbers (numpy ones too) as floats, anything else or non-finite
    as null (shown as a dash)."""
    out: dict[str, float | None] = {}
    for k, v in m.items():
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
        out[k] = float(v) if ok else None
    return out


def run_one(sc: Scenario, controller: str):
    """``ehalab.simulate`` of one controller; a failed run becomes a StudioError (422)
    naming the time and state."""
    from ..sim.result import SimulationError
    from ..sim.simulate import simulate

    try:
        return simulate(sc, controller)
    except SimulationError as exc:
        raise StudioError(f"{controller}: {exc}", status=422) from None
    except StudioError:  # the request's cancellation (deadline, client gone, shutdown)
        raise
    except (ScenarioError, ValueError) as exc:
        raise StudioError(f"{controller}: {exc}", key=_key_in(str(exc), list(sc.values))) from None


def metric_units() -> dict[str, str]:
    """Units of the metrics (those the C batch runner names; others left blank)."""
    try:
        from ..studies import METRIC_UNITS
    except ImportError:  # pragma: no cover - studies need pyarrow only for stores
        return {}
    return dict(METRIC_UNITS)


def run_payload(req: Request) -> dict[str, Any]:
    """Run every controller of ``req``: series, ``Result.metrics()`` and the scenario's
    values (so the page shows what the schema made of its inputs)."""
    from .._cancel import scope

    def one(c: str) -> dict[str, Any]:
        with scope(req.cancel):
            res = run_one(req.scenario, c)
        return {"controller": c, "series": {k: f64(res[k]) for k in SERIES if k in res.data},
                "metrics": _clean(res.metrics()), "stats": res.stats}

    if len(req.controllers) == 1:
        runs = [one(req.controllers[0])]
    else:  # the C loop releases the GIL: both controllers at once
        with ThreadPoolExecutor(len(req.controllers)) as ex:
            runs = list(ex.map(one, req.controllers))
    return {"seq": req.seq, "runs": runs, **scenario_state(req.scenario)}


#: the robustness view's starting distributions, around a scenario's values (docs/studio.md)
_DISTS = {
    "plant.load.mass": lambda v: f"normal({v:.6g}kg,10%)",
    "plant.fluid.bulk_modulus": lambda v: f"normal({v / 1e9:.6g}GPa,20%)",  # as the page shows it
    "plant.cylinder.viscous_damping": lambda v: f"uniform({0.5 * v:.6g},{1.5 * v:.6g})",
    "plant.pump.volumetric_efficiency": lambda v: f"uniform({max(0.01, v - 0.05):.6g},{v:.6g})",
}


def default_dists(sc: Scenario) -> list[str]:
    """A starting robustness study: the usual uncertain plant keys (those the scenario's
    circuit has, with a non-zero value), around their values."""
    return [f"{k}={f(sc.values[k])}" for k, f in _DISTS.items() if sc.values.get(k)]


def robustness(req: Request, executor: Any) -> dict[str, Any]:
    """The first controller's gains over ``req.runs`` Monte Carlo draws
    (:func:`ehalab.studies.montecarlo`, on ``executor``): the band of x(t)
    (``t`` and ``band``: min, 5 %, 50 %, 95 %, max over the runs at each sample,
    arrays) and the metrics' spread."""
    from .. import studies

    try:
        dists = [studies.parse_dist(d) for d in req.dists]
    except (ScenarioError, ValueError) as exc:
        raise StudioError(f"dists: {exc}", key="dists") from None
    with tempfile.TemporaryDirectory(prefix="ehalab-studio-") as tmp:
        out = Path(tmp) / "mc.parquet"
        try:
            res = studies.montecarlo(req.scenario, req.controllers[0], runs=req.runs, dists=dists,
                                     seed=req.seed, output=out, executor=executor,
                                     series=["t", "x"], progress=False)
        except StudioError:  # the request's cancellation
            raise
        except (ScenarioError, ValueError) as exc:
            raise StudioError(f"robustness: {exc}", key="dists") from None
        ser = studies.read_results(out, series=True)
    df = res.df
    ok = df[df["status"] == "ok"]
    n_s = int(round(req.scenario["sim.duration"] / req.scenario["sim.sample_time"])) + 1
    ser = ser[ser["run"].isin(ok["run"])]
    if not len(ok):
        first = df["error"].iloc[0] if len(df) else "no runs"
        raise StudioError(f"robustness: no run succeeded ({first})", status=422)
    xs = ser["x"].to_numpy().reshape(len(ok), n_s)
    q = np.percentile(xs, [0, 5, 50, 95, 100], axis=0)
    t = ser["t"].to_numpy()[:n_s]
    metrics = {}
    for m in studies.METRICS:
        col = ok[m].to_numpy(dtype=float)
        if np.all(np.isfinite(col)):
            metrics[m] = {"mean": float(col.mean()), "p95": float(np.percentile(col, 95)),
                          "max": float(col.max())}
    fails = df[df["status"] != "ok"]
    return {"seq": req.seq, "controller": req.controllers[0], "runs": len(df), "ok": len(ok),
            "failed": [f"run {int(r)}: {e}" for r, e in zip(fails["run"][:5], fails["error"][:5])],
            "t": t, "band": dict(zip(("min", "p5", "p50", "p95", "max"), q)),
            "metrics": metrics, "elapsed": res.elapsed}


def robustness_payload(req: Request, executor: Any) -> dict[str, Any]:
    """:func:`robustness` for the page (columns as :func:`f64`)."""
    out = robustness(req, executor)
    return {**out, "t": f64(out["t"]), "band": {k: f64(v) for k, v in out["band"].items()}}


# ---------------------------------------------------------------------------
# exports
# ---------------------------------------------------------------------------
def scenario_toml(req: Request) -> str:
    """The scenario as a TOML file that ``ehalab run FILE`` reproduces exactly: the
    keys the scenario file gave plus the page's changes (floats written in full
    precision, strings with their units, re-read through the same schema) and the
    chosen controller as ``default_controller``."""
    pick: dict[str, Any] = {"default_controller": req.controllers[0]}
    if len(req.controllers) > 1:
        pick["compare"] = list(req.controllers)
    head = (f"# exported by ehalab studio from {req.label!r}; "
            f"`ehalab run FILE` reruns it with {req.controllers[0]}\n")
    return head + req.scenario.with_overrides(pick).to_toml()


def run_file(req: Request, fmt: str) -> bytes:
    """The first controller's run as ``csv`` or ``parquet`` (``Result.save``)."""
    res = run_one(req.scenario, req.controllers[0])
    with tempfile.TemporaryDirectory(prefix="ehalab-studio-") as tmp:
        p = Path(tmp) / f"run.{fmt}"
        try:
            res.save(p)
        except ImportError as exc:
            raise StudioError(f"{fmt} export needs pyarrow: pip install \"ehalab[studio]\" "
                              f"({exc})", status=501) from None
        return p.read_bytes()


def energy_file(req: Request) -> bytes:
    """The first controller's energy ledger as a Sankey diagram (PNG; docs/energy.md)."""
    from ..sim.result import SimulationError
    from ..sim.simulate import simulate

    c = req.controllers[0]
    try:
        res = simulate(req.scenario, c, energy=True)
    except SimulationError as exc:
        raise StudioError(f"{c}: {exc}", status=422) from None
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    plt.close(res.energy().sankey(buf))
    return buf.getvalue()


def figure_file(req: Request, fmt: str, executor: Any = None) -> bytes:
    """The page's plots as a ``png`` or ``svg`` figure (matplotlib), with the pinned run
    (``req.pin``) and, when the request carries ``dists``, the robustness band (the same
    study again, on ``executor``: the same seed gives the same band)."""
    from .figure import studio_figure

    runs = [(c, run_one(req.scenario, c)) for c in req.controllers]
    pinned = None
    if req.pin is not None:
        pinned = (f"pinned {req.pin.controllers[0]}", run_one(req.pin.scenario,
                                                              req.pin.controllers[0]))
    band = robustness(req, executor) if req.dists else None
    buf = io.BytesIO()
    studio_figure(runs, pinned, buf, fmt, panels(req.scenario), title=f"{req.scenario.name}",
                  band=band)
    return buf.getvalue()
