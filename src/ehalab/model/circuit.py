"""Circuits: TOML files of named components whose ports meet at named nodes
(as in SPICE), checked here and compiled by the C core (``eha_model``).

A circuit file (``docs/circuits.md``)::

    name = "my-eha"
    [components.pump]
    type = "pump"          # a class of the component library (`ehalab circuits --components`)
    a = "A"                # port a on node A, ...
    b = "B"
    shaft = "shaft"
    group = "pump"         # optional: its parameter keys are plant.<group>.<key> (default: its name)
    keys = { displacement = "pump2.displacement" }   # optional: per-parameter key
    [outputs]              # result columns: column = "component.output"
    x = "mass.x"
    [defaults]             # the circuit's parameter defaults, with units
    "cylinder.stroke" = "200 mm"

The node names ``@u`` (the actuator command: pump speed, or spool position)
and ``@f`` (the external force opposing extension) are the two inputs.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

from . import core as _core
from .units import UnitError, to_si

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Circuit", "CircuitError", "load_circuit", "list_circuits", "DEFAULT_CIRCUIT",
           "components"]

#: the circuit a scenario uses when it names none (the paper's)
DEFAULT_CIRCUIT = "eha-paper"
_INPUTS = ("@u", "@f")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_NODE = re.compile(r"^(@u|@f|[A-Za-z0-9_][A-Za-z0-9_.\-]*)$")


class CircuitError(ValueError):
    """Invalid circuit file: the message names the component, port or node."""


@dataclass(frozen=True)
class Circuit:
    """A checked, compiled circuit.

    Attributes
    ----------
    name, description : str
        From the file.
    source : str
        Bundled name or file path.
    netlist : str
        What the C core compiles (also shipped in an FMU).
    model : _core.Model
        The compiled model: parameter, state and output tables.
    command : tuple of str
        Unit and meaning of the open-loop command (``command.*`` keys).
    """

    name: str
    description: str
    source: str
    netlist: str
    model: _core.Model
    #: unit and meaning of the open-loop command (``command.*`` keys)
    command: tuple[str, str] = ("rad/s", "open-loop pump speed command")

    @property
    def params(self) -> tuple:
        """Parameter table: (key below ``plant.``, unit, default, lo, hi, doc)."""
        return self.model.params

    @property
    def columns(self) -> list[str]:
        """Columns of a result of this circuit."""
        return self.model.columns


@lru_cache(maxsize=1)
def components() -> dict[str, dict]:
    """The component library (from the C registry): name -> doc, ports, params, outputs."""
    return _core.component_classes()


def _bundled() -> dict[str, Path]:
    d = resources.files("ehalab") / "circuits"
    return {p.name[:-5]: Path(str(p)) for p in d.iterdir() if p.name.endswith(".toml")}


def list_circuits() -> list[str]:
    """Names of the bundled circuits, sorted."""
    return sorted(_bundled())


def _netlist(data: dict, label: str) -> tuple[str, dict]:
    """The core's netlist (without defaults) and the [defaults] table."""
    lib = components()
    allowed = {"name", "description", "components", "outputs", "defaults", "command"}
    for k in data:
        if k not in allowed:
            raise CircuitError(f"{label}: unknown top-level key {k!r} (one of "
                               f"{', '.join(sorted(allowed))})")
    comps = data.get("components")
    if not isinstance(comps, dict) or not comps:
        raise CircuitError(f"{label}: no [components.NAME] tables")
    lines = []
    for name, spec in comps.items():
        where = f"{label}: component {name}"
        if not _NAME.match(name) or len(name) > 40:
            raise CircuitError(f"{where}: a name is a letter then letters, digits or _ "
                               "(at most 40)")
        if not isinstance(spec, dict):
            raise CircuitError(f"{where}: expected a table")
        cls = spec.get("type")
        if cls not in lib:
            raise CircuitError(f"{where}: type {cls!r} is not a component "
                               f"({', '.join(sorted(lib))})")
        ports = [p[0] for p in lib[cls]["ports"]]
        known = {"type", "group", "keys", *ports}
        for k in spec:
            if k not in known:
                raise CircuitError(f"{where} ({cls}): {k!r} is not one of its ports "
                                   f"({', '.join(ports)}) nor type/group/keys")
        nodes = []
        for p, ptype, _ in lib[cls]["ports"]:
            if p not in spec:
                raise CircuitError(f"{where} ({cls}): port {p!r} ({ptype}) is not connected")
            node = spec[p]
            if not isinstance(node, str) or not _NODE.match(node) or len(node) > 40:
                raise CircuitError(f"{where} ({cls}): port {p} = {node!r} is not a node name")
            nodes.append(node)
        group = spec.get("group", name)
        if not isinstance(group, str) or not _NAME.match(group):
            raise CircuitError(f"{where}: group = {group!r} is not a name")
        lines.append(f"comp {cls} {name} {group} {' '.join(nodes)}")
        pkeys = {p[0].lstrip("."): p for p in lib[cls]["params"]}
        for pk, key in (spec.get("keys") or {}).items():
            if pk not in pkeys:
                raise CircuitError(f"{where} ({cls}): keys: no parameter {pk!r} "
                                   f"({', '.join(pkeys)})")
            if not isinstance(key, str) or not re.match(r"^[A-Za-z0-9_.]+$", key):
                raise CircuitError(f"{where}: keys.{pk} = {key!r} is not a key")
            lines.append(f"key {name} {pk} {key}")
    outs = data.get("outputs") or {}
    if not isinstance(outs, dict):
        raise CircuitError(f"{label}: [outputs] must be a table of column = \"component.output\"")
    for col, ref in outs.items():
        if not isinstance(ref, str) or ref.count(".") != 1:
            raise CircuitError(f"{label}: outputs.{col} = {ref!r}: expected \"component.output\"")
        comp, out = ref.split(".")
        if comp not in comps:
            raise CircuitError(f"{label}: outputs.{col} = {ref!r}: no component {comp!r}")
        names = [o[0] for o in lib[comps[comp]["type"]]["outputs"]]
        if out not in names:
            raise CircuitError(f"{label}: outputs.{col} = {ref!r}: component {comp} "
                               f"({comps[comp]['type']}) has no output {out!r} "
                               f"({', '.join(names)})")
        if not _NAME.match(col):
            raise CircuitError(f"{label}: outputs: column {col!r} is not a name")
        lines.append(f"alias {col} {comp} {out}")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise CircuitError(f"{label}: [defaults] must be a table of key = value")
    return "\n".join(lines) + "\n", defaults


