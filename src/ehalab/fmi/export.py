"""FMI 2.0 / 3.0 Co-Simulation: export ehalab's plant and controllers as FMUs,
and drive a third-party plant FMU with ehalab's controllers.

Export (:func:`export_plant`, :func:`export_controller`, ``ehalab fmu export``)
assembles a ``.fmu`` archive with :mod:`zipfile` from the FMU binaries built by
``fmu/CMakeLists.txt`` (installed under ``ehalab/fmu_bin``), a
``modelDescription.xml`` generated here from the core's parameter tables,
``resources/start_values.txt`` (the start values of this export, which the
binary reads at instantiation, so the XML and the binary agree) and
``sources/`` (the core and wrapper C files, so ``fmpy compile`` rebuilds it).

Import (``ehalab.simulate(..., plant="plant.fmu")``) is a plant of the simulation
layer: :mod:`ehalab.sim.fmu_plant`. See ``docs/fmi.md``.

Value-reference layout (must match ``fmu/src/eha_fmu.h``): 0 time, 1.. inputs,
20.. outputs, 100 + i the i-th entry of the core's parameter table, 1000..
solver settings (plant) or the sample time (controllers).
"""

from __future__ import annotations

import ctypes as C
import os
import platform
import re
import sys
import zipfile
from pathlib import Path
from typing import Any

from .._atomic import atomic_path, check_writable
from ..model import core as _core
from ..model.scenario import SOLVERS, Scenario, load_scenario
from ..sim.controllers import Builtin
from .description import (
    Var,
    build_description,
    fmi_unit,
    instantiation_token,
    model_description,
    start_values,
)

__all__ = ["export_plant", "export_controller", "plant_variables", "fmi_unit", "Var",
           "controller_variables", "instantiation_token", "binary_path", "CONTROLLER_MODELS", "add_cli"]

#: controllers that can be exported as an FMU
CONTROLLER_MODELS = ("pid", "smc", "asmc", "afsmc", "adrc", "arc", "vffpi", "mpc")

VR_TIME, VR_INPUT0, VR_OUTPUT0, VR_PARAM0, VR_EXTRA0 = 0, 1, 20, 100, 1000

PLANT_INPUTS = [
    ("u", "rad/s", "pump speed command (saturated to servo.max_speed inside)"),
    ("f_ext", "N", "external force opposing extension (held over each communication step)"),
]
# the plant FMU's outputs are its circuit's (modelDescription from the compiled
# circuit's output table, value references VR_OUTPUT0 + i in table order)
# direct feedthrough input -> output (all other outputs depend on the state only)
PLANT_FEEDTHROUGH = {"a": ["f_ext"], "omega": ["u"], "q_pump": ["u"]}
PLANT_SOLVER = [  # (name, kind, unit, description)
    ("solver.method", "enum", "", "integrator over each communication step"),
    ("solver.step", "real", "s", "RK4 step (rounded so that every communication step is an integer "
                                 "number of steps); initial step of the adaptive methods"),
    ("solver.rtol", "real", "", "relative tolerance of the adaptive methods"),
    ("solver.max_steps", "int", "", "most integrator steps in one communication step"),
]
CTRL_INPUTS = [
    ("x_ref", "m", "position reference"),
    ("dx_ref", "m/s", "first derivative of the reference"),
    ("ddx_ref", "m/s**2", "second derivative of the reference"),
    ("dddx_ref", "m/s**3", "third derivative of the reference"),
    ("x", "m", "measured piston position"),
    ("v", "m/s", "piston velocity"),
    ("a", "m/s**2", "piston acceleration"),
    ("p1", "Pa", "cap-side pressure, gauge"),
    ("p2", "Pa", "rod-side pressure, gauge"),
    ("omega", "rad/s", "pump speed"),
]
CTRL_OUTPUTS = [
    ("u", "rad/s", "commanded pump speed (saturated to u_max)"),
    ("s", "m/s**2", "sliding variable (0 for PID)"),
    ("u_eq", "rad/s", "equivalent control"),
    ("u_hit", "rad/s", "hitting / auxiliary control"),
    ("r_hat", "", "adaptive fuzzy gain estimate"),
    ("f_hat", "m/s**3", "estimate of f = A^T B(t)"),
    ("u_raw", "rad/s", "unsaturated command"),
    ("saturated", "", "1 when the output hit +-u_max, else 0"),
]


