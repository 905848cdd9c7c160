"""An FMU's modelDescription.xml (FMI 2.0 / 3.0 Co-Simulation) and its other generated
files (buildDescription.xml, resources/start_values.txt) from a list of :class:`Var`;
the units from pint's base units. :mod:`ehalab.fmi.export` assembles the archive."""

from __future__ import annotations

import datetime as _dt
import math
import re
from dataclasses import dataclass
from functools import cache
from xml.etree import ElementTree as ET

import numpy as np

from ..model import core as _core
from ..model.scenario import SOLVERS, Scenario

__all__ = ["Var", "SOLVER_ITEMS", "instantiation_token", "fmi_unit", "model_description",
           "build_description", "start_values"]

SOLVER_ITEMS = [
    ("rk4", "fixed-step classical Runge-Kutta"),
    ("dopri5", "adaptive Dormand-Prince 5(4), explicit"),
    ("extrapolation", "adaptive linearly implicit Euler extrapolation, order 4, stiff"),
]

@dataclass
class Var:
    """One model variable of a generated modelDescription.xml.

    Parameters
    ----------
    name : str
        Its default name.
    vr : int
        Value reference (the layout of ``fmu/src/eha_fmu.h``).
    kind : str
        ``real``, ``int`` or ``enum``.
    causality : str
        ``independent``, ``input``, ``output`` or ``parameter``.
    unit : str
        pint unit (``""``: none).
    description : str
        What it is.
    start : float or int, optional
        Start value.
    lo, hi : float, optional
        Range.
    depends : tuple of str, optional
        Outputs: the default names of the inputs it depends on directly.
    """

    name: str
    vr: int
    kind: str  # real | int | enum
    causality: str  # independent | input | output | parameter
    unit: str = ""
    description: str = ""
    start: float | int | None = None
    lo: float | None = None
    hi: float | None = None
    depends: tuple[str, ...] | None = None  # outputs: default names of the inputs it depends on

    @property
    def variability(self) -> str:
        if self.causality == "parameter":
            return "fixed"
        if self.kind != "real":
            return "discrete"
        return "continuous"

    @property
    def initial(self) -> str | None:
        if self.causality == "parameter":
            return "exact"
        if self.causality == "output":
            return "calculated"
        return None


def instantiation_token(model: str) -> str:
    """GUID (FMI 2) / instantiation token (FMI 3) the binary of ``model`` expects.

    Parameters
    ----------
    model : str
        ``plant`` or a controller name.
    """
    # the plant's circuit comes with the FMU (resources/circuit.net): no count in its token
    n = 0 if model == "plant" else len(_core.ctrl_table(model))
    return f"{{ehalab-{model}-fmu-1-{n}}}"


# --------------------------------------------------------------------------
# units


_BASE = {"kilogram": "kg", "meter": "m", "second": "s", "ampere": "A", "kelvin": "K",
         "mole": "mol", "candela": "cd", "radian": "rad"}
_DISPLAY = {  # unit -> [(display unit, factor: display = factor * value)]
    "Pa": [("bar", 1e-5), ("MPa", 1e-6)],
    "m": [("mm", 1e3)],
    "m/s": [("mm/s", 1e3)],
    "rad/s": [("rpm", 60.0 / (2.0 * math.pi))],
    "m3/s": [("l/min", 6e4)],
    "m3": [("cm3", 1e6)],
    "kN": [],
}


def fmi_unit(unit: str) -> str:
    """pint unit syntax -> Modelica/FMI unit string (``m**3/(s*Pa)`` -> ``m3/(s.Pa)``).

    Parameters
    ----------
    unit : str
        A pint unit.
    """
    return unit.replace("**", "").replace("*", ".").replace(" ", "")


@cache
def _base_unit(unit: str) -> tuple[dict[str, int], float]:
    from ..model.units import registry

    q = registry().Quantity(1.0, unit).to_base_units()
    exps: dict[str, int] = {}
    for name, e in q._units.items():
        if name not in _BASE:
            raise ValueError(f"unit {unit!r}: no FMI base unit for {name!r}")
        exps[_BASE[name]] = int(round(e))
    return exps, float(q.magnitude)


