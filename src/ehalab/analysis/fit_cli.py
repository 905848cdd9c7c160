"""``ehalab fit``: the command over :func:`ehalab.analysis.fit.fit` and its outputs."""

from __future__ import annotations

import sys

from .._atomic import write_text
from .fit_params import parse_weights
from .fit_report import write_outputs

__all__ = ["add_cli"]


def _cmd_fit(a) -> int:
    from .fit import fit

    if a.write_scenario:
        from .._atomic import check_writable

        check_writable(a.write_scenario, "--write-scenario")
    last = [0.0]

    def progress(n: int, cost: float) -> None:
        import time

        if time.monotonic() - last[0] > 1.0 or n == 1:
            last[0] = time.monotonic()
            print(f"\r  {n} simulations, best cost {cost:.6g}", end="", file=sys.stderr,
                  flush=True)

    res = fit(a.scenario, a.data, a.param, signals=a.signals.split(",") if a.signals else None,
              weights=parse_weights(a.weights), validate=a.validate, maps=a.map, overrides=a.set,
              starts=a.starts if a.global_ else 1, progress=progress, profile=a.profile)
    print(file=sys.stderr)
    print(res.summary())
    if a.output:
        write_outputs(res, a.output, a.write_scenario)
        print(f"wrote {a.output}/fit.json, {a.output}/report.html")
    elif a.write_scenario:
        write_text(a.write_scenario, res.scenario().to_toml())
    if a.write_scenario:
        print(f"wrote {a.write_scenario}")
    return 130 if res.interrupted else 0


def add_cli(sub) -> None:
    """Register ``ehalab fit``.

    Parameters
    ----------
    sub : argparse subparsers
        Where to add the command.
    """
    p = sub.add_parser("fit", help="calibrate plant parameters to measured data, with "
                       "intervals (docs/identification.md)")
    p.add_argument("scenario", help="bundled scenario name or TOML path (the start values)")
    p.add_argument("--data", action="append", required=True, metavar="FILE",
                   help="an experiment (.csv / .parquet with t, u and measured x, p1, p2); repeat")
    p.add_argument("--param", "-p", action="append", required=True,
                   metavar="KEY=LOW:HIGH[:log][:each]",
                   help="a fitted plant key with bounds (units accepted); :each = one value per "
                        "experiment")
    p.add_argument("--signals", metavar="LIST", help="compared signals (default x,p1,p2)")
    p.add_argument("--weights", metavar="SIG=SD,...",
                   help="sensor noise per signal, e.g. x=5um,p1=0.05bar (default: estimated)")
    p.add_argument("--validate", action="append", metavar="FILE", help="held-out experiment")
    p.add_argument("--map", action="append", metavar="COLUMN=SIGNAL[UNIT]",
                   help="a foreign file's column, e.g. pos_mm=x[mm], pA=p1[bar], cmd=u[rpm]")
    p.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key")
    p.add_argument("--global", dest="global_", action="store_true",
                   help="add a global stage: least_squares from --starts Sobol points too")
    p.add_argument("--starts", type=int, default=8, help="starting points with --global")
    p.add_argument("--profile", action="store_true",
                   help="profile-likelihood intervals (several re-fits per parameter) instead "
                        "of the Gauss-Newton ones")
    p.add_argument("-o", "--output", metavar="OUT", help="folder for fit.json, report.html, plots")
    p.add_argument("--write-scenario", metavar="FILE", help="write the fitted scenario (TOML)")
    p.set_defaults(func=_cmd_fit)
