"""What makes two studies the same: the resolved values of their base
scenario(s) and their design, never how they were spelled.

``--resume`` compares the SHA-256 of this identity with the one stored in
``_study.json``: editing the scenario file between the first run and the
resume (another load, say) is a different study, while ``sim.duration=0.2s``
and ``"0.2 s"`` (the same value) are the same study. Labels (the scenario's
path, the override text) are stored for information and not compared.

The circuit is part of the identity through the netlist the core compiles
(every component, port, node, key, default and output alias, after the
circuit file's own checks): rewiring the circuit file between a run and its
resume is another study even when every key's value stays the same, while the
same netlist under another path or file name is the same study. A circuit
names no other file, so its netlist is everything of it that decides a result.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from ..model.scenario import Scenario

__all__ = ["LABELS", "resolved", "identity", "digest", "differences"]

#: spec entries that say how a study was named, not what it computes
LABELS = ("scenario", "scenarios", "overrides")


def resolved(sc: Scenario) -> dict[str, Any]:
    """Every key's SI value, plus the keys whose value follows another key unless the
    scenario gives it (``reference.offset`` follows ``plant.initial.position``,
    ``controller.*.u_max`` follows ``plant.servo.max_speed``): a sweep of the
    followed key changes them only when they are not given."""
    given = sorted(k for k in sc.raw if k == "reference.offset" or k.endswith(".u_max"))
    return {"values": {k: sc.values[k] for k in sorted(sc.values)}, "given": given,
            "netlist": sc.circuit.netlist}


def identity(spec: dict, bases: list[Scenario]) -> dict[str, Any]:
    """The compared part of a study: its spec without :data:`LABELS`, and the
    resolved base scenario(s)."""
    ident = {k: v for k, v in spec.items() if k not in LABELS}
    ident["base"] = [resolved(b) for b in bases]
    return json.loads(json.dumps(ident))


def digest(ident: dict) -> str:
    """SHA-256 of the canonical JSON of an identity (sorted keys, exact floats)."""
    text = json.dumps(ident, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def differences(old: dict, new: dict, limit: int = 6) -> list[str]:
    """Human-readable differences between two identities (first ``limit``)."""
    out: list[str] = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if a == b:
            continue
        if k == "base" and isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b)):
                xv, yv = x.get("values", {}), y.get("values", {})
                where = f"scenario {i + 1}: " if len(a) > 1 else "scenario: "
                for key in sorted(set(xv) | set(yv)):
                    if xv.get(key) != yv.get(key):
                        out.append(f"{where}{key} = {xv.get(key)!r} stored, {yv.get(key)!r} now")
                if x.get("netlist") != y.get("netlist"):
                    out.append(f"{where}circuit {_netdiff(x.get('netlist'), y.get('netlist'))}")
                if x.get("given") != y.get("given"):
                    out.append(f"scenario: keys given {x.get('given')} stored, "
                               f"{y.get('given')} now")
        else:
            out.append(f"{k} = {_short(a)} stored, {_short(b)} now")
    return out[:limit] + ([f"... {len(out) - limit} more"] if len(out) > limit else [])


def _netdiff(a: Any, b: Any) -> str:
    """The first netlist line that differs (the circuit file was edited)."""
    la, lb = str(a or "").splitlines(), str(b or "").splitlines()
    for x, y in zip(la + [""] * len(lb), lb + [""] * len(la)):
        if x != y:
            return f"netlist line {x!r} stored, {y!r} now"
    return "netlist differs"  # pragma: no cover - equal netlists do not get here


def _short(v: Any) -> str:
    s = json.dumps(v)
    return s if len(s) <= 80 else s[:77] + "..."