def _unit_defs(vars_: list[Var]) -> list[tuple[str, dict[str, int], float, list]]:
    seen: dict[str, tuple] = {}
    for v in vars_:
        if not v.unit or fmi_unit(v.unit) in seen:
            continue
        exps, factor = _base_unit(v.unit)
        name = fmi_unit(v.unit)
        seen[name] = (name, exps, factor, _DISPLAY.get(name, []))
    return list(seen.values())


# --------------------------------------------------------------------------
# modelDescription.xml


def _fmt(x: float | int) -> str:
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(int(x))
    return repr(float(x))


def model_description(fmi: int, model: str, vars_: list[Var], names: dict[str, str],
                      sources: list[str], scenario: Scenario, description: str) -> bytes:
    """modelDescription.xml of ``model`` (``plant`` or a controller) for FMI ``fmi``.

    Parameters
    ----------
    fmi : int
        2 or 3.
    model : str
        ``plant`` or a controller name.
    vars_ : list of Var
        The variables, in value-reference order.
    names : dict
        Renamed variables (default name -> name in the file).
    sources : list of str
        The C files listed (FMI 2's ``SourceFiles``; empty: none).
    scenario : Scenario
        Its ``sim.duration`` / ``sim.sample_time`` make the default experiment.
    description : str
        The model's description attribute.
    """
    from .. import __version__

    ident = f"ehalab_{model}"
    token = instantiation_token(model)
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    root = ET.Element("fmiModelDescription")
    root.set("fmiVersion", "2.0" if fmi == 2 else "3.0")
    root.set("modelName", ident)
    root.set("guid" if fmi == 2 else "instantiationToken", token)
    root.set("description", description)
    root.set("generationTool", f"ehalab {__version__}")
    root.set("generationDateAndTime", now)
    root.set("variableNamingConvention", "structured")
    if fmi == 2:
        root.set("numberOfEventIndicators", "0")
    cs = ET.SubElement(root, "CoSimulation")
    cs.set("modelIdentifier", ident)
    cs.set("canHandleVariableCommunicationStepSize", "true")
    if fmi == 2:
        cs.set("canGetAndSetFMUstate", "true")
        cs.set("canSerializeFMUstate", "true")
        if sources:
            sf = ET.SubElement(cs, "SourceFiles")
            for s in sources:
                ET.SubElement(sf, "File", name=s)
    else:
        cs.set("canGetAndSetFMUState", "true")
        cs.set("canSerializeFMUState", "true")
        cs.set("hasEventMode", "false")
        cs.set("providesIntermediateUpdate", "false")
    _unit_definitions(root, vars_)
    _type_definitions(root, vars_, fmi)
    lc = ET.SubElement(root, "LogCategories")
    for c, d in [("logEvents", "informational messages (with logging on)"),
                 ("logStatusWarning", "warnings"), ("logStatusError", "errors"),
                 ("logStatusFatal", "fatal errors")]:
        ET.SubElement(lc, "Category", name=c, description=d)
    v = scenario.values
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=_fmt(v["sim.duration"]),
                  stepSize=_fmt(v["sim.sample_time"]))
    index = _model_variables(root, vars_, names, fmi)
    _model_structure(root, vars_, index, fmi)
    ET.indent(root)
    return _xml_bytes(root)


#: characters XML 1.0 cannot hold, even escaped (C0 controls but tab, newline and
#: carriage return; lone surrogates; U+FFFE and U+FFFF)
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _xml_safe(text: str) -> str:
    """``text`` with every character XML 1.0 cannot hold written as ``\\xNN`` /
    ``\\uNNNN`` (a scenario or circuit name or description may hold any)."""
    return _NOT_XML.sub(lambda m: f"\\x{ord(m[0]):02x}" if ord(m[0]) < 256
                        else f"\\u{ord(m[0]):04x}", text)


def _xml_bytes(root) -> bytes:
    """The document of ``root``, every attribute and text made XML-safe first."""
    for el in root.iter():
        for k, v in el.attrib.items():
            el.set(k, _xml_safe(v))
        if el.text:
            el.text = _xml_safe(el.text)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def _unit_definitions(root: ET.Element, vars_: list[Var]) -> None:
    uds = _unit_defs(vars_)
    if uds:
        ud = ET.SubElement(root, "UnitDefinitions")
        for name, exps, factor, displays in uds:
            u = ET.SubElement(ud, "Unit", name=name)
            b = ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
            if factor != 1.0:
                b.set("factor", _fmt(factor))
            for dname, dfac in displays:
                ET.SubElement(u, "DisplayUnit", name=dname, factor=_fmt(dfac))