def _compile(data: dict, label: str) -> Circuit:
    text, defaults = _netlist(data, label)
    try:
        model = _core.Model(text)
    except ValueError as exc:
        raise CircuitError(f"{label}: {exc}") from None
    if defaults:
        table = {p[0]: p for p in model.params}
        extra = []
        for key, val in _flat(defaults).items():
            k = key.removeprefix("plant.")
            if k not in table:
                raise CircuitError(f"{label}: defaults: {key!r} is not a parameter of this "
                                   "circuit")
            unit = table[k][1]
            try:
                x = to_si(val, unit, f"defaults.{key}")
            except UnitError as exc:
                raise CircuitError(f"{label}: {exc}") from None
            if not math.isfinite(x):
                raise CircuitError(f"{label}: defaults.{key} = {val!r} is not finite")
            extra.append(f"default {k} {x!r}")
        text += "\n".join(extra) + "\n"
        try:
            model = _core.Model(text)
        except ValueError as exc:
            raise CircuitError(f"{label}: {exc}") from None
    name = data.get("name") or Path(label).stem
    cmd = data.get("command") or {}
    if not isinstance(cmd, dict) or set(cmd) - {"unit", "doc"}:
        raise CircuitError(f"{label}: [command] takes unit and doc (of the open-loop command)")
    command = (str(cmd.get("unit", "rad/s")), str(cmd.get("doc", "open-loop pump speed command")))
    return Circuit(str(name), str(data.get("description", "")), label, text, model, command)


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def load_circuit(name_or_path: str | Path) -> Circuit:
    """Load and check a bundled circuit by name or a circuit file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A bundled name (:func:`list_circuits`) or a circuit TOML file.

    Raises
    ------
    CircuitError
        Unknown name, unreadable file, or a mistake in the circuit (unconnected
        port, node without volume, port type mismatch, duplicate name, unit error),
        naming the component, port or node.
    """
    s = str(name_or_path)
    bundled = _bundled()
    if s in bundled:
        return _load(str(bundled[s]), s)
    p = Path(s)
    if not p.is_file():
        raise CircuitError(f"circuit {s!r}: neither a bundled name ({', '.join(sorted(bundled))})"
                           " nor an existing file")
    st = p.stat()
    return _load_file(str(p.resolve()), st.st_mtime_ns, s)


@lru_cache(maxsize=64)
def _load(path: str, label: str) -> Circuit:
    return _parse(Path(path).read_text(encoding="utf-8"), label)


@lru_cache(maxsize=64)
def _load_file(path: str, mtime: int, label: str) -> Circuit:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CircuitError(f"circuit file {label!r}: cannot be read as UTF-8 text ({exc})") from None
    return _parse(text, label)


def _parse(text: str, label: str) -> Circuit:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        if "twice" in msg or "overwrite" in msg.lower():
            raise CircuitError(f"{label}: duplicate name ({msg})") from None
        raise CircuitError(f"{label}: invalid TOML ({msg})") from None
    return _compile(data, label)


# --------------------------------------------------------------------------
# command line: ehalab circuits, ehalab circuit check FILE


def _cmd_circuits(a) -> int:
    if a.components:
        for name, c in components().items():
            ports = ", ".join(f"{p} ({t})" for p, t, _ in c["ports"])
            print(f"{name:12s} {c['doc']}\n{'':12s} ports: {ports}")
        return 0
    for name in list_circuits():
        print(f"{name:18s} {load_circuit(name).description}")
    return 0


def _cmd_check(a) -> int:
    c = load_circuit(a.file)
    m = c.model
    n_comp = c.netlist.count("\ncomp ") + c.netlist.startswith("comp ")
    print(f"{a.file}: ok, circuit {c.name!r}: {n_comp} components, {m.n_dyn} dynamic states "
          f"+ {m.n_state - m.n_dyn} quadratures, {m.n_param} parameters (plant.*), "
          f"{m.n_out} outputs")
    missing = [s for s in ("x", "v", "p1", "p2") if s not in m.columns[:9]
               or s not in {o[0] for o in m.outputs}]
    if missing:
        print(f"  note: no output named {', '.join(missing)}: controllers measure 0 there "
              "(name them in [outputs])")
    return 0


def add_cli(sub) -> None:
    """Register ``ehalab circuits`` and ``ehalab circuit check FILE``."""
    p = sub.add_parser("circuits", help="list the bundled circuits (or --components: the library)")
    p.add_argument("--components", action="store_true",
                   help="list the component library instead: types, ports")
    p.set_defaults(func=_cmd_circuits)
    p = sub.add_parser("circuit", help="check a circuit file")
    cs = p.add_subparsers(dest="circuit_command", required=True)
    c = cs.add_parser("check", help="check a circuit file (ports, nodes, types, units) and "
                      "report its size")
    c.add_argument("file", help="circuit TOML file or bundled name")
    c.set_defaults(func=_cmd_check)
