"""Reliability round 3 (issue 23): what a second hostile audit broke. Each test
names the item of the issue it locks in and failed on the code before the fix
(main e13505e).

Known truths used: the circuit file's own text (a rewired pump is another
circuit), the study's digest stored beside its parts, the XML 1.0 character
set, the reserved result columns of the C loop (``EHA_SIM_COLUMNS``)."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
import zipfile
from importlib import resources
from pathlib import Path

import pytest

import ehalab
from ehalab import studies
from ehalab.circuit import CircuitError, load_circuit
from ehalab.cli import main

SHORT = {"sim.duration": "0.1 s"}
PAPER = Path(str(resources.files("ehalab") / "circuits" / "eha-paper.toml")).read_text()


def cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return rc, out, err


def _circuit(tmp_path, text=PAPER, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _scenario(tmp_path, circuit="c.toml"):
    sc = tmp_path / "s.toml"
    sc.write_text(f'name = "s"\ncircuit = "{circuit}"\n[plant.load]\nmass = "100 kg"\n')
    return sc


# ---------------------------------------------------------------------------
# 1. a study's identity covers the circuit, not only the scenario's text
# ---------------------------------------------------------------------------
def test_resume_after_rewiring_the_circuit_is_refused(tmp_path):
    circ = _circuit(tmp_path)
    sc = _scenario(tmp_path)
    out = tmp_path / "r.parquet"
    kw = dict(overrides=SHORT, executor="serial", progress=False, output=out)
    studies.sweep(sc, "pid", ["plant.load.mass=80kg,120kg"], **kw)
    # the same file, the pump's ports swapped: every value the same, another circuit
    circ.write_text(PAPER.replace('[components.pump]\ntype = "pump"\na = "A"\nb = "B"',
                                  '[components.pump]\ntype = "pump"\na = "B"\nb = "A"'))
    assert load_circuit(circ).netlist != load_circuit("eha-paper").netlist
    with pytest.raises(ValueError, match=r"different study.*circuit"):
        studies.sweep(sc, "pid", ["plant.load.mass=80kg,120kg"], resume=True, **kw)
    # the same netlist under another path is the same study
    circ.write_text(PAPER)
    r = studies.sweep(sc, "pid", ["plant.load.mass=80kg,120kg"], resume=True, **kw)
    assert r.new_runs == 0


# ---------------------------------------------------------------------------
# 2. a part belongs to its study
# ---------------------------------------------------------------------------
def test_a_part_copied_from_another_study_is_refused(tmp_path):
    kw = dict(overrides=SHORT, executor="serial", progress=False, batch_size=1)
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=a, **kw)
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=90kg,130kg"], output=b, **kw)
    # b's run 1 replaced by a's run 1: a valid part, name and digest intact, of another study
    (pb1,) = [p for p in b.glob("part-0000000001-*.parquet")]
    (pa1,) = [p for p in a.glob("part-0000000001-*.parquet")]
    pb1.unlink()
    shutil.copy(pa1, b / pa1.name)
    with pytest.raises(studies.CorruptPartError, match=r"another study"):
        studies.read_results(b)
    with pytest.raises(studies.CorruptPartError, match=r"another study"):
        studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=90kg,130kg"], output=b,
                      resume=True, **kw)


# ---------------------------------------------------------------------------
# 3. [outputs] aliases may not take the loop's own column names
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("col", ["t", "u", "u_raw", "x_ref", "f_ext", "saturated", "s",
                                 "x_meas", "dx_ref"])
def test_reserved_output_alias_refused(tmp_path, col):
    p = _circuit(tmp_path, PAPER.replace('q_pump = "pump.q"', f'{col} = "pump.q"'))
    with pytest.raises(CircuitError, match=rf"outputs\.{col}.*reserved"):
        load_circuit(p)


def test_measured_aliases_still_allowed():
    cols = load_circuit("eha-paper").columns
    assert cols[:9] == ["t", "x_ref", "x", "v", "p1", "p2", "omega", "u", "f_ext"]


# ---------------------------------------------------------------------------
# 4. one circuit key, one spelling
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("defaults", [
    '"cylinder.stroke" = "200 mm"\n[defaults.cylinder]\nstroke = "100 mm"\n',
    '"cylinder.stroke" = "200 mm"\n"plant.cylinder.stroke" = "100 mm"\n',
    'cylinder.stroke = "200 mm"\n[defaults.plant.cylinder]\nstroke = "100 mm"\n',
])
def test_circuit_defaults_in_two_spellings_refused(tmp_path, defaults):
    p = _circuit(tmp_path, PAPER + "\n[defaults]\n" + defaults)
    with pytest.raises(CircuitError, match=r"cylinder\.stroke.*twice"):
        load_circuit(p)


def test_circuit_defaults_one_spelling_applies(tmp_path):
    p = _circuit(tmp_path, PAPER + '\n[defaults]\n"plant.cylinder.stroke" = "150 mm"\n')
    c = load_circuit(p)
    (row,) = [q for q in c.params if q[0] == "cylinder.stroke"]
    assert row[2] == pytest.approx(0.150)


# ---------------------------------------------------------------------------
# 5. an exported FMU's modelDescription is XML whatever the names hold
# ---------------------------------------------------------------------------
def test_fmu_model_description_valid_with_control_characters(tmp_path):
    from ehalab import fmi

    sc = tmp_path / "s.toml"
    sc.write_text('name = "a\\u0001b\\u001bc"\ndescription = "x\\u0007y"\n')
    out = tmp_path / "p.fmu"
    fmi.export_plant(out, scenario=sc)
    with zipfile.ZipFile(out) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert "\x01" not in root.get("description") and "\\x01" in root.get("description")
    fmpy = pytest.importorskip("fmpy")
    fmpy.read_model_description(str(out))