def _type_definitions(root: ET.Element, vars_: list[Var], fmi: int) -> None:
    has_enum = any(v.kind == "enum" for v in vars_)
    if has_enum:
        td = ET.SubElement(root, "TypeDefinitions")
        if fmi == 2:
            st = ET.SubElement(td, "SimpleType", name="SolverMethod")
            en = ET.SubElement(st, "Enumeration")
        else:
            en = ET.SubElement(td, "EnumerationType", name="SolverMethod")
        for n, d in SOLVER_ITEMS:  # the core's method numbers (2, a removed method, is unused)
            ET.SubElement(en, "Item", name=n, value=str(SOLVERS[n]), description=d)


def _model_variables(root: ET.Element, vars_: list[Var], names: dict[str, str],
                     fmi: int) -> dict[str, int]:
    """ModelVariables; returns each variable's 1-based index (FMI 2's references)."""
    mv = ET.SubElement(root, "ModelVariables")
    index: dict[str, int] = {}
    for i, var in enumerate(vars_):
        name = names.get(var.name, var.name)
        index[var.name] = i + 1
        attrs = {"name": name, "valueReference": str(var.vr)}
        if var.description:
            attrs["description"] = var.description
        attrs["causality"] = var.causality
        attrs["variability"] = var.variability
        if var.initial and var.causality != "input":
            attrs["initial"] = var.initial
        tattrs: dict[str, str] = {}
        if var.kind == "enum":
            tattrs["declaredType"] = "SolverMethod"
        if var.unit:
            tattrs["unit"] = fmi_unit(var.unit)
        if var.lo is not None and var.kind != "enum":
            tattrs["min"] = _fmt(var.lo if var.kind == "real" else int(var.lo))
        if var.hi is not None and var.kind != "enum":
            tattrs["max"] = _fmt(var.hi if var.kind == "real" else int(var.hi))
        if var.start is not None:
            tattrs["start"] = _fmt(var.start if var.kind == "real" else int(var.start))
        if fmi == 2:
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            tag = {"real": "Real", "int": "Integer", "enum": "Enumeration"}[var.kind]
            ET.SubElement(sv, tag, tattrs)
        else:
            tag = {"real": "Float64", "int": "Int64", "enum": "Enumeration"}[var.kind]
            attrs.update(tattrs)
            ET.SubElement(mv, tag, attrs)
    return index


def _model_structure(root: ET.Element, vars_: list[Var], index: dict[str, int], fmi: int) -> None:
    ms = ET.SubElement(root, "ModelStructure")
    outs = [x for x in vars_ if x.causality == "output"]
    by_name = {x.name: x for x in vars_}
    if fmi == 2:
        o = ET.SubElement(ms, "Outputs")
        for x in outs:
            deps = " ".join(str(index[d]) for d in (x.depends or ()))
            ET.SubElement(o, "Unknown", index=str(index[x.name]), dependencies=deps)
        iu = ET.SubElement(ms, "InitialUnknowns")
        for x in outs:
            ET.SubElement(iu, "Unknown", index=str(index[x.name]))
    else:
        for x in outs:
            deps = " ".join(str(by_name[d].vr) for d in (x.depends or ()))
            ET.SubElement(ms, "Output", valueReference=str(x.vr), dependencies=deps)
        for x in outs:
            ET.SubElement(ms, "InitialUnknown", valueReference=str(x.vr))


def build_description(model: str, sources: list[str]) -> bytes:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=f"ehalab_{model}")
    sfs = ET.SubElement(bc, "SourceFileSet", language="C11")
    for s in sources:
        ET.SubElement(sfs, "SourceFile", name=s)
    ET.SubElement(bc, "Library", name="m", description="C math library (POSIX)")
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def start_values(vars_: list[Var]) -> bytes:
    lines = ["# start values of this export: kind (r real, i integer), value reference, value"]
    for v in vars_:
        if v.start is None:
            continue
        if v.kind == "real":
            lines.append(f"r {v.vr} {float(v.start)!r}")
        else:
            lines.append(f"i {v.vr} {int(v.start)}")
    return ("\n".join(lines) + "\n").encode()
