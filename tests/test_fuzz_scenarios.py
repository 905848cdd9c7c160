"""Property-based fuzzing (Hypothesis) of scenario loading, quantity strings and
``--set`` values (issue 11): every input ends in a result or a clear
``ScenarioError`` / usage error within a time bound, never another exception,
never a hang; and a scenario written with ``to_toml`` reads back to itself."""

from __future__ import annotations

import math
import string
import sys
import time

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import ehalab  # noqa: E402
from ehalab.cli import main  # noqa: E402
from ehalab.model.scenario import ScenarioError, schema  # noqa: E402
from ehalab.model.units import UnitError, to_si  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SC = "case1-step-100kg"
BOUND_S = 10.0  # per example: a hang bound on a loaded machine, not a speed claim
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))

KEYS = sorted(schema())
UNITS = ["m", "mm", "kg", "g", "N", "kN", "Pa", "bar", "GPa", "s", "ms", "Hz", "rpm", "rev",
         "rad", "deg", "cc", "L", "min", "cm", "um", "J", "W", "K", "degC", "percent", "foo"]
OPS = ["*", "/", "**", "^", " ", "(", ")", "+", "-", "**-", "e", "."]


def _unit_text():
    atom = st.sampled_from(UNITS)
    glue = st.sampled_from(OPS)
    digits = st.integers(-10**12, 10**12).map(str)
    return st.lists(st.one_of(atom, glue, digits), min_size=0, max_size=12).map("".join)


def quantity_strings():
    number = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                       st.integers(-10**30, 10**30).map(str), st.sampled_from(["", "-", ".5", "1e"]))
    return st.one_of(st.tuples(number, st.sampled_from(["", " "]), _unit_text()).map("".join),
                     st.text(alphabet=string.printable, max_size=40))


def values():
    leaf = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**400, 10**400),
        st.booleans(), st.none(), quantity_strings(), st.text(max_size=20),
        st.floats(width=32).map(np.float32), st.integers(-2**62, 2**62).map(np.int64),
        st.floats().map(np.array))
    return st.one_of(leaf, st.lists(leaf, max_size=5), st.lists(leaf, max_size=3).map(tuple),
                     st.dictionaries(st.text(max_size=5), leaf, max_size=2))


def keys():
    return st.one_of(st.sampled_from(KEYS), st.text(max_size=20),
                     st.sampled_from(KEYS).map(lambda k: k.upper()),
                     st.sampled_from(KEYS).map(lambda k: k + ".x"))


def _bounded(fn, *args):
    t0 = time.perf_counter()
    try:
        return fn(*args)
    finally:
        assert time.perf_counter() - t0 < BOUND_S


@FUZZ
@given(quantity_strings(), st.sampled_from(["m", "kg", "Pa", "m**3/rev", "rad/s", "rad", "Hz",
                                            "", "N*s/m", "m**3/(s*Pa)"]))
def test_to_si_float_or_unit_error(text, unit):
    try:
        x = _bounded(to_si, text, unit, "k")
    except UnitError as exc:
        assert str(exc).startswith("k")
    else:
        assert isinstance(x, float)


@FUZZ
@given(st.dictionaries(keys(), values(), max_size=6))
def test_scenario_dicts_load_or_scenario_error(data):
    try:
        sc = _bounded(ehalab.load_scenario, data)
    except ScenarioError as exc:
        assert str(exc)
    else:
        for k, v in sc.values.items():
            if isinstance(v, float):
                assert math.isfinite(v), k


@FUZZ
@given(st.lists(st.one_of(
    st.tuples(keys(), quantity_strings()).map(lambda kv: f"{kv[0]}={kv[1]}"),
    st.text(max_size=30)), max_size=4))
def test_set_values_load_or_scenario_error(items):
    try:
        _bounded(ehalab.load_scenario, SC, items)
    except ScenarioError as exc:
        assert str(exc)


@FUZZ
@given(st.text(max_size=300))
def test_toml_text_loads_or_scenario_error(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("fuzz") / "s.toml"
    p.write_text(text, encoding="utf-8")
    try:
        _bounded(ehalab.load_scenario, p)
    except ScenarioError as exc:
        assert str(exc)


def _toml_lines():
    line = st.tuples(st.sampled_from(KEYS), quantity_strings()).map(
        lambda kv: f'{kv[0]} = "{kv[1].replace(chr(92), "").replace(chr(34), "")}"')
    return st.lists(st.one_of(line, st.sampled_from(["[plant]", "[sim]", '"plant.load.mass" = 1',
                                                      "load.mass = 2", "\ufeff"])), max_size=8)


@FUZZ
@given(_toml_lines())
def test_toml_documents_load_or_scenario_error(tmp_path_factory, lines):
    p = tmp_path_factory.mktemp("fuzz") / "s.toml"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    try:
        _bounded(ehalab.load_scenario, p)
    except ScenarioError as exc:
        assert str(exc)


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.tuples(keys(), quantity_strings()).map(lambda kv: f"{kv[0]}={kv[1]}"))
def test_cli_run_with_any_set_ends_cleanly(capsys, item):
    """A run with any --set value: exit 0 or a one-line error (exit 2), no traceback.
    The duration is forced short afterwards (a later --set wins)."""
    try:
        rc = _bounded(main, ["run", SC, "-s", item, "-s", "sim.duration=0.02 s",
                             "-s", "sim.sample_time=10 ms", "-s", "sim.solver=extrapolation"])
    except SystemExit as exc:  # argparse's usage error (an item that looks like an option)
        rc = exc.code
        assert rc == 2 and "usage:" in capsys.readouterr().err
        return
    out, err = capsys.readouterr()
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in out + err
    if rc == 2:
        assert err.startswith("ehalab: error:"), err


# ---------------------------------------------------------------------------
# to_toml round trip (class 16)
# ---------------------------------------------------------------------------
TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=30)


@FUZZ
@given(name=TEXT, description=TEXT, mass=st.floats(1e-3, 1e6),
       times=st.lists(st.floats(0, 1e3), min_size=1, max_size=8, unique=True),
       unit=st.sampled_from(["", " kg", " g"]))
def test_to_toml_round_trip(name, description, mass, times, unit):
    times = sorted(times)
    raw = {"name": name, "description": description, "reference.kind": "steps",
           "reference.times": times, "reference.values": [0.01] * len(times),
           "plant.load.mass": f"{mass!r}{unit}" if unit else mass}
    try:
        sc = ehalab.load_scenario(raw)
    except ScenarioError:  # e.g. a mass in grams below the minimum: not this property
        return
    text = sc.to_toml()
    assert tomllib.loads(text) == sc.raw
    again = ehalab.load_scenario(tomllib.loads(text))
    assert again.values == sc.values