_HERE = Path(__file__).resolve().parents[1]  # the package folder (fmu_bin/, fmu_src/, csrc/)


# --------------------------------------------------------------------------
# variables


def _resolve_scenario(scenario, overrides) -> Scenario:
    if scenario is None:  # the schema defaults (preset paper), named as such in descriptions
        return load_scenario({"name": "defaults"}, overrides)
    return load_scenario(scenario, overrides)


def plant_variables(scenario: Any = None, overrides=None) -> list[Var]:
    """The plant FMU's variables, start values from ``scenario`` (default: the
    schema defaults).

    Parameters
    ----------
    scenario : str, Path, Scenario or dict, optional
        Scenario whose ``plant.*`` and ``sim.*`` values become the start values.
    overrides : dict or list of str, optional
        Dotted-key overrides (as ``--set``).
    """
    sc = _resolve_scenario(scenario, overrides)
    v = sc.values
    out = [Var("time", VR_TIME, "real", "independent", "s", "simulation time")]
    f0 = float(_core.lib.eha_signal_value(C.byref(sc.signal("load")), 0.0))
    starts = {"u": 0.0, "f_ext": f0}
    for i, (n, u, d) in enumerate(PLANT_INPUTS):
        if n == "u" and sc.circuit.command[0] != "rad/s":  # not a pump speed: the circuit says
            u, d = sc.circuit.command[0], f"actuator command: {sc.circuit.command[1]}"
        out.append(Var(n, VR_INPUT0 + i, "real", "input", u, d, starts[n]))
    model = sc.circuit.model
    states = set(model.state_names)
    for i, (n, u, d) in enumerate(model.outputs):
        # a state is no feedthrough; the paper's known ones; anything else may depend on both
        dep = () if n in states else PLANT_FEEDTHROUGH.get(n, ("u", "f_ext"))
        out.append(Var(n, VR_OUTPUT0 + i, "real", "output", u, d, depends=tuple(dep)))
    for i, (key, unit, _d, lo, hi, doc) in enumerate(sc.circuit.params):
        out.append(Var(key, VR_PARAM0 + i, "real", "parameter", unit, doc, float(v[f"plant.{key}"]),
                       lo, hi))
    sstart = {"solver.method": SOLVERS[v["sim.solver"]], "solver.step": float(v["sim.step"]),
              "solver.rtol": float(v["sim.rtol"]), "solver.max_steps": int(v["sim.max_steps"])}
    for i, (n, kind, unit, doc) in enumerate(PLANT_SOLVER):
        lo = {"solver.step": 1e-12, "solver.rtol": 1e-13, "solver.max_steps": 1}.get(n)
        hi = {"solver.rtol": 0.01}.get(n)
        out.append(Var(n, VR_EXTRA0 + i, kind, "parameter", unit, doc, sstart[n], lo, hi))
    return out


def controller_variables(controller: str, scenario: Any = None, overrides=None) -> list[Var]:
    """The controller FMU's variables (see :func:`plant_variables`).

    Parameters
    ----------
    controller : str
        ``pid``, ``smc``, ``asmc`` or ``afsmc``.
    scenario : str, Path, Scenario or dict, optional
        Gains and sample time (default: the schema defaults).
    overrides : dict or list of str, optional
        Dotted-key overrides.
    """
    if controller not in CONTROLLER_MODELS:
        raise ValueError(f"controller {controller!r}: can export {', '.join(CONTROLLER_MODELS)}")
    sc = _resolve_scenario(scenario, overrides)
    v = sc.values
    out = [Var("time", VR_TIME, "real", "independent", "s", "simulation time")]
    for i, (n, u, d) in enumerate(CTRL_INPUTS):
        out.append(Var(n, VR_INPUT0 + i, "real", "input", u, d, 0.0))
    inputs = tuple(n for n, _, _ in CTRL_INPUTS)
    for i, (n, u, d) in enumerate(CTRL_OUTPUTS):
        out.append(Var(n, VR_OUTPUT0 + i, "real", "output", u, d, depends=inputs))
    for i, (key, unit, _d, lo, hi, doc) in enumerate(_core.ctrl_table(controller)):
        out.append(Var(key, VR_PARAM0 + i, "real", "parameter", unit, doc,
                       float(v[f"controller.{controller}.{key}"]), lo, hi))
    out.append(Var("sample_time", VR_EXTRA0, "real", "parameter", "s",
                   "controller sample time dt (the FMU samples at start + k dt)",
                   float(v["sim.sample_time"]), 1e-9, None))
    return out


