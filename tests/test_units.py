"""Unit strings: the remembered "number unit" factors give exactly what pint's
full path gives, whatever the state of the cache, and bad strings still get
pint's error messages."""

from __future__ import annotations

import json

import pytest

from ehalab.model import units
from ehalab.model.units import UnitError, registry, to_si

CASES = [("24 cc/rev", "m**3/rad"), ("0.43 rpm/mm", "rad/s/m"), ("0.06 rpm/(mm/s)", "rad/s/(m/s)"),
         ("1.5 GPa", "Pa"), ("-3e-2 mm", "m"), ("2.5 cm**2", "m**2"), ("1000 N*s/m", "N*s/m"),
         ("10 ms", "s"), ("5 mm/s**2", "m/s**2"), ("70 bar", "Pa"), ("1 L/min", "m**3/s"),
         ("3 1/s", "Hz"), ("1e3 rpm", "rad/s"), (".5 kN", "N")]


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    units._factors.cache_clear()
    yield tmp_path / "ehalab" / "unit-factors.json"
    units._factors.cache_clear()


@pytest.mark.parametrize(("text", "unit"), CASES)
def test_same_as_pint_first_and_remembered(fresh_cache, text, unit):
    expected = registry().Quantity(text).to(unit).magnitude
    first = to_si(text, unit)
    units._factors.cache_clear()  # a new process: the factor now comes from the file
    again = to_si(text, unit)
    assert first == again == pytest.approx(expected, rel=1e-14)


def test_cache_file_is_keyed_by_pint_and_ignored_when_stale(fresh_cache):
    assert to_si("24 mm", "m") == pytest.approx(0.024, rel=1e-15)
    d = json.loads(fresh_cache.read_text())
    assert d["factors"]["mm|m"] == pytest.approx(1e-3, rel=1e-15)
    d["tag"] = "another pint"
    d["factors"]["mm|m"] = 7.0  # a stale file must not be used
    fresh_cache.write_text(json.dumps(d))
    units._factors.cache_clear()
    assert to_si("24 mm", "m") == pytest.approx(0.024, rel=1e-15)
    fresh_cache.write_text("{not json")  # a damaged file neither
    units._factors.cache_clear()
    assert to_si("2 mm", "m") == pytest.approx(0.002, rel=1e-15)


@pytest.mark.parametrize(("text", "unit", "match"), [
    ("24 cc", "m**3/rad", "expected an angle"), ("10 rpm", "Hz", "expected no angle"),
    ("3 kg", "m", "has units of"), ("3 furlongz", "m", "cannot read it")])
def test_bad_strings_keep_their_messages(fresh_cache, text, unit, match):
    for _ in range(2):  # nothing wrong is remembered
        with pytest.raises(UnitError, match=match):
            to_si(text, unit, "plant.x")
    if fresh_cache.exists():
        assert not any(k.startswith(text.split()[1]) for k in
                       json.loads(fresh_cache.read_text())["factors"])


def test_unwritable_cache_still_converts(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))  # a file where a directory should be
    units._factors.cache_clear()
    try:
        assert to_si("3 bar", "Pa") == pytest.approx(3e5, rel=1e-15)
    finally:
        units._factors.cache_clear()


@pytest.mark.parametrize(("text", "unit"), [("1 degC*m", "m"), ("1 degC/s", "Hz"), ("2 degC**2", ""),
                                            ("1 degF*kg", "kg")])
def test_offset_unit_in_a_product_is_a_unit_error(text, unit):
    # pint refuses offset units (degC, degF) in products and powers with its own
    # error types; they must end as the key's UnitError like every other bad unit
    with pytest.raises(UnitError, match=r"^plant\.x = .*offset unit"):
        to_si(text, unit, "plant.x")
    assert to_si("1 degC", "K") == pytest.approx(274.15)
