"""``ehalab bench``: every controller on every EHA case, in two tables per case (the
prototype's sensors x, p1, p2, and ideal sensors), under a robustness set and a Monte
Carlo, scored on an engineer's criteria and ranked.

The runs go through the public studies API (:func:`ehalab.studies.sweep` and
:func:`ehalab.studies.montecarlo`): one small study per (case, controller, sensing,
variant) and one Monte Carlo per (case, controller) of the headline table, all sharing
one executor (local processes on all cores, Dask, or serial), each stored as a
resumable Parquet dataset under ``OUT/runs/``. A killed bench continues with
``--resume`` (only the missing runs are run).

What is compared (docs/bench.md):

* :data:`CONTROLLERS`: the paper's PID, ASMC and AFSMC and the modern baselines, their
  gains from one tuning procedure (:data:`TUNING`, :func:`tune_gains`).
* :data:`CASES`: the paper's cases and a step and a sine case on each other bundled
  circuit; a controller runs on a circuit where it applies, else it is an n/a row.
* Sensing (:mod:`ehalab.bench.sensing`): the headline table ``x,p1,p2`` (every entry
  reads the noisy, quantised position and the two line pressures and estimates the
  rest with its own observer), the second table ``ideal`` (each entry's ideal sensors
  of what it reads).
* The robustness set: :data:`VARIANTS` (plant and sample time, each where the case's
  circuit has its keys), the sensing variants (headline table only) and the Monte
  Carlo :func:`mc_dists` (headline table only: the ideal table is nominal + plant
  variants, to fit the time budget).
* The criteria, the score and the ranking: :mod:`ehalab.bench.score`; the rows:
  :mod:`ehalab.bench.table`.

Metrics (C-side, :data:`ehalab.studies.METRICS`): on the sine cases over the steady
window, the second half of the run, on the step cases over the whole run against the
raw step, with the steady error = ``|e|`` at the last sample. On the single-step cases
one more run per table, a load step of :data:`DIST_FORCE` during the hold, reads the
disturbance rejection (max ``|e|`` after the load step; not in the score).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

from . import sensing as sn
from .entries import (
    CASES,
    CIRCUIT_CASES,
    CONTROLLERS,
    KV,
    MC_CIRCUIT_DISTS,
    MC_DISTS,
    MM,
    PAPER_CASES,
    PUMP_FORCE,
    QUICK_CASES,
    SMC,
    T_STEADY,
    TUNED,
    TUNING,
    VARIANTS,
    Entry,
    Variant,
    entry,
)
from .runner import Job, run_jobs, stored_runs

__all__ = ["Entry", "Variant", "CONTROLLERS", "CASES", "PAPER_CASES", "CIRCUIT_CASES", "VARIANTS",
           "MC_DISTS", "MC_CIRCUIT_DISTS", "TUNING", "bench", "league", "tune_gains",
           "not_applicable", "case_variants", "mc_dists", "add_cli", "MM", "KV",
           "TUNED", "SMC", "PUMP_FORCE", "T_STEADY", "QUICK_CASES", "DIST_FORCE", "MC_RUNS",
           "disturbance"]

#: the disturbance-rejection reading: a load step of +500 N (half the paper's 1 kN load,
#: opposing extension) during the hold of a single-step case, at 60 % of the run
DIST_FORCE = 500.0
DIST_AT = 0.6
#: Monte Carlo draws per (case, controller) of the headline table (sized to the 10-minute
#: budget of the default set: docs/bench.md, "Run time")
MC_RUNS = 64
#: the quick set's one sensing variant
QUICK_SENSING = "noise-x3"


@cache
def _is_step(case: str) -> bool:
    from ..model.scenario import load_scenario

    return load_scenario(case)["reference.kind"] == "steps"


@cache
def _case_info(case: str) -> tuple[float, frozenset]:
    """Duration [s] and scenario keys of a case."""
    from ..model.scenario import load_scenario, schema

    sc = load_scenario(case)
    return sc["sim.duration"], frozenset(schema(sc.circuit))


def _case_overrides(case: str, entry: Entry, quick: bool) -> tuple[dict, float | None]:
    """Overrides of a case for a controller, and its metrics window start (the second
    half of a sine case's run)."""
    from .circuits import circuit_overrides

    ov = dict(entry.gains)
    step = _is_step(case)
    if step:  # each entry's own reference shaping (tuned), none where it has none
        ov[f"controller.{entry.builtin}.prefilter_tau"] = 0.0
        ov.update(entry.step_gains)
    ov.update(circuit_overrides(entry, case, ov))
    duration = _case_info(case)[0]
    if quick:
        duration = min(duration, 4.0)
        ov["sim.duration"] = duration
    return ov, (None if step else 0.5 * duration)


def case_variants(case: str, variants: Sequence[Variant] | None = None) -> list[Variant]:
    """The plant robustness variants that have their keys in the case's circuit (the
    sensing variants are :data:`ehalab.bench.sensing.SENSING_VARIANTS`)."""
    keys = _case_info(case)[1]
    return [v for v in (VARIANTS if variants is None else variants)
            if not v.sensing and v.key in keys and set(v.overrides) <= keys]


def mc_dists(case: str) -> list[str]:
    """The Monte Carlo of a case: :data:`MC_DISTS` on its circuit's keys and
    :data:`MC_CIRCUIT_DISTS` of its circuit."""
    from .circuits import nominal_model

    keys = _case_info(case)[1]
    return ([d for d in MC_DISTS if d.split("=")[0] in keys]
            + MC_CIRCUIT_DISTS.get(nominal_model(case).circuit, []))


def not_applicable(name: str, case: str) -> str | None:
    """Why bench controller ``name`` does not apply to ``case`` (one line), or None."""
    from .circuits import not_applicable as na

    return na(entry(name), case)


def disturbance(case: str, quick: bool = False) -> tuple[dict, float] | None:
    """The load-step run of a single-step case: its overrides and the step's time [s];
    None on a case whose reference moves more than once or whose load is not constant."""
    from ..model.scenario import load_scenario

    sc = load_scenario(case)
    duration = min(sc["sim.duration"], 4.0) if quick else sc["sim.duration"]
    if (sc["reference.kind"] != "steps" or sc["load.kind"] != "const"
            or len(sc["reference.times"]) != 1
            or sc["reference.times"][0] > 0.25 * duration):
        return None
    f0, t_d = float(sc["load.offset"]), DIST_AT * duration
    return ({"load.kind": "steps", "load.offset": f0, "load.times": [t_d],
             "load.values": [f0 + DIST_FORCE]}, t_d)


# ---------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------
def _sensing_jobs(case, e, sensing, base, t0, variants, mc_runs, quick, skipped):
    s_ov = sn.sensing_overrides(e, sensing, case)
    if s_ov is None:
        return None
    jobs = [Job("sweep", case, e, sensing, v.name, v.key, tuple(v.values), tuple(v.labels),
                 {**base, **s_ov, **v.overrides}, t0) for v in case_variants(case, variants)]
    if sensing == sn.HEADLINE:
        svs = [v for v in sn.variants_for(case) if not quick or v.name == QUICK_SENSING]
        for sv in svs:
            ov = sn.sensing_overrides(e, sensing, case, sv)
            if ov is None:
                skipped.setdefault((case, sensing, e.name), []).append(sv.label)
                continue
            jobs.append(Job("sweep", case, e, sensing, sv.name, "sensor.seed", (1,),
                             (sv.label,), {**base, **ov}, t0))
        if mc_runs:
            jobs.append(Job("mc", case, e, sensing, "montecarlo", "", (mc_runs,),
                            ("Monte Carlo",), {**base, **s_ov}, t0, tuple(mc_dists(case))))
    dist = disturbance(case, quick)
    if dist is not None:
        jobs.append(Job("sweep", case, e, sensing, "load-step", "sensor.seed", (1,),
                         ("load step",), {**base, **s_ov, **dist[0]}, dist[1]))
    return jobs


def _jobs(cases, controllers, variants, mc_runs, quick):
    """Every study of the bench, the n/a reasons ``{(case, sensing): {name: why}}`` and
    the sensing variants an entry cannot run ``{(case, sensing, name): [label]}``."""
    jobs, na, skipped = [], {}, {}
    for case in cases:
        for name in controllers:
            e = entry(name)
            why = not_applicable(name, case)
            base, t0 = (None, None) if why else _case_overrides(case, e, quick)
            for sensing in sn.SENSINGS:
                js = None if why else _sensing_jobs(case, e, sensing, base, t0, variants,
                                                    mc_runs, quick, skipped)
                if js is None:
                    na.setdefault((case, sensing), {})[name] = why or (
                        f"cannot run on {sensing}: it needs "
                        f"{', '.join(s for s in e.needs if s not in sensing.split(','))} "
                        "and has no observer for it in this build")
                    continue
                jobs += js
    return jobs, na, skipped


def _check_args(out: Path, cases, names) -> None:
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file: give a directory")
    for c in cases:
        if c not in CASES:
            raise ValueError(f"bench case {c!r}: not one of {', '.join(CASES)}")
    for n in names:
        entry(n)


def bench(out: str | Path = "bench-out", *, quick: bool = False,
          cases: Sequence[str] | None = None, controllers: Sequence[str] | None = None,
          mc_runs: int | None = None, workers: int | None = None, executor: Any = None,
          scheduler: str | None = None, resume: bool = False, seed: int = 0,
          progress: bool = True, margins: bool = True) -> dict:
    """Run the league and write its tables, plots and report.

    Parameters
    ----------
    out : str or Path
        Output folder: ``league.json``, ``league.md``, ``league.html``,
        ``figures/*.png``, ``runs/`` (the resumable studies).
    quick : bool
        A few seconds: three cases (:data:`QUICK_CASES`), runs of at most 4 s,
        the nominal and mass variants, the sensing variant noise x3, 4 Monte
        Carlo draws, margins at two operating points (for tests); default the full set.
    cases, controllers : sequence of str, optional
        Subsets of :data:`CASES` and :data:`CONTROLLERS` (names).
    mc_runs : int, optional
        Monte Carlo draws per (case, controller) of the headline table: default
        :data:`MC_RUNS` (4 when quick).
    workers, executor, scheduler
        As for :func:`ehalab.studies.sweep`: local processes on all cores by
        default, ``"dask"`` (with ``scheduler``), ``"serial"`` or an Executor.
    resume : bool
        Continue a bench in ``out`` (only missing runs are run); without it an
        existing ``out/runs`` is replaced.
    seed : int
        Monte Carlo seed.
    progress : bool
        Progress bar over all runs.
    margins : bool
        Add the frequency-domain section (:mod:`ehalab.analysis.margins`).

    Returns
    -------
    dict
        The league (as written to ``league.json``), with ``files`` and ``elapsed_s``.
    """
    from .. import studies

    t_begin = time.perf_counter()
    out = Path(out)
    cases = list(cases or (QUICK_CASES if quick else CASES))
    names = list(controllers or [e.name for e in CONTROLLERS])
    _check_args(out, cases, names)
    variants = [v for v in VARIANTS if v.name in ("nominal", "mass")] if quick else VARIANTS
    n_mc = (4 if quick else MC_RUNS) if mc_runs is None else int(mc_runs)
    jobs, na, skipped = _jobs(cases, names, variants, n_mc, quick)
    total = sum(j.runs for j in jobs)
    import pandas as pd

    frames: list = []
    new_runs = 0
    lock = threading.Lock()
    from ..studies import interrupts

    # SIGINT / SIGTERM set the studies' flag: every study thread stops at its next check
    # (0.2 s) keeping its finished batches, the jobs not started are cancelled
    with interrupts(), studies.open_executor(executor, workers, scheduler) as (ex, nw):
        bar = studies.Progress(total, 0, desc="bench", enabled=progress)
        try:
            for df, n_new, j in run_jobs(jobs, out, ex, resume, seed, max(2, 2 * nw)):
                with lock:
                    frames.append(df)
                    new_runs += n_new
                    bar.update(j.runs)
        except studies.StudyInterrupted as exc:
            exc.path, exc.total = out / "runs", total
            exc.stored = stored_runs(out)
            raise
        finally:
            bar.close()
    runs = pd.concat(frames, ignore_index=True)
    mtab = None
    if margins:
        from ..analysis import margins as mg

        mtab = mg.table([entry(n) for n in names], quick=quick,
                        sensing=lambda e: sn.sensing_overrides(e, sn.HEADLINE,
                                                               mg.OPERATING_SCENARIO))
    lg = league(runs, cases, names, quick=quick, variants=variants, na=na, skipped=skipped,
                mc_runs=n_mc, margins=mtab)
    lg["config"] = _config(quick, cases, names, variants, n_mc, seed, nw)
    lg["controllers"] = {e.name: {"builtin": e.builtin, "label": e.label, "paper": e.paper,
                                  "gains": e.gains} for e in CONTROLLERS if e.name in names}
    if mtab is not None:
        lg["margins"] = mtab
    lg["new_runs"] = new_runs
    lg["elapsed_s"] = time.perf_counter() - t_begin
    from . import report as bench_report

    lg["files"] = bench_report.write(out, lg, runs)
    return lg


def _config(quick, cases, names, variants, n_mc, seed, nw) -> dict:
    from .score import CRITERIA

    return {"quick": quick, "cases": cases, "controllers": names,
            "variants": [lab for v in variants if not v.sensing for lab in v.labels],
            "sensing_variants": [v.label for v in sn.SENSING_VARIANTS
                                 if not quick or v.name == QUICK_SENSING],
            "sensing": {sn.HEADLINE: _sensing_text(sn.HEADLINE),
                        sn.IDEAL: _sensing_text(sn.IDEAL)},
            "mc_runs": n_mc, "mc_dists": MC_DISTS, "mc_circuit_dists": MC_CIRCUIT_DISTS,
            "seed": seed, "t_steady": T_STEADY, "workers": nw, "tuning": TUNING,
            "disturbance": {"force_n": DIST_FORCE, "at_fraction": DIST_AT},
            "criteria": [{"key": c.key, "weight": c.weight, "floor": c.floor,
                          "group": c.group, "what": c.what} for c in CRITERIA]}


def _sensing_text(sensing: str) -> str:
    if sensing == sn.IDEAL:
        return ("each entry reads noise-free sensors of what it needs (the SMC family "
                "x, v, a; ARC and MPC x, v, p1, p2; the others x)")
    pn = ("the scenario's documented pressure noise" if sn.PRESSURE_NOISE is None
          else f"pressure noise {sn.PRESSURE_NOISE / 1e5:g} bar")
    return (f"every entry reads the position (noise {sn.POSITION_NOISE / 1e-6:g} um, "
            f"quantum {sn.POSITION_QUANTUM / 1e-6:g} um) and the two line pressures ({pn}), "
            "and estimates what else it needs with its own observer or filter")


# ---------------------------------------------------------------------------
# the league
# ---------------------------------------------------------------------------
def league(runs, cases: Sequence[str], names: Sequence[str], quick: bool = False,
           variants: Sequence[Variant] | None = None, na: dict | None = None,
           skipped: dict | None = None, mc_runs: int | None = None,
           margins: dict | None = None) -> dict:
    """The league's tables from the bench's runs: two per case (sensing ``x,p1,p2``,
    then ``ideal``), each ranked by :func:`ehalab.bench.score.rank_rows`.

    Parameters
    ----------
    runs : pandas.DataFrame
        The bench's runs.
    cases, names : sequence of str
        Cases and entries.
    quick : bool
        The quick set (metrics window of the shortened runs).
    variants : sequence of Variant, optional
        The plant variants run.
    na : dict, optional
        ``{(case, sensing): {name: reason}}`` of the entries that do not apply.
    skipped : dict, optional
        ``{(case, sensing, name): [sensing-variant label]}`` an entry cannot run.
    mc_runs : int, optional
        Monte Carlo draws of the headline tables.
    margins : dict, optional
        :func:`ehalab.analysis.margins.table`: each entry's least margin is added
        to its rows on the paper circuit's cases.

    Returns
    -------
    dict
        ``{"tables": [{"case", "sensing", "rows": [...]}, ...], "cases": {case: ...}}``
        (:mod:`ehalab.bench.table` lists each row's keys, SI).
    """
    from .circuits import nominal_model
    from .table import table_rows

    na, skipped = na or {}, skipped or {}
    entries = [entry(n) for n in names]
    least = {r["controller"]: r for r in (margins or {}).get("least", [])}
    out: dict = {"tables": [], "cases": {}}
    for case in cases:
        step = _is_step(case)
        nm = nominal_model(case)
        t0 = None if step else 0.5 * (min(_case_info(case)[0], 4.0) if quick
                                      else _case_info(case)[0])
        for sensing in sn.SENSINGS:
            rows = table_rows(runs, case, sensing, entries, step, na.get((case, sensing), {}))
            for r in rows:
                r["na_variants"] = skipped.get((case, sensing, r["controller"]), [])
                m = least.get(r["controller"])
                if m and nm.circuit == "eha-paper" and r.get("rank") is not None:
                    r.update({k: m.get(k) for k in ("least_gain_margin_db",
                              "least_phase_margin_deg", "max_sensitivity", "margin_point")})
            set_text = [lab for v in case_variants(case, variants) for lab in v.labels]
            if sensing == sn.HEADLINE:
                set_text += [v.label for v in sn.variants_for(case)
                             if not quick or v.name == QUICK_SENSING]
            out["tables"].append({
                "case": case, "sensing": sensing, "sensing_text": _sensing_text(sensing),
                "robustness_set": set_text + ([f"Monte Carlo ({mc_runs} draws, one group)"]
                                              if sensing == sn.HEADLINE and mc_runs else []),
                "monte_carlo": bool(sensing == sn.HEADLINE and mc_runs),
                "rows": rows})
        out["cases"][case] = {
            "step": step, "circuit": nm.circuit,
            "steady_error": "|e| at the last sample" if step else f"max |e| for t >= {t0:g} s",
            "disturbance": disturbance(case, quick) is not None,
            "nominal_model": {"actuator": nm.actuator, "k_v": nm.k_v, "g_n": nm.g_n,
                              "g_f": _f(nm.g_f), "sigma": nm.sigma, "u_max": nm.u_max,
                              "how": nm.how},
            "variants": [lab for v in case_variants(case, variants) for lab in v.labels],
            "mc_dists": mc_dists(case)}
    return out


def _f(x) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


# ---------------------------------------------------------------------------
# the one tuning procedure: ehalab.bench.tuning
# ---------------------------------------------------------------------------
from .tuning import tune_gains  # noqa: E402  (re-exported: the procedure lives in tuning)


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------
def _cmd_bench(a) -> int:
    from ..studies import StudyInterrupted

    try:
        return _bench_cli(a)
    except StudyInterrupted as exc:
        out = a.out or "bench-out"
        print(f"ehalab: interrupted ({exc}): {getattr(exc, 'stored', stored_runs(out))} runs "
              f"stored in {out}/runs; continue with the same command and --resume",
              file=sys.stderr)
        return 128 + exc.signum


def _bench_cli(a) -> int:
    if a.tune_gains:
        from ..studies import StudyInterrupted

        out = Path(a.out or "bench-out")
        try:
            g = tune_gains(a.controllers, workers=a.workers, executor=a.executor,
                           progress=not a.no_progress, out=out)
        except StudyInterrupted as exc:  # the entries finished are in the file already
            print(f"ehalab: interrupted ({exc}): the entries tuned before it are in "
                  f"{out / 'tuned.json'}; tune the others with --controllers",
                  file=sys.stderr)
            return 128 + exc.signum
        print(f"bench --tune-gains: {len(g)} entries tuned -> {out / 'tuned.json'}")
        return 0
    lg = bench(a.out or "bench-out", quick=a.quick, cases=a.cases, controllers=a.controllers,
               mc_runs=a.mc_runs, workers=a.workers, executor=a.executor,
               scheduler=a.scheduler, resume=a.resume, seed=a.seed,
               progress=not a.no_progress)
    print(f"bench: {len(lg['tables'])} tables, {sum(len(t['rows']) for t in lg['tables'])} "
          f"rows in "
          f"{lg['elapsed_s']:.1f} s -> {lg['files']['html']}")
    return 0


def add_cli(subparsers) -> None:
    """Register ``ehalab bench``."""
    p = subparsers.add_parser(
        "bench", help="league of controllers: every case, a robustness set, a Monte Carlo",
        description="Run every bench controller on every paper case and on a step and a sine "
                    "case of each other bundled circuit (where it applies: n/a rows say why "
                    "not) in two tables per case: the headline on the prototype's sensors "
                    "(x, p1, p2 with noise and quantisation, each entry's own observer) under "
                    "the robustness set (mass 60/160 kg, beta 1 GPa, Coulomb 100 N, a slower "
                    "servo, spool or drive, leakage x10, sample time 1/20 ms, sensing variants) "
                    "and a Monte Carlo over the circuit's plausible ranges, and the ideal-sensor "
                    "table (nominal and plant variants); score every row on tracking, effort, "
                    "pressure, energy and robustness, rank per class, mark the Pareto front; "
                    "write league.json, league.md, league.html with plots and the margins over "
                    "the operating range.")
    p.add_argument("--out", "-o", default=None, help="output folder (default bench-out)")
    p.add_argument("--quick", action="store_true", help="a few seconds (tests): 3 cases, "
                   "runs of at most 4 s, nominal and mass, sensor noise x3, 4 Monte "
                   "Carlo draws")
    p.add_argument("--cases", nargs="+", metavar="CASE", help=f"subset of {', '.join(CASES)}")
    p.add_argument("--controllers", nargs="+", metavar="NAME",
                   help=f"subset of {', '.join(e.name for e in CONTROLLERS)}")
    p.add_argument("--mc-runs", type=int, default=None, help="Monte Carlo draws per case and "
                   f"controller of the headline table (default {MC_RUNS}; 4 with --quick)")
    p.add_argument("--workers", type=int, default=None, help="workers (default: all cores)")
    p.add_argument("--executor", choices=["processes", "dask", "serial"], default=None)
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--resume", action="store_true", help="continue the bench in --out")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--tune-gains", action="store_true",
                   help="instead of the bench: tune every entry (or --controllers) by the one "
                        "procedure (same sampler, seed, trials, training cases and objective) "
                        "and write OUT/tuned.json with the gains' provenance")
    p.set_defaults(func=_cmd_bench)