# --------------------------------------------------------------------------
# binaries and sources


def _platform_dirs() -> tuple[str, str, str]:
    """(FMI 2 platform folder, FMI 3 platform tuple, shared library suffix)."""
    m = platform.machine().lower()
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(m, m)
    if sys.platform.startswith("linux"):
        return ("linux64" if arch == "x86_64" else f"{arch}-linux", f"{arch}-linux", ".so")
    if sys.platform == "darwin":
        return ("darwin64", f"{arch}-darwin", ".dylib")
    if sys.platform == "win32":
        return ("win64", f"{arch}-windows", ".dll")
    raise RuntimeError(f"no FMU binary platform name for {sys.platform}/{m}")


def _bin_dirs() -> list[Path]:
    dirs = [_HERE / "fmu_bin"]
    env = os.environ.get("EHALAB_FMU_BIN_DIR")
    if env:
        dirs.append(Path(env))
    dirs.append(_HERE.parents[1] / "build" / "fmu_bin")  # a source checkout built in build/
    return dirs


def binary_path(model: str, fmi: int) -> Path:
    """The prebuilt FMU binary of ``model`` (``plant`` or a controller) for FMI ``fmi``.

    Looks in the installed package (``ehalab/fmu_bin``), then in
    ``$EHALAB_FMU_BIN_DIR``, then in ``build/fmu_bin`` of a source checkout.

    Parameters
    ----------
    model : str
        ``plant`` or a controller name.
    fmi : int
        2 or 3.
    """
    suffix = _platform_dirs()[2]
    tried = []
    for d in _bin_dirs():
        p = d / f"fmi{fmi}" / f"ehalab_{model}{suffix}"
        tried.append(str(p))
        if p.is_file():
            return p
    raise FileNotFoundError(
        f"FMU binary ehalab_{model}{suffix} (FMI {fmi}) not found; looked in: {', '.join(tried)}. "
        "Install the package with `pip install .` (it builds fmu/), or build with CMake and set "
        "EHALAB_FMU_BIN_DIR to build/fmu_bin")


def _source_dirs() -> tuple[Path, Path, Path, Path]:
    """(wrapper sources, core headers folder holding eha/, core .c folder, components)."""
    inst = (_HERE / "fmu_src", _HERE / "csrc" / "include", _HERE / "csrc" / "src",
            _HERE / "csrc" / "components")
    if all(p.is_dir() for p in inst):
        return inst
    root = _HERE.parents[1]
    repo = (root / "fmu", root / "core" / "include", root / "core" / "src",
            root / "core" / "components")
    if all(p.is_dir() for p in repo):
        return repo
    raise FileNotFoundError("ehalab's C sources (ehalab/fmu_src, ehalab/csrc) are not installed")


def _source_files(model: str, fmi: int) -> dict[str, Path]:
    """arcname below sources/ -> file on disk."""
    wrap, inc, csrc, comps = _source_dirs()

    def find(name: str) -> Path:
        for p in (wrap / name, wrap / "src" / name, wrap / "include" / name):
            if p.is_file():
                return p
        raise FileNotFoundError(f"FMU source {name} not found under {wrap}")

    files: dict[str, Path] = {}
    for h in ("fmi2_api.h", "fmi3_api.h", "eha_fmu.h"):
        files[h] = find(h)
    for h in sorted((inc / "eha").glob("*.h")):
        files[f"eha/{h.name}"] = h
    cfiles = ["eha_fmu_common.c", f"fmi{fmi}_wrapper.c"]
    cfiles += ["model_plant.c"] if model == "plant" else ["model_ctrl.c", f"ctrl_{model}.c"]
    for c in cfiles:
        files[c] = find(c)
    for c in sorted(csrc.glob("*.c")):
        files[f"core/{c.name}"] = c
    for c in sorted([*comps.glob("*.c"), *comps.glob("*.h")]):
        files[f"components/{c.name}"] = c
    return files


#: a variable name under FMI's "structured" naming convention (FMI 2.0 section
#: 2.2.9, FMI 3.0 section 2.4.7.2), without array subscripts and quoted names:
#: identifiers of letters, digits and "_" (not starting with a digit) joined by "."
_FMI_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*\Z")


