"""``ehalab energy RUN|SCENARIO``: the energy ledger of a run (docs/energy.md)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

__all__ = ["add_cli", "ledger_of_run_file"]

def ledger_of_run_file(path: str | Path):
    """The ledger a run file's sidecar carries (``ehalab run ... --energy -o run.csv``).

    Parameters
    ----------
    path : str or Path
        The run's ``.csv``.

    Raises
    ------
    ValueError
        If the run file has no ledger.
    """
    from ..sim.result import LEDGER_KEY
    from ..sim.runfile import sidecar_path
    from .energy import EnergyLedger

    side = sidecar_path(path)
    meta = json.loads(side.read_text()) if side.exists() else {}
    rows = meta.get(LEDGER_KEY)
    if not rows:
        raise ValueError(f"{path}: the run has no energy ledger (its sidecar {side.name} has no "
                         f"{LEDGER_KEY!r}): write it with `ehalab run ... --energy -o {Path(path).name}`"
                         ", or give the scenario: `ehalab energy SCENARIO -c CTRL`")
    entries = {(r["component"], r["mechanism"], r["kind"], r["state"], r["doc"]): r["J"]
               for r in rows}
    return EnergyLedger.from_entries(entries, meta.get("dc:title", str(path)))


def _cmd_energy(a: argparse.Namespace) -> int:
    from ..sim.result import check_output_path
    from ..sim.simulate import simulate

    if a.output and Path(a.output).suffix.lower() not in (".json", ".csv"):
        raise ValueError(f"-o {a.output}: the ledger is written as .json or .csv")
    if a.output:
        check_output_path(Path(a.output).with_suffix(".csv"))
    src = Path(a.run)
    if src.suffix.lower() == ".csv" and src.exists():
        if a.set or a.controller:
            raise ValueError(f"{a.run} is a run file: -c and --set apply to a scenario")
        led = ledger_of_run_file(src)
    else:
        led = simulate(a.run, a.controller, a.set, energy=True).energy()
    print(led)
    if a.output:
        led.save(a.output)
        print(f"wrote {a.output}")
    if a.sankey:
        led.sankey(a.sankey)
        print(f"wrote {a.sankey}")
    return 0


def add_cli(sub) -> None:
    """Register ``ehalab energy``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand table of :func:`ehalab.cli.build_parser`.
    """
    p = sub.add_parser("energy", help="the energy ledger of a run: where each joule goes, by "
                       "component and mechanism, with its balance (docs/energy.md)")
    p.add_argument("run", help="a bundled scenario or TOML path (run here), or a run file written "
                   "by `ehalab run ... --energy -o run.csv`")
    p.add_argument("--controller", "-c", default=None, help="controller (default: the scenario's)")
    p.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (units accepted)")
    p.add_argument("-o", "--output", metavar="FILE", help="write energy.json or energy.csv")
    p.add_argument("--sankey", metavar="FIG", help="draw the ledger as a Sankey diagram (.png, "
                   ".svg, .pdf)")
    p.set_defaults(func=_cmd_energy)
