"""Command line: ``ehalab run | plot | scenarios | keys | circuits | circuit check |
reproduce | fmu | sweep | montecarlo | tune | bench | linearize | example | studio``. Each
subcommand is a short function over the Python API."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys

from ._text import printable

__all__ = ["main"]


def _no_window(a: argparse.Namespace, option: str) -> None:
    from .sim.runplot import has_display

    if not has_display():  # before the run: say so now, not after it
        raise ValueError("no display to open a window on (DISPLAY is not set): write the "
                         f"plot to a file with {option} FIG.png (or .pdf, .svg)")


def _cmd_run(a: argparse.Namespace) -> int:
    from .model.scenario import load_scenario
    from .sim.result import check_output_path
    from .sim.simulate import simulate

    if a.output:  # before any work: an unwritable -o must not cost a run
        check_output_path(a.output)
    if a.plot == "":
        _no_window(a, "--plot")
    elif a.plot:  # nor an unwritable --plot FIG
        from .sim.runplot import check_figure_path

        check_figure_path(a.plot)
    from .sim.controllers import check_controller_keys

    sc = load_scenario(a.scenario, a.set)
    if a.replay:
        from .model.datafile import read_data, replay_scenario

        data = read_data(a.replay, a.map, sc.circuit)
        sc, a.map = replay_scenario(sc, data), None
        a.controller = a.controller or "openloop"
        for note in data.notes:
            print(f"{a.replay}: {note}")
    check_controller_keys(a.set, a.controller, sc)
    try:
        if a.plant_fmu:
            bad = [m for m in (a.map or []) if "=" not in m]
            if bad:
                raise ValueError(f"--map {bad[0]!r}: expected SIGNAL=FMUVAR (e.g. x=piston.x)")
            mapping = dict(m.split("=", 1) for m in (a.map or []))
            res = simulate(sc, a.controller, plant=a.plant_fmu, mapping=mapping or None)
        else:
            res = simulate(sc, a.controller, energy=a.energy)
    except KeyboardInterrupt as exc:  # Ctrl-C: keep what was computed, beside -o, marked
        partial = getattr(exc, "partial", None)
        if a.output and partial is not None and len(partial.t):
            from pathlib import Path

            p = Path(a.output)
            p = partial.save(p.with_name(f"{p.stem}.interrupted{p.suffix}"))
            print(f"ehalab: {exc}; the {len(partial.t)} rows computed are in {p}",
                  file=sys.stderr)
        raise
    if a.output:
        res.save(a.output)
        print(f"wrote {a.output} ({len(res.t)} rows)")
    else:
        print(f"({len(res.t)} samples computed and not kept: -o run.csv, .parquet or .mat writes "
              "them, --plot draws them)")
    print(printable(res.summary()))  # the scenario's name comes from its file
    if a.energy:
        print(res.energy())
    if a.plot is not None:
        _plot_out(res.data, None, a.plot or None, f"{sc.name} / {res.controller}")
    return 0


def _plot_out(data, signals, path, title: str, units=None) -> None:
    from .sim import runplot

    if path:
        runplot.save_figure(runplot.figure(data, signals, units, title), path)
        print(f"wrote {path}")
    else:
        runplot.show(data, signals, units, title)


def _signals(text: str | None) -> list[str] | None:
    return [s.strip() for s in text.split(",") if s.strip()] if text else None


def _cmd_plot(a: argparse.Namespace) -> int:
    from .sim.runfile import read_run
    from .sim.runplot import check_figure_path

    if a.output:
        check_figure_path(a.output)
    else:
        _no_window(a, "-o")
    data, units, title = read_run(a.run)
    try:
        _plot_out(data, _signals(a.signals), a.output, title or a.run, units)
    except ValueError as exc:  # name the run file the signals were looked for in
        raise ValueError(f"run file {a.run!r}: {exc}") from None
    return 0


def _cmd_scenarios(a: argparse.Namespace) -> int:
    from .model.scenario import bundled_text, list_scenarios, scenario_descriptions

    if a.action == "show":
        if not a.name:
            raise ValueError("ehalab scenarios show NAME: name a bundled scenario "
                             f"({', '.join(list_scenarios())})")
        print(bundled_text(a.name), end="")
        return 0
    if a.action is not None:
        raise ValueError(f"ehalab scenarios {a.action!r}: expected nothing (the list) or "
                         "show NAME")
    for name, description in scenario_descriptions().items():
        print(f"{name:28s} {description}")
    return 0


def _cmd_keys(a: argparse.Namespace) -> int:
    from .model.scenario import reference_markdown, schema

    if a.markdown:
        print(reference_markdown(), end="")
        return 0
    keys = [k for k in schema(a.circuit).values() if k.key.startswith(a.prefix)]
    if not keys:
        import difflib

        names = list(schema(a.circuit))
        groups = {".".join(k.split(".")[:n]) for k in names for n in (1, 2, 3)}
        near = difflib.get_close_matches(a.prefix, sorted(groups | set(names)), n=3)
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        raise ValueError(f"no scenario key starts with {a.prefix!r}{hint}; `ehalab keys` lists "
                         "them all")
    for k in keys:
        d = k.default if not isinstance(k.default, float) else f"{k.default:g}"
        print(f"{k.key:48s} {k.unit or '-':14s} {d!s:>12s}  {k.doc}")
    return 0


def _cmd_studio(a: argparse.Namespace) -> int:
    try:
        from .studio import serve
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    serve(a.scenario, host=a.host, port=a.port, open_browser=not a.no_browser)
    return 0


def _add_studio(sub) -> None:
    p = sub.add_parser("studio", help="tune a controller live in the browser (docs/studio.md)")
    p.add_argument("scenario", nargs="?", default=None,
                   help="bundled scenario name or TOML path shown first (default: case3-sine)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to listen on (anything but 127.0.0.1 opens it to the network)")
    p.add_argument("--no-browser", action="store_true", help="do not open the browser")
    p.set_defaults(func=_cmd_studio)


def _add_run(sub) -> None:
    from .model.scenario import BUILTIN_CONTROLLERS

    p = sub.add_parser("run", help="run one scenario and write its time series")
    p.add_argument("scenario", help="bundled scenario name or TOML path")
    p.add_argument("--controller", "-c", default=None,
                   help=f"built-in name ({', '.join(BUILTIN_CONTROLLERS)}) or "
                        "path/file.py:Class")
    p.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, units accepted (plant.load.mass=130kg)")
    p.add_argument("-o", "--output", help="output file (.csv, .parquet or .mat)")
    p.add_argument("--plant-fmu", help="drive this plant FMU instead of the built-in plant")
    p.add_argument("--replay", metavar="DATA",
                   help="drive the plant open loop with the command u (and force f_ext) recorded "
                        "in DATA (.csv / .parquet), from its first sample's state")
    p.add_argument("--energy", action="store_true",
                   help="keep and print the energy ledger (also into the run file's sidecar)")
    p.add_argument("--map", action="append", metavar="SIGNAL=FMUVAR",
                   help="FMU variable for an ehalab signal (with --plant-fmu); with --replay "
                        "COLUMN=SIGNAL[UNIT] for a foreign data file (pos_mm=x[mm])")
    p.add_argument("--plot", nargs="?", const="", default=None, metavar="FIG",
                   help="draw the run: in a window, or into FIG (.png, .pdf, .svg)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("plot", help="plot a run file: position vs reference, error, pump speed, "
                       "pressures (units on every axis)")
    p.add_argument("run", help="run file written by ehalab run -o (.csv or .parquet)")
    p.add_argument("--signals", metavar="LIST",
                   help="comma-separated columns, e.g. x,p1,u (e = tracking error)")
    p.add_argument("-o", "--output", metavar="FIG",
                   help="write FIG (.png, .pdf, .svg); without it: an interactive window")
    p.set_defaults(func=_cmd_plot)
    p = sub.add_parser("scenarios", help="list the bundled scenarios; `scenarios show NAME` "
                       "prints one to copy")
    p.add_argument("action", nargs="?", help="show")
    p.add_argument("name", nargs="?", help="bundled scenario to print")
    p.set_defaults(func=_cmd_scenarios)
    p = sub.add_parser("keys", help="list every scenario key with unit, default and meaning")
    p.add_argument("prefix", nargs="?", default="", help="only keys starting with this")
    p.add_argument("--circuit", default="eha-paper",
                   help="the keys of this circuit's scenarios (bundled name or file)")
    p.add_argument("--markdown", action="store_true",
                   help="print docs/scenario-reference.md (generated from the schema)")
    p.set_defaults(func=_cmd_keys)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (subcommands registered by their modules)."""
    from . import __version__

    ap = argparse.ArgumentParser(
        prog="ehalab",
        description="ehalab: virtual prototype and control-design lab for electro-hydrostatic "
        "actuators (EHAs). Every scenario key: ehalab keys; the paper: ehalab reproduce.")
    ap.add_argument("--version", action="version", version=f"ehalab {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    _add_run(sub)
    _add_studio(sub)
    ap.add_argument("--debug", action="store_true",
                    help="show the whole traceback of an error (also EHALAB_DEBUG=1)")
    for mod in ("model.circuit", "model.drawing", "paper.reproduce", "fmi.export", "studies",
                "bench.league", "analysis.linearize", "example", "analysis.fit_cli", "analysis.excite",
                "analysis.energy_cli"):
        try:
            m = __import__(f"ehalab.{mod}", fromlist=["add_cli"])
        except ImportError:
            continue
        if hasattr(m, "add_cli"):
            m.add_cli(sub)
    return ap


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanups run (atomic writers
    remove their temporary file, the C loop stops at its next chunk)."""


def _on_sigterm(signum, frame):
    raise _Terminated()


@contextlib.contextmanager
def _signals_and_warnings():
    """While a command runs: SIGTERM raises :class:`_Terminated`, warnings print
    as ``ehalab: warning: ...``; both restored afterwards (main() may be called
    in-process, as the tests do)."""
    import signal
    import threading
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        print(printable(f"ehalab: warning: {message}"), file=sys.stderr)

    main_thread = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    old_show, warnings.showwarning = warnings.showwarning, show
    try:
        yield
    finally:
        warnings.showwarning = old_show
        if main_thread:
            signal.signal(signal.SIGTERM, old_term)


def _broken_pipe() -> int:
    # `ehalab scenarios | head -1`: the reader left; say nothing, exit as a
    # process killed by SIGPIPE would, and keep Python from failing at exit
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - stdout without a descriptor
        pass
    return 141


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ehalab`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``); ``--debug`` may stand anywhere.
    """
    from ._optional import hint
    from .model.scenario import ScenarioError
    from .sim.result import SimulationError

    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv or bool(os.environ.get("EHALAB_DEBUG"))
    argv = [x for x in argv if x != "--debug"]
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:
        print("ehalab: interrupted", file=sys.stderr)
        return 130
    try:
        with _signals_and_warnings():
            return int(args.func(args) or 0)
    except (ScenarioError, SimulationError, ValueError, FileNotFoundError, ImportError) as exc:
        if debug:
            raise
        msg = str(exc)
        if isinstance(exc, ModuleNotFoundError) and hint(exc.name or ""):
            msg = hint(exc.name or "")
        print(printable(f"ehalab: error: {msg}"), file=sys.stderr)
        return 2
    except OSError as exc:  # full disk, permissions: the earlier output is intact
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        if debug:
            raise
        print(printable(f"ehalab: error: {exc.strerror or exc}"
                        f"{f': {exc.filename}' if exc.filename else ''} (nothing was "
                        "overwritten)"), file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(printable(f"ehalab: {exc or 'interrupted'}"), file=sys.stderr)
        return 130
    except _Terminated:
        print("ehalab: terminated (SIGTERM); no output was left half-written", file=sys.stderr)
        return 143
    except Exception as exc:  # anything else: one clear line, the traceback on request
        if debug:
            raise
        print(printable(f"ehalab: error: {type(exc).__name__}: {exc} (--debug shows the "
                        "traceback)"), file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