def check_fmi_name(name: str, what: str) -> str:
    """Refuse a variable name that breaks FMI's structured naming convention.

    Parameters
    ----------
    name : str
        The proposed name.
    what : str
        The option or argument it came from, for the message.

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    ValueError
        Naming the option, the value and the rule.
    """
    if not isinstance(name, str) or not _FMI_NAME.match(name):
        raise ValueError(f"{what}: {name!r} is not a valid FMI variable name (structured "
                         "convention: letters, digits and _ not starting with a digit, parts "
                         "joined by '.', e.g. pump_speed or eha.x)")
    return name


def _write_fmu(path: str | Path, fmi: int, model: str, vars_: list[Var], sc: Scenario,
               names: dict[str, str] | None, prefix: str, with_sources: bool,
               description: str) -> Path:
    if fmi not in (2, 3):
        raise ValueError(f"--fmi {fmi}: FMI version must be 2 or 3")
    if Path(path).is_dir():
        raise ValueError(f"-o {str(path)!r} is a directory: give the .fmu file to write")
    p = Path(path)
    if p.suffix.lower() != ".fmu":
        raise ValueError(f"-o {str(path)!r}: an FMU file ends in .fmu (got {p.suffix or 'none'!r});"
                         " FMI tools look for that extension")
    check_writable(path, "-o")
    if not isinstance(names, (dict, type(None))):
        raise ValueError(f"names = {names!r}: expected a dict {{variable: new name}}")
    names = dict(names or {})
    known = {v.name for v in vars_}
    unknown = set(names) - known
    if unknown:
        raise ValueError(f"names: {sorted(unknown)} are not variables of the {model} FMU "
                         f"(e.g. {', '.join(sorted(known)[:6])}, ...)")
    for old, new in names.items():
        check_fmi_name(new, f"--name {old}={new}")
    if prefix:
        check_fmi_name(prefix + "u", f"--prefix {prefix!r}")
        for v in vars_:
            if v.causality in ("input", "output"):
                names.setdefault(v.name, prefix + v.name)
    final = [names.get(v.name, v.name) for v in vars_]
    if len(set(final)) != len(final):
        raise ValueError("names: two variables would get the same name")
    binary = binary_path(model, fmi)
    plat2, plat3, suffix = _platform_dirs()
    src = _source_files(model, fmi) if with_sources else {}
    csources = [a for a in src if a.endswith(".c")]
    md = model_description(fmi, model, vars_, names, csources if fmi == 2 else [], sc, description)
    path = Path(path)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        z.write(binary, f"binaries/{plat2 if fmi == 2 else plat3}/ehalab_{model}{suffix}")
        z.writestr("resources/start_values.txt", start_values(vars_))
        if model == "plant":
            z.writestr("resources/circuit.net", sc.circuit.netlist)
        for arc, p in src.items():
            z.write(p, f"sources/{arc}")
        if with_sources and fmi == 3:
            z.writestr("sources/buildDescription.xml", build_description(model, csources))
    return path


def export_plant(path: str | Path, fmi_version: int = 2, scenario: Any = None,
                 overrides: dict | list | None = None, names: dict[str, str] | None = None,
                 prefix: str = "", with_sources: bool = True) -> Path:
    """Write the EHA plant as a Co-Simulation FMU.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file to write.
    fmi_version : int
        2 or 3.
    scenario : str, Path, Scenario or dict, optional
        Its ``plant.*`` keys become the parameters' start values, ``sim.solver``,
        ``sim.step``, ``sim.rtol``, ``sim.max_steps`` the solver's, its load at
        t = 0 the start of ``f_ext``; ``sim.duration`` / ``sim.sample_time`` the
        default experiment. Default: the schema defaults.
    overrides : dict or list of str, optional
        Dotted-key overrides, as ``--set``.
    names : dict, optional
        Rename variables in modelDescription.xml (``{"u": "pump_speed"}``); the
        value references do not change.
    prefix : str
        Prefix for the names of all inputs and outputs not renamed by ``names``.
    with_sources : bool
        Include ``sources/`` (so ``fmpy compile`` can rebuild the binary).

    Returns
    -------
    Path
        ``path``.
    """
    sc = _resolve_scenario(scenario, overrides)
    from ..sim.plant import Plant

    Plant(sc)  # the core's own checks (cross-parameter limits, solver) before writing
    desc = sc.circuit.description or sc.circuit.name
    return _write_fmu(path, int(fmi_version), "plant", plant_variables(sc), sc, names, prefix,
                      with_sources, f"ehalab circuit {sc.circuit.name!r} ({desc}), scenario "
                      f"{sc.name!r}")


