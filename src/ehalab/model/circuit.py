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
from .units import UnitError, check_unit, to_si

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
    bare_volumes : tuple of str
        Keys below ``plant.`` of volumes that are their node's whole capacity.
    """

    name: str
    description: str
    source: str
    netlist: str
    model: _core.Model
    #: unit and meaning of the open-loop command (``command.*`` keys)
    command: tuple[str, str] = ("rad/s", "open-loop pump speed command")
    #: keys below ``plant.`` of the volumes that are their node's whole capacity
    #: (no chamber on the node): a scenario may not leave them at 0
    bare_volumes: tuple[str, ...] = ()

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


#: the closed loop's own result columns (``EHA_SIM_COLUMNS`` of ``eha_sim.h``) that an
#: ``[outputs]`` alias may not take: the loop writes them itself, so an alias of that
#: name would be dropped from the result while its sidecar named the loop's column.
#: The measured signals (x, v, a, p1, p2, omega) are what aliases are for.
RESERVED_COLUMNS = ("t", "x_ref", "u", "f_ext", "dx_ref", "ddx_ref", "dddx_ref", "x_meas",
                    "s", "u_eq", "u_hit", "r_hat", "f_hat", "u_raw", "saturated")
#: the core's name length (``EHA_NAMELEN`` - 1): component, node, key and column names
NAME_LEN = 47
#: largest circuit file read (the bundled ones are ~3 kB)
MAX_FILE_BYTES = 1_000_000
#: longest ``name`` / ``description`` / ``[command]`` text
MAX_LABEL = {"name": 100, "description": 1000, "unit": 100, "doc": 1000}
#: component classes whose hydraulic ports add chamber volume to their nodes
CHAMBERS = ("cylinder", "double_rod_cylinder")
_KEY = re.compile(r"[A-Za-z0-9_.]+")
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def _label(data: dict, key: str, label: str, where: str = "") -> str | None:
    """A short text field (``name``, ``description``, ``[command]``'s) or None."""
    if key not in data:
        return None
    v, lim = data[key], MAX_LABEL[key]
    if not isinstance(v, str):
        raise CircuitError(f"{label}: {where}{key} = {v!r}: expected a string, not "
                           f"{type(v).__name__}")
    if len(v) > lim:
        raise CircuitError(f"{label}: {where}{key}: {len(v)} characters, the limit is {lim}")
    if _CONTROL.search(v):
        raise CircuitError(f"{label}: {where}{key} = {v!r}: control characters (newline, tab, "
                           "escape ...) are not allowed")
    return v


def _component(name: str, spec, lib: dict, where: str) -> list[str]:
    """The netlist lines of one component (``comp`` and its ``key`` lines)."""
    if not _NAME.fullmatch(name) or len(name) > 40:
        raise CircuitError(f"{where}: a name is a letter then letters, digits or _ "
                           "(at most 40)")
    if not isinstance(spec, dict):
        raise CircuitError(f"{where}: expected a table")
    cls = spec.get("type")
    if not isinstance(cls, str) or cls not in lib:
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
        if not isinstance(node, str) or not _NODE.fullmatch(node) or len(node) > 40:
            raise CircuitError(f"{where} ({cls}): port {p} = {node!r} is not a node name")
        nodes.append(node)
    group = spec.get("group", name)
    if not isinstance(group, str) or not _NAME.fullmatch(group):
        raise CircuitError(f"{where}: group = {group!r} is not a name")
    keys = spec.get("keys", {})
    if not isinstance(keys, dict):
        raise CircuitError(f"{where} ({cls}): keys = {keys!r}: expected a table "
                           f"{{parameter = \"key\"}}, not {type(keys).__name__}")
    pkeys = {p[0].lstrip("."): p for p in lib[cls]["params"]}
    lines = [f"comp {cls} {name} {group} {' '.join(nodes)}"]
    for pk, key in keys.items():
        if pk not in pkeys:
            raise CircuitError(f"{where} ({cls}): keys: no parameter {pk!r} "
                               f"({', '.join(pkeys)})")
        if not isinstance(key, str) or not _KEY.fullmatch(key) or len(key) > NAME_LEN:
            raise CircuitError(f"{where}: keys.{pk} = {key!r} is not a key (letters, digits, "
                               f"_ and ., at most {NAME_LEN})")
        lines.append(f"key {name} {pk} {key}")
    for pk, row in pkeys.items():  # the names the core derives, checked here with the limit
        if pk in keys or not row[0].startswith("."):
            continue
        if len(group) + len(row[0]) > NAME_LEN:
            what = "its name" if "group" not in spec else f"group {group!r}"
            raise CircuitError(f"{where} ({cls}): its key plant.{group}{row[0]} would be "
                               f"{len(group) + len(row[0])} characters, the limit is "
                               f"{NAME_LEN}: shorten {what} (or set group)")
    for out in lib[cls]["outputs"]:
        if len(name) + 1 + len(out[0]) > NAME_LEN:
            raise CircuitError(f"{where} ({cls}): its column {name}_{out[0]} would be "
                               f"{len(name) + 1 + len(out[0])} characters, the limit is "
                               f"{NAME_LEN}: use a shorter name")
    return lines


def _outputs(data: dict, comps: dict, lib: dict, label: str) -> list[str]:
    """The ``alias`` lines of ``[outputs]``."""
    outs = data.get("outputs") or {}
    if not isinstance(outs, dict):
        raise CircuitError(f"{label}: [outputs] must be a table of column = \"component.output\"")
    lines = []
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
        if not _NAME.fullmatch(col) or len(col) > NAME_LEN:
            raise CircuitError(f"{label}: outputs: column {col!r} is not a name (a letter then "
                               f"letters, digits or _, at most {NAME_LEN})")
        if col in RESERVED_COLUMNS:
            raise CircuitError(f"{label}: outputs.{col} = {ref!r}: {col!r} is reserved for the "
                               f"closed loop's own column ({', '.join(RESERVED_COLUMNS)}); "
                               "choose another column name")
        lines.append(f"alias {col} {comp} {out}")
    return lines


def _netlist(data: dict, label: str) -> tuple[str, dict]:
    """The core's netlist (without defaults) and the [defaults] table."""
    lib = components()
    allowed = {"name", "description", "components", "outputs", "defaults", "command"}
    for k in data:
        if k not in allowed:
            raise CircuitError(f"{label}: unknown top-level key {k!r} (one of "
                               f"{', '.join(sorted(allowed))})")
    _label(data, "name", label)
    _label(data, "description", label)
    comps = data.get("components")
    if not isinstance(comps, dict) or not comps:
        raise CircuitError(f"{label}: no [components.NAME] tables")
    lines = []
    for name, spec in comps.items():
        lines += _component(name, spec, lib, f"{label}: component {name!r}"
                            if not _NAME.fullmatch(str(name)) else f"{label}: component {name}")
    lines += _outputs(data, comps, lib, label)
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise CircuitError(f"{label}: [defaults] must be a table of key = value")
    return "\n".join(lines) + "\n", defaults


def _bare_volumes(data: dict, model) -> tuple[str, ...]:
    """Keys (``plant.*``) of the volumes whose node has no chamber: such a node's
    whole capacity is that key, so it must not be 0 (a zero capacity is an
    infinitely stiff node, the run fails at t = 0)."""
    comps = data["components"]
    lib = components()
    chambered = {spec[p] for spec in comps.values() if spec["type"] in CHAMBERS
                 for p, ptype, _ in lib[spec["type"]]["ports"] if ptype == "hydraulic"}
    out = []
    for name, spec in comps.items():
        if spec["type"] == "volume" and spec["n"] not in chambered:
            key = (spec.get("keys") or {}).get("volume") or f"{spec.get('group', name)}.volume"
            out.append(key)
    return tuple(k for k in out if k in {p[0] for p in model.params})


def _compile(data: dict, label: str) -> Circuit:
    text, defaults = _netlist(data, label)
    try:
        model = _core.Model(text)
    except ValueError as exc:
        raise CircuitError(f"{label}: {exc}") from None
    if defaults:
        table = {p[0]: p for p in model.params}
        extra = []
        for key, val in _flat(defaults, label=label).items():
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
    unit = _label(cmd, "unit", label, "command.")
    if unit is None:
        unit = "rad/s"
    try:
        check_unit(unit, "command.unit")
    except UnitError as exc:
        raise CircuitError(f"{label}: {exc}") from None
    doc = _label(cmd, "doc", label, "command.")
    command = (unit, "open-loop pump speed command" if doc is None else doc)
    return Circuit(str(name), str(data.get("description", "")), label, text, model, command,
                   _bare_volumes(data, model))


def _flat(d: dict, prefix: str = "", label: str = "", seen: dict | None = None) -> dict:
    """``[defaults]`` as ``key -> value`` below ``plant.``; one key given in two
    spellings (dotted, quoted, with or without ``plant.``) is refused."""
    out: dict = {}
    seen = {} if seen is None else seen
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}.", label, seen))
            continue
        key = f"{prefix}{k}"
        norm = key.removeprefix("plant.")
        spelled = f"{k!r} in [defaults.{prefix[:-1]}]" if prefix else f"{k!r} in [defaults]"
        if norm in seen:
            raise CircuitError(f"{label}: defaults: key {norm!r} is given twice, as "
                               f"{seen[norm]} and as {spelled}: keep one")
        seen[norm] = spelled
        out[key] = v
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
    if not p.is_file():  # a FIFO or a device is not a file: never opened (it could hang)
        import difflib

        near = difflib.get_close_matches(s, list(bundled), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise CircuitError(f"circuit {s!r}: neither a bundled name ({', '.join(sorted(bundled))})"
                           f" nor an existing file{hint}")
    st = p.stat()
    return _load_file(str(p.resolve()), (st.st_mtime_ns, st.st_size, st.st_ino, st.st_ctime_ns), s)


@lru_cache(maxsize=64)
def _load(path: str, label: str) -> Circuit:
    return _parse(Path(path).read_text(encoding="utf-8"), label)


@lru_cache(maxsize=64)
def _load_file(path: str, stamp: tuple, label: str) -> Circuit:
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise CircuitError(f"circuit file {label!r}: larger than {MAX_FILE_BYTES:,} bytes, "
                               "the limit for a circuit file")
        # utf-8-sig: a byte-order mark some editors write is not TOML (as scenarios)
        text = data.decode("utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise CircuitError(f"circuit file {label!r}: cannot be read as UTF-8 text ({exc})") from None
    return _parse(text, label)


def _parse(text: str, label: str) -> Circuit:
    text = text.removeprefix("\ufeff")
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
    table = {p[0]: p for p in m.params}
    zero = [k for k in c.bare_volumes if table[k][2] == 0.0]
    if zero:
        raise CircuitError(f"{a.file}: plant.{zero[0]} is 0 by default, but this volume is the "
                           "whole capacity of its node (no cylinder chamber on it): set "
                           f"\"{zero[0]}\" in [defaults] (or plant.{zero[0]} in every scenario)")
    n_comp = c.netlist.count("\ncomp ") + c.netlist.startswith("comp ")
    print(f"{a.file}: ok, circuit {c.name!r}: {n_comp} components, {m.n_dyn} dynamic states "
          f"+ {m.n_state - m.n_dyn} quadratures, {m.n_param} parameters (plant.*), "
          f"{m.n_out} outputs")
    missing = [s for s in ("x", "v", "p1", "p2") if s not in m.columns[:9]
               or s not in {o[0] for o in m.outputs}]
    if missing:
        print(f"  note: no output named {', '.join(missing)}: controllers measure 0 there "
              "(name them in [outputs])")
    for node, what, acts in (("@u", "the actuator command", "command and controller"),
                             ("@f", "the external force", "load.* keys")):
        if f" {node} " not in c.netlist.replace("\n", " \n "):
            print(f"  note: no port is connected to {node} ({what}): a scenario's {acts} act "
                  f"on nothing here (connect a port to \"{node}\" for them to act)")
    return 0


def add_cli(sub) -> None:
    """Register ``ehalab circuits`` and ``ehalab circuit check | show | draw``."""
    p = sub.add_parser("circuits", help="list the bundled circuits (or --components: the library)")
    p.add_argument("--components", action="store_true",
                   help="list the component library instead: types, ports")
    p.set_defaults(func=_cmd_circuits)
    p = sub.add_parser("circuit", help="check, show or draw a circuit")
    cs = p.add_subparsers(dest="circuit_command", required=True)
    c = cs.add_parser("check", help="check a circuit file (ports, nodes, types, units) and "
                      "report its size")
    c.add_argument("file", help="circuit TOML file or bundled name")
    c.set_defaults(func=_cmd_check)
    p.circuit_commands = cs  # model.drawing adds show and draw here (it imports this module)
