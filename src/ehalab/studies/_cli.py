"""``ehalab sweep | montecarlo | tune``: thin wrappers over the Python API."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_cli"]


def _common(p: argparse.ArgumentParser, tune: bool = False) -> None:
    from ..model.scenario import BUILTIN_CONTROLLERS

    p.add_argument("--controller", "-c", default=None,
                   help=f"built-in controller ({', '.join(BUILTIN_CONTROLLERS)}); default: the "
                        "scenario's")
    p.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE",
                   help="override a base-scenario key, units accepted (sim.duration=2s)")
    p.add_argument("-o", "--output", required=False,
                   help="results directory (NAME.parquet): one Parquet part per finished "
                        "batch, read with pandas.read_parquet(NAME.parquet)")
    p.add_argument("--workers", "-j", type=int, default=None,
                   help="number of workers (default: all cores)")
    p.add_argument("--executor", choices=["processes", "dask", "serial"], default=None,
                   help="where batches run (default: processes, or dask with --scheduler)")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (tcp://host:8786); default: a LocalCluster")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in -o: run only what is missing")
    p.add_argument("--overwrite", action="store_true", help="replace an existing -o")
    p.add_argument("--metrics-from", type=float, default=None, metavar="T",
                   help="start of the metrics window [s] (default: whole run)")
    if not tune:
        p.add_argument("--batch-size", type=int, default=None,
                       help="runs per task (default: ~16 tasks per worker, at most 200)")
        p.add_argument("--series", default=None, metavar="COLS",
                       help="also store these output columns as time series "
                            "(comma-separated, e.g. t,x_ref,x,u) in -o/_series")
    p.add_argument("--report", default=None, metavar="DIR",
                   help="write PNG plots and report.html to DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _check_keys(a: argparse.Namespace, scenarios: list[str], specs: dict[str, list[str]]) -> None:
    """A --set / --vary / --param of another controller than the one run is an error."""
    from ..model.scenario import load_scenario
    from ..sim.controllers import check_controller_keys

    for name in scenarios:
        base = load_scenario(name)
        for option, lines in specs.items():
            check_controller_keys(lines, a.controller, base, option)


def _kw(a: argparse.Namespace) -> dict:
    kw = dict(overrides=a.set or None, output=a.output, workers=a.workers,
              executor=a.executor, scheduler=a.scheduler, resume=a.resume,
              overwrite=a.overwrite, t_start=a.metrics_from, progress=not a.no_progress,
              report=a.report)
    if hasattr(a, "batch_size"):
        kw["batch_size"] = a.batch_size
        kw["series"] = [c.strip() for c in a.series.split(",")] if a.series else None
    return kw


def _finish(res) -> int:
    print(res.summary())
    df = res.df
    if len(df) and res.n_failed:
        bad = df[df["status"] != "ok"]
        print(f"{len(bad)} failed or invalid run(s), first: run {int(bad['run'].iloc[0])}: "
              f"{bad['error'].iloc[0]}")
    if res.report:
        print(f"report: {res.report}")
    return 0


def _interruptible(cmd):
    """Ctrl-C / SIGTERM: one line saying what is stored and how to continue."""
    def run(a: argparse.Namespace) -> int:
        from ._exec import StudyInterrupted

        try:
            return cmd(a)
        except StudyInterrupted as exc:
            path = getattr(exc, "path", None)
            tmp = path is None or not a.output
            where = ("nothing kept (no -o)" if tmp else
                     f"{exc.stored} of {exc.total} runs stored in {path}; continue with the "
                     "same command and --resume")
            print(f"ehalab: interrupted ({exc}): {where}", file=sys.stderr)
            return 128 + exc.signum
    return run


@_interruptible
def _cmd_sweep(a: argparse.Namespace) -> int:
    from ._sweep import sweep

    _check_keys(a, [a.scenario], {"--set": a.set, "--vary": a.vary})
    return _finish(sweep(a.scenario, a.controller, a.vary, **_kw(a)))


@_interruptible
def _cmd_montecarlo(a: argparse.Namespace) -> int:
    from ._sweep import montecarlo

    _check_keys(a, [a.scenario], {"--set": a.set, "--dist": a.dist})
    return _finish(montecarlo(a.scenario, a.controller, a.runs, a.dist, seed=a.seed, **_kw(a)))


@_interruptible
def _cmd_tune(a: argparse.Namespace) -> int:
    from ._tune import tune

    if a.write_scenario and not a.write_scenario.endswith(".toml"):
        raise ValueError(f"--write-scenario {a.write_scenario!r}: expected a .toml file")
    if a.write_scenario:  # before any work: a missing folder must not cost a tuning
        from .._atomic import check_writable

        check_writable(a.write_scenario, "--write-scenario")
    _check_keys(a, a.scenario, {"--set": a.set, "--param": a.param, "--dist": a.dist})
    res = tune(a.scenario, a.controller, a.param, objective=a.objective,
               trials=a.trials, seed=a.seed, direction=a.direction,
               storage=a.storage, study_name=a.study_name, dists=a.dist,
               samples=a.samples, aggregate=a.aggregate, **_kw(a))
    rc = _finish(res)
    if a.write_scenario and res.best_params:
        from ..sim.runfile import atomic_write

        text = (f"# {res.spec['scenario_name']} with the best {res.spec['objective']} of "
                f"{len(res.df.drop_duplicates('trial'))} trials of ehalab tune\n"
                f"# ({res.objective_text()}); run it with\n"
                f"#   ehalab run {a.write_scenario}\n" + res.best_scenario().to_toml())
        atomic_write(a.write_scenario, lambda p: p.write_text(text))
        print(f"wrote {a.write_scenario}")
    return rc


def add_cli(sub) -> None:
    """Register the three study subcommands."""
    from ._batch import METRICS

    p = sub.add_parser("sweep", help="grid sweep over scenario keys",
                       description="Full-factorial sweep: one run per grid point.")
    p.add_argument("scenario", help="bundled scenario name or TOML path")
    p.add_argument("--vary", "-v", action="append", default=[], required=True,
                   metavar="KEY=lo:hi:n|a,b,c",
                   help="grid axis, units accepted: plant.load.mass=80kg:160kg:9 (linear), "
                        "...:9:log (geometric) or a list plant.load.mass=80kg,130kg")
    _common(p)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("montecarlo", help="Monte Carlo robustness study",
                       description="Runs with keys drawn from distributions, seeded and "
                                   "reproducible per run id.")
    p.add_argument("scenario", help="bundled scenario name or TOML path")
    p.add_argument("--runs", "-n", type=int, default=100, help="number of runs (default 100)")
    p.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    p.add_argument("--dist", "-d", action="append", default=[], metavar="KEY=DIST",
                   help="normal(mean,sd) | uniform(lo,hi) | loguniform(lo,hi), units and "
                        "percentages accepted, quoted for the shell: "
                        "-d 'plant.fluid.bulk_modulus=normal(1.5GPa,10%%)'")
    _common(p)
    p.set_defaults(func=_cmd_montecarlo)

    p = sub.add_parser("tune", help="auto-tune controller gains with Optuna",
                       description="Optuna (TPE) tuning with sqlite storage, resumable; "
                                   "robust over several scenarios and sampled cases.")
    p.add_argument("scenario", nargs="+",
                   help="scenario(s); several give an objective robust over them")
    p.add_argument("--param", "-p", action="append", default=[], required=True,
                   metavar="KEY=lo:hi[:log]",
                   help="tuned key and range, units accepted: "
                        "controller.pid.kp=0.1rpm/mm:10rpm/mm:log")
    p.add_argument("--objective", default="itae", choices=METRICS,
                   help="metric to optimise (default itae)")
    p.add_argument("--direction", default="minimize", choices=["minimize", "maximize"])
    p.add_argument("--trials", "-n", type=int, default=50, help="total trials (default 50)")
    p.add_argument("--seed", type=int, default=0, help="sampler and case-draw seed")
    p.add_argument("--storage", default=None,
                   help="optuna storage URL (default: sqlite:///<output>.db)")
    p.add_argument("--study-name", default=None, help="optuna study name (ehalab-tune)")
    p.add_argument("--dist", "-d", action="append", default=[], metavar="KEY=DIST",
                   help="sample cases from this distribution (robust objective)")
    p.add_argument("--samples", type=int, default=0,
                   help="sampled cases per scenario with --dist (default 16)")
    p.add_argument("--aggregate", default="mean", choices=["mean", "max", "median"],
                   help="combination of the case objectives (default mean)")
    p.add_argument("--write-scenario", metavar="FILE.toml", default=None,
                   help="write the first scenario with the best gains (in the units of the "
                        "ranges) to FILE.toml, ready for ehalab run")
    _common(p, tune=True)
    p.set_defaults(func=_cmd_tune)