def export_controller(controller: str, path: str | Path, fmi_version: int = 2, scenario: Any = None,
                      overrides: dict | list | None = None, names: dict[str, str] | None = None,
                      prefix: str = "", with_sources: bool = True) -> Path:
    """Write a built-in controller (``pid``, ``smc``, ``asmc``, ``afsmc``) as a
    sampled Co-Simulation FMU; gains from ``controller.<name>.*`` of
    ``scenario``, sample time from ``sim.sample_time``.

    Parameters
    ----------
    controller : str
        ``pid``, ``smc``, ``asmc`` or ``afsmc``.
    path : str or Path
        The ``.fmu`` file to write.
    fmi_version : int
        2 or 3.
    scenario : str, Path, Scenario or dict, optional
        Gains and sample time (default: the schema defaults).
    overrides : dict or list of str, optional
        Dotted-key overrides, as ``--set``.
    names : dict, optional
        Rename variables in modelDescription.xml.
    prefix : str
        Prefix for the names of all inputs and outputs not renamed by ``names``.
    with_sources : bool
        Include ``sources/``.

    Returns
    -------
    Path
        ``path``.
    """
    if controller not in CONTROLLER_MODELS:
        raise ValueError(f"controller {controller!r}: can export {', '.join(CONTROLLER_MODELS)}")
    sc = _resolve_scenario(scenario, overrides)
    Builtin(controller, sc)  # the core's own checks of the gains before writing
    return _write_fmu(path, int(fmi_version), controller, controller_variables(controller, sc), sc,
                      names, prefix, with_sources,
                      f"ehalab {controller.upper()} position controller of an EHA (sampled, "
                      f"zero-order hold), scenario {sc.name!r}")


# --------------------------------------------------------------------------
# command line


def _cmd_export(a) -> int:
    bad = [s for s in (a.name or []) if "=" not in s]
    if bad:
        raise ValueError(f"--name {bad[0]!r}: expected VAR=NEWNAME (e.g. u=pump_speed)")
    names = dict(s.split("=", 1) for s in (a.name or []))
    if a.what == "plant":
        if a.model:
            raise ValueError("ehalab fmu export plant takes no controller name")
        p = export_plant(a.output, a.fmi, a.scenario, a.set, names, a.prefix, not a.no_sources)
    else:
        if not a.model:
            raise ValueError(f"ehalab fmu export controller NAME: NAME is one of "
                             f"{', '.join(CONTROLLER_MODELS)}")
        p = export_controller(a.model, a.output, a.fmi, a.scenario, a.set, names, a.prefix,
                              not a.no_sources)
    print(f"wrote {p} (FMI {a.fmi} Co-Simulation)")
    return 0


def add_cli(sub) -> None:
    """Register ``ehalab fmu export plant|controller NAME --fmi 2|3 -o FILE``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``ehalab`` command's subparsers.
    """
    p = sub.add_parser("fmu", help="export the plant or a controller as an FMI co-simulation FMU")
    fsub = p.add_subparsers(dest="fmu_command", required=True)
    e = fsub.add_parser("export", help="write an .fmu (FMI 2.0 or 3.0 Co-Simulation)")
    e.add_argument("what", choices=["plant", "controller"])
    e.add_argument("model", nargs="?", default=None,
                   help=f"controller name ({', '.join(CONTROLLER_MODELS)}); not for plant")
    e.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (default 2)")
    e.add_argument("-o", "--output", required=True, help="the .fmu file to write")
    e.add_argument("--scenario", default=None,
                   help="scenario whose values become the start values (default: schema defaults)")
    e.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key first, units accepted (plant.load.mass=130kg)")
    e.add_argument("--name", action="append", metavar="VAR=NEWNAME",
                   help="rename a variable in modelDescription.xml (u=pump_speed)")
    e.add_argument("--prefix", default="", help="prefix for every input and output name")
    e.add_argument("--no-sources", action="store_true", help="leave out sources/")
    e.set_defaults(func=_cmd_export)
