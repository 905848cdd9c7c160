"""The one tuning procedure of the bench: every entry of :data:`CONTROLLERS`, the
paper's three included, tuned the same way on training cases that are not the test
cases (docs/controllers.md, section 18).

* the same search: :func:`ehalab.studies.tune` with Optuna's TPE sampler, the same
  seed and number of trials (:data:`TUNING`);
* the same training set (:data:`TRAINING`): short runs on the paper circuit with
  other masses, amplitudes, frequencies, loads and frictions than every test case;
* the same objective: :func:`ehalab.bench.score.objective` (the league's nominal
  criteria) over the training runs (:func:`criteria` maps a run's metrics to them);
* the same sensing for all (:func:`sensing`), each entry with its own observer;
* each entry's search space in ``TUNING["params"]``, with its own step reference
  shaping (``prefilter_tau``, applied on the step cases only) and its observer
  bandwidth where it has one; an entry that knows the reference period
  (``Entry.knows_period``) gets each training case's period, as on the test cases.

The gains and their provenance go to ``tuned.json`` (:func:`write_tuned`), which the
package ships and :data:`ehalab.bench.entries.TUNED` reads.
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import score
from .entries import CONTROLLERS, TRAINING, TUNED, TUNED_FILE, TUNING, Entry, entry

__all__ = ["TRAINING", "TUNING", "start_point", "training_scenario", "training_window", "is_step",
           "criteria", "training_objective", "sensing", "tune_entry", "tune_gains",
           "write_tuned", "provenance", "training_markdown", "tuned_markdown"]

def _training(name: str) -> dict:
    for c in TRAINING:
        if c["name"] == name:
            return c
    raise ValueError(f"training case {name!r}: not one of "
                     f"{', '.join(c['name'] for c in TRAINING)}")


def is_step(case: dict) -> bool:
    """Whether a training case's reference is a step sequence (else a sine).

    Parameters
    ----------
    case : dict
        An item of :data:`TRAINING`.

    Returns
    -------
    bool
    """
    from ..model.scenario import load_scenario

    return load_scenario(case["base"], case["overrides"])["reference.kind"] == "steps"


def sensing(entry: Entry) -> tuple[str, dict]:
    """The sensing every entry is tuned under, and its overrides for ``entry``: the
    paper prototype's sensors (x, p1, p2 with their noise and quantum,
    :data:`ehalab.sim.controllers.PROTOTYPE_SENSORS`), each entry with its own observer
    switch (:func:`ehalab.sim.controllers.sensing_overrides`), as the league's
    headline tables.

    Parameters
    ----------
    entry : Entry
        A bench entry.

    Returns
    -------
    tuple of (str, dict)
        One line naming the sensing, and the overrides (SI; ``sensor.signals`` text).
    """
    from ..sim.controllers import PROTOTYPE_SENSORS, sensing_overrides

    return ("x,p1,p2: x with 5 um noise and a 1 um quantum, p1 and p2 with 0.1 bar noise and "
            "a 0.061 bar quantum, the entry's own observer",
            {**PROTOTYPE_SENSORS, **sensing_overrides(entry.builtin, "x,p1,p2")})


def _searched(name: str) -> list[str]:
    return [p.split("=")[0] for p in TUNING["params"][name]]


def training_scenario(case: dict, entry: Entry):
    """The scenario of a training case for an entry: the case's overrides of its
    bundled base, the sensing (:func:`sensing`), the entry's fixed settings, and the
    reference period for an entry that knows it.

    Parameters
    ----------
    case : dict
        An item of :data:`TRAINING`.
    entry : Entry
        A bench entry.

    Returns
    -------
    Scenario
        Named after the case; its step keys (``prefilter_tau``) 0 on a sine case.
    """
    from ..model.scenario import load_scenario

    sc = load_scenario(case["base"], {**case["overrides"], "name": case["name"]})
    pre = f"controller.{entry.builtin}."
    searched = {pre + k for k in _searched(entry.name)}
    ov = {k: v for k, v in entry.gains.items() if k not in searched}
    ov.update(sensing(entry)[1])
    if sc["reference.kind"] != "steps":
        ov.update({pre + k: 0.0 for k in TUNING["step_keys"]})
    if entry.knows_period:  # as the test cases: the sine's period, or the run's length
        ov[pre + "period"] = (1.0 / sc["reference.frequency"]
                              if sc["reference.kind"] == "sine" else sc["sim.duration"])
    return sc.with_overrides(ov)


def training_window(sc) -> float | None:
    """Start of a training run's metrics window [s]: the second half of a sine run,
    the whole run (None) for steps, as the league scores its cases.

    Parameters
    ----------
    sc : Scenario
        A training scenario.

    Returns
    -------
    float or None
    """
    return None if sc["reference.kind"] == "steps" else 0.5 * sc["sim.duration"]


def criteria(metrics: dict, step: bool) -> dict[str, float]:
    """A run's batch metrics as the league's nominal criteria (``ehalab.bench.score``).

    Parameters
    ----------
    metrics : dict
        :data:`ehalab.studies.METRICS` of one run (SI).
    step : bool
        A step case: the steady error is ``|e|`` at the last sample; else the
        largest ``|e|`` over the window.

    Returns
    -------
    dict
        ``rmse``, ``max_steady_error``, ``tv_u``, ``peak_pressure``, ``energy``
        (the pump's hydraulic energy, else what the supply delivers) and
        ``u_hf_rms`` where the core measures it.
    """
    import math

    def fin(k):
        v = metrics.get(k)
        return None if v is None or not math.isfinite(v) else float(v)

    e = fin("hydraulic_energy")
    out = {"rmse": fin("rmse"),
           "max_steady_error": abs(fin("final_error")) if step and fin("final_error") is not None
           else (None if step else fin("max_abs_error")),
           "tv_u": fin("total_variation_u"), "peak_pressure": fin("max_pressure"),
           "energy": e if e is not None else fin("energy_pump"), "u_hf_rms": fin("u_hf_rms")}
    return {k: v for k, v in out.items() if v is not None}


def training_objective(steps: Sequence[bool]) -> Callable[[list], float]:
    """The tuning objective over one trial's training runs: :func:`score.objective`
    of their :func:`criteria` (a failed run costs :data:`score.FAILED_RUN_PENALTY`).

    Parameters
    ----------
    steps : sequence of bool
        Per training scenario (in the order given to the tune), whether it is a step case.

    Returns
    -------
    callable
        ``f(runs) -> float`` as :func:`ehalab.studies.tune` takes it.
    """
    steps = list(steps)

    def bench_score_objective(runs: list) -> float:
        return score.objective(None if r is None else criteria(r, steps[r["scenario"]])
                               for r in runs)

    return bench_score_objective


def start_point(entry: Entry, sc=None) -> dict[str, float]:
    """An entry's untuned gains as a start point of its search: each searched key's
    value before tuning (the built-in's scenario default under the entry's fixed
    settings; ``prefilter_tau`` 0), clipped into its search range.

    Parameters
    ----------
    entry : Entry
        A bench entry.
    sc : Scenario, optional
        A training scenario of the entry (default the first training case's).

    Returns
    -------
    dict
        ``{controller.<builtin>.<key>: SI value}`` for every searched key.
    """
    from ..studies import parse_param

    sc = sc or training_scenario(TRAINING[0], entry)
    pre = f"controller.{entry.builtin}."
    out = {}
    for spec in TUNING["params"][entry.name]:
        key = spec.split("=")[0]
        p = parse_param(pre + spec, None)
        v = 0.0 if key in TUNING["step_keys"] else float(sc[pre + key])
        out[pre + key] = min(max(v, p.lo), p.hi)
    return out


def _plan(proc: dict, n: int | None) -> list[dict]:
    """The searches of a procedure, their trials scaled to a total ``n`` (tests) or as
    given."""
    searches = [dict(x) for x in proc["searches"]]
    if not searches:
        raise ValueError("tuning procedure: give at least one search")
    total = sum(int(x["trials"]) for x in searches)
    if n is not None and n != total:
        k = len(searches)
        if n < k:
            raise ValueError(f"tuning: {n} trials for {k} searches: give at least {k}")
        for i, x in enumerate(searches):
            x["trials"] = n // k + (1 if i < n % k else 0)
    return searches


def tune_entry(name: str, trials: int | None = None, training: Sequence[str] | None = None,
               workers: int | None = None, executor: Any = None, progress: bool = True,
               procedure: dict | None = None) -> dict:
    """Tune one entry by the procedure of :data:`TUNING`.

    The procedure is a set of independent searches (``TUNING["searches"]``: each a
    sampler of :data:`ehalab.studies.SAMPLERS`, a trial count and a start, ``"untuned"``
    to evaluate the entry's :func:`start_point` first), every one with the seed
    ``TUNING["seed"]``; the best point of all is kept.

    Parameters
    ----------
    name : str
        Entry of :data:`CONTROLLERS`.
    trials : int, optional
        The total over the searches, split evenly (tests give few); default their own.
    training : sequence of str, optional
        Names of :data:`TRAINING` cases (default all).
    workers, executor, progress
        As :func:`ehalab.studies.tune`.
    procedure : dict, optional
        Replaces items of :data:`TUNING` (``searches``, ``seed``): for studies of the
        procedure itself, never for the league.

    Returns
    -------
    dict
        ``gains`` and ``step_gains`` (``{key: SI value}``), ``objective``,
        ``trials`` (the total), ``seed``, ``sampler``, ``runs`` (each search's
        sampler, start, trials and best objective), ``start_point``,
        ``training_cases`` (names, bases and overrides), ``sensing``, ``date``,
        ``ehalab_version``, ``elapsed_s``.
    """
    from .. import __version__, studies

    e = entry(name)
    if name not in TUNING["params"]:
        raise ValueError(f"bench controller {name!r}: no search space in TUNING['params']")
    proc = {**TUNING, **(procedure or {})}
    cases = [_training(n) for n in (training or TUNING["training"])]
    scen = [training_scenario(c, e) for c in cases]
    steps = [s["reference.kind"] == "steps" for s in scen]
    pre = f"controller.{e.builtin}."
    params = [pre + p for p in TUNING["params"][name]]
    step_keys = {pre + k for k in TUNING["step_keys"]} & {p.split("=")[0] for p in params}
    plan = _plan(proc, int(trials or proc["trials"]))
    untuned = start_point(e, scen[0])
    t0 = time.perf_counter()
    runs, best = [], None
    for x in plan:
        r = studies.tune(scen, e.builtin, params, objective=training_objective(steps),
                         trials=int(x["trials"]), seed=int(proc["seed"]), sampler=x["sampler"],
                         start=[untuned] if x["start"] == "untuned" else [],
                         t_start=[training_window(s) for s in scen],
                         applies={k: [j for j, st in enumerate(steps) if st] for k in step_keys},
                         workers=workers, executor=executor, progress=progress)
        v = float(r.best_value) if r.best_params else float("inf")
        runs.append({**x, "objective": v})
        if best is None or v < best[0]:
            best = (v, r.best_params)
    got = {k[len(pre):]: float(v) for k, v in best[1].items()}
    steps_only = {k[len(pre):] for k in step_keys}
    return {
        "gains": {k: v for k, v in got.items() if k not in steps_only},
        "step_gains": {k: v for k, v in got.items() if k in steps_only},
        "objective": best[0], "objective_function": proc["objective"],
        "trials": sum(int(x["trials"]) for x in plan), "seed": int(proc["seed"]),
        "sampler": proc["sampler"], "runs": runs,
        "start_point": {k[len(pre):]: v for k, v in untuned.items()},
        "search": list(TUNING["params"][name]),
        "training_cases": [{"name": c["name"], "base": c["base"],
                            "overrides": c["overrides"]} for c in cases],
        "sensing": sensing(e)[0],
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "ehalab_version": __version__, "elapsed_s": time.perf_counter() - t0}


def write_tuned(entries: dict[str, dict], out: str | Path) -> Path:
    """Write ``OUT/tuned.json`` atomically: ``{"format": 1, "entries": {...}}``.

    Parameters
    ----------
    entries : dict
        ``{entry name: tune_entry(...) record}``.
    out : str or Path
        Output folder (created).

    Returns
    -------
    Path
        The file written.
    """
    from .._atomic import write_text

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file: give a directory")
    out.mkdir(parents=True, exist_ok=True)
    doc = {"format": 1, "about": "ehalab bench --tune-gains: per entry its tuned gains "
           "(SI, controller.<builtin>.<key>) and their provenance (docs/controllers.md, "
           "section 18)", "entries": dict(sorted(entries.items()))}
    return write_text(out / TUNED_FILE, json.dumps(doc, indent=1) + "\n")


def tune_gains(names: Sequence[str] | None = None, trials: int | None = None,
               workers: int | None = None, executor: Any = None, progress: bool = True,
               out: str | Path | None = None, training: Sequence[str] | None = None
               ) -> dict[str, dict]:
    """Tune entries one after the other by the one procedure (:func:`tune_entry`).

    With ``out``, ``OUT/tuned.json`` is rewritten (atomically) after every entry,
    starting from the entries it already holds: an interrupted tuning keeps the
    entries it finished.

    Parameters
    ----------
    names : sequence of str, optional
        Entries (default every entry of :data:`CONTROLLERS`).
    trials : int, optional
        Default ``TUNING["trials"]``.
    workers, executor, progress
        As :func:`ehalab.studies.tune`.
    out : str or Path, optional
        Folder of the ``tuned.json`` to write.
    training : sequence of str, optional
        Training case names (default all).

    Returns
    -------
    dict
        ``{name: record}`` of the entries tuned now.
    """
    names = list(names or [e.name for e in CONTROLLERS])
    for n in names:
        entry(n)
    kept: dict[str, dict] = {}
    if out is not None and (Path(out) / TUNED_FILE).is_file():
        kept = json.loads((Path(out) / TUNED_FILE).read_text()).get("entries", {})
    done: dict[str, dict] = {}
    for n in names:
        done[n] = tune_entry(n, trials, training, workers, executor, progress)
        print(f"tuned {n}: objective {done[n]['objective']:.4g} in {done[n]['elapsed_s']:.0f} s "
              f"({done[n]['gains']}, steps {done[n]['step_gains']})", file=sys.stderr,
              flush=True)
        if out is not None:
            write_tuned({**kept, **done}, out)
    return done


def provenance(name: str) -> dict:
    """What a league row says about an entry's tuning.

    Parameters
    ----------
    name : str
        Entry of :data:`CONTROLLERS`.

    Returns
    -------
    dict
        ``{"tuning_trials": N, "training_cases": [names]}`` from the package's
        ``tuned.json`` (0 and [] for an entry it does not hold).
    """
    entry(name)
    t = TUNED.get(name, {})
    return {"tuning_trials": int(t.get("trials", 0)),
            "training_cases": [c["name"] for c in t.get("training_cases", [])]}


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def training_markdown() -> str:
    """The training set as a Markdown table (docs/controllers.md, section 18).

    Returns
    -------
    str
        One row per :data:`TRAINING` case: name, base scenario, overrides, why.
    """
    rows = ["| training case | base scenario | overrides | what it trains |", "|---|---|---|---|"]
    for c in TRAINING:
        ov = ", ".join(f"`{k}` = {v if not isinstance(v, list) else ' / '.join(v)}"
                       for k, v in c["overrides"].items())
        rows.append(f"| `{c['name']}` | `{c['base']}` | {ov} | {c['why']} |")
    return "\n".join(rows) + "\n"


def tuned_markdown() -> str:
    """The package's tuned gains as a Markdown table (docs/controllers.md, section 18).

    Returns
    -------
    str
        One row per entry of :data:`CONTROLLERS`: its class, the tuned gains and step
        prefilter (3 digits, SI), the objective reached, each search's best objective
        and the trial count.
    """
    rows = ["| entry | class | tuned gains (SI, 3 digits) | step prefilter τ [s] | "
            "objective | best of each search | trials |", "|---|---|---|---|---|---|---|"]
    for e in CONTROLLERS:
        t = TUNED.get(e.name)
        if t is None:
            rows.append(f"| `{e.name}` | {e.cls} | not tuned | - | - | - | 0 |")
            continue
        g = ", ".join(f"{k} {_fmt(v)}" for k, v in t["gains"].items())
        tau = _fmt(t["step_gains"].get("prefilter_tau", 0.0))
        each = " / ".join(f"{r['sampler']} {r['objective']:.3f}" for r in t.get("runs", []))
        rows.append(f"| `{e.name}` | {e.cls} | {g} | {tau} | {t['objective']:.3f} | "
                    f"{each or '-'} | {t['trials']} |")
    return "\n".join(rows) + "\n"
