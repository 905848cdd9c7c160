"""Everyday use (issue 13): the scenario-fitting summary, looking at a run,
run files with units, clear errors from a user's controller, the small
command-line conveniences and the optional-dependency messages."""

import json
import math
import sys
import types

import numpy as np
import pandas as pd
import pytest

import ehalab
from ehalab.analysis import metrics
from ehalab.cli import main

SHORT = {"sim.duration": "4 s"}


# ---------------------------------------------------------------------------
# 3. summaries that fit the scenario
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def step_run():
    return ehalab.simulate("case1-step-100kg", "pid", overrides={"sim.duration": "20 s"})


def test_step_summary_is_the_step_response(step_run):
    s = step_run.summary()
    assert s.kind == "step"
    v = s.values()
    d = step_run.data
    si = metrics.step_info(d["t"], d["x"], 0.0, 0.01, 0.05)
    assert v["overshoot"] == pytest.approx(si.overshoot)
    assert v["settling_time"] == pytest.approx(si.settling_time)
    assert v["steady_state_error"] == pytest.approx(si.steady_state_error)
    # the overshoot is that of the response: the peak above 50 mm over the 40 mm step
    assert v["overshoot"] == pytest.approx((d["x"].max() - 0.05) / 0.04 * 100)
    text = str(s)
    assert "overshoot = " in text and " %" in text and "settling time (2 %) = " in text
    assert "max|e|" not in text  # the step itself, 40 mm, is no tracking error


def test_multistep_summary_lists_every_step():
    r = ehalab.simulate("case2-multistep", "afsmc")
    s = r.summary()
    assert [st["x_final"] for st in s.steps] == pytest.approx([0.05, 0.03, 0.06])
    assert s.values()["overshoot"] == pytest.approx(max(st["overshoot"] for st in s.steps))


def test_sine_summary_is_steady_tracking():
    r = ehalab.simulate("case3-sine", "afsmc")
    v = r.summary().values()
    m = r.t >= 10.0  # one period after the start, and half the 20 s run
    e = r["x_ref"] - r["x"]
    assert v["t_steady"] == 10.0
    assert v["max_abs_error_steady"] == pytest.approx(np.max(np.abs(e[m])))
    assert v["max_abs_error_steady"] < 1e-3  # the paper: within 1 mm after the transient
    assert v["rmse_steady"] <= v["max_abs_error_steady"]


def test_openloop_summary_is_speeds_and_pressures():
    r = ehalab.simulate("openloop-speed-profile")
    s = r.summary()
    assert s.kind == "openloop"
    v = s.values()
    sc = r.scenario
    ap = math.pi / 4 * sc["plant.cylinder.piston_diameter"] ** 2
    # +-100 rpm: the piston's plateau speed is eta_v D n / A_p (docs/model.md)
    v_pump = 0.95 * 24e-6 * 100 / 60 / ap
    assert v["v_max_extend"] >= 0.99 * v_pump
    assert v["p1_max"] >= 1000 / ap  # at least the static load pressure
    text = str(s)
    assert "mm/s" in text and "bar" in text and "IAE" not in text and "RMSE" not in text


def test_run_without_output_says_series_dropped(capsys):
    assert main(["run", "case1-step-100kg", "--set", "sim.duration=2s"]) == 0
    out = capsys.readouterr().out
    assert "not kept" in out and "-o run.csv" in out and "overshoot" in out


# ---------------------------------------------------------------------------
# 2. looking at a run
# ---------------------------------------------------------------------------
def _labels(fig):
    return [ax.get_ylabel() for ax in fig.axes], [ax.get_xlabel() for ax in fig.axes]


def test_result_plot_returns_the_figure_with_units(step_run, tmp_path):
    fig = step_run.plot()
    ylabels, xlabels = _labels(fig)
    assert len(fig.axes) == 4
    assert all("[" in y and "]" in y for y in ylabels)
    assert ylabels[0] == "position [mm]" and "[rpm]" in ylabels[2] and "[bar]" in ylabels[3]
    assert xlabels[-1] == "time t [s]"
    # the drawn data are the run's, in display units
    line = fig.axes[0].lines[1]
    np.testing.assert_allclose(line.get_ydata(), step_run["x"] * 1e3)
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(),
                               (step_run["x_ref"] - step_run["x"]) * 1e3)
    out = step_run.plot(["x", "p1"], path=tmp_path / "f.svg")
    assert len(out.axes) == 2 and (tmp_path / "f.svg").stat().st_size > 10_000
    with pytest.raises(ValueError, match="not a column"):
        step_run.plot(["nonsense"])


@pytest.mark.parametrize("ext", ["csv", "parquet"])
def test_plot_command_from_a_run_file(tmp_path, capsys, ext):
    run = tmp_path / f"run.{ext}"
    assert main(["run", "case3-sine", "--set", "sim.duration=2s", "-o", str(run)]) == 0
    fig = tmp_path / "fig.png"
    assert main(["plot", str(run), "--signals", "x,p1,u", "-o", str(fig)]) == 0
    from matplotlib.image import imread

    img = imread(fig)
    assert fig.stat().st_size > 20_000
    assert img.shape[0] > 600  # three panels at 150 dpi
    assert np.std(img[..., :3]) > 0.05


def test_plot_errors(tmp_path, capsys, monkeypatch):
    run = tmp_path / "run.csv"
    ehalab.simulate("case3-sine", overrides={"sim.duration": "1 s"}).save(run)
    assert main(["plot", str(run), "-o", str(tmp_path / "f.jpg")]) == 2
    assert ".png" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "f.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["plot", str(run)]) == 2
    assert "-o FIG.png" in capsys.readouterr().err
    # run --plot names its own option (run's -o is the data file), before any run
    assert main(["run", "case1-step-100kg", "--plot"]) == 2
    err = capsys.readouterr()
    assert "--plot FIG.png" in err.err and "samples computed" not in err.out


def test_run_plot_to_file(tmp_path, capsys):
    fig = tmp_path / "r.pdf"
    assert main(["run", "case1-step-100kg", "--set", "sim.duration=1s", "--plot", str(fig)]) == 0
    assert fig.read_bytes()[:4] == b"%PDF"


# ---------------------------------------------------------------------------
# 6. run files carry their units
# ---------------------------------------------------------------------------
def test_every_result_column_has_a_unit():
    from ehalab.model.circuit import list_circuits, load_circuit
    from ehalab.model.columns import table

    for name in list_circuits():
        c = load_circuit(name)
        t = table(c)
        assert list(t) == c.columns
        # dimensionless only where it is: the saturation flag, and for a
        # circuit driven by a normalised command (the valve's spool) that
        # command and the spool position
        plain = ["saturated"] if c.command[0] else ["u", "saturated", "spool"]
        if name == "eha-drive":  # the pump's fill ratio and the drive's limit flags
            plain += ["fill_pump", "motor_i_lim", "motor_v_lim"]
        if name == "eha-accumulator":  # the accumulator's empty / full flags
            plain += ["accumulator_empty", "accumulator_full"]
        assert sorted(k for k, (u, _) in t.items() if not u) == sorted(plain), name
        assert all(doc for _, doc in t.values()), name
        for out, unit, _ in c.model.outputs:  # the circuit's own tables are the source
            assert t[out][0] == unit
    t = table("eha-paper")
    assert t["p1"][0] == "Pa" and t["omega"][0] == "rad/s" and t["u"][0] == "rad/s"


def test_csv_sidecar_and_parquet_metadata(tmp_path):
    r = ehalab.simulate("case3-sine", overrides={"sim.duration": "1 s"})
    r.save(tmp_path / "r.csv")
    side = json.loads((tmp_path / "r.csv-metadata.json").read_text())
    cols = {c["name"]: c["schema:unitText"] for c in side["tableSchema"]["columns"]}
    assert list(cols)[:9] == ["t", "x_ref", "x", "v", "p1", "p2", "omega", "u", "f_ext"]
    assert cols["x"] == "m" and cols["p1"] == "Pa" and cols["u"] == "rad/s"
    assert side["url"] == "r.csv"
    # the CSV itself stays plain numbers under one header row
    df = pd.read_csv(tmp_path / "r.csv")
    assert df["x"].dtype == float
    r.save(tmp_path / "r.parquet")
    import pyarrow.parquet as pq

    schema = pq.read_schema(tmp_path / "r.parquet")
    assert schema.field("p1").metadata[b"unit"] == b"Pa"
    assert json.loads(schema.metadata[b"ehalab"])["units"]["v"] == "m/s"
    from ehalab.sim.runfile import read_run

    for f in ("r.csv", "r.parquet"):
        data, units, title = read_run(tmp_path / f)
        np.testing.assert_array_equal(data["x"], r["x"]) if f.endswith("parquet") else \
            np.testing.assert_allclose(data["x"], r["x"], rtol=1e-9)
        assert units["f_ext"] == "N" and title == "case3-sine / afsmc"


def test_atomic_write_keeps_the_old_file(tmp_path):
    from ehalab.sim.runfile import atomic_write

    p = tmp_path / "a.txt"
    p.write_text("old")

    def broken(tmp):
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(p, broken)
    assert p.read_text() == "old" and list(tmp_path.iterdir()) == [p]


# ---------------------------------------------------------------------------
# 5. a user's controller: file and line in the message, --debug for the traceback
# ---------------------------------------------------------------------------
BAD = '''
class Bad:
    def reset(self):
        self.n = 0

    def step(self, t, m):
        self.n += 1
        if self.n > 3:
            return {}["missing"]
        return 0.0
'''


def test_controller_error_names_the_users_line(tmp_path, capsys):
    f = tmp_path / "bad.py"
    f.write_text(BAD)
    assert main(["run", "case3-sine", "-c", f"{f}:Bad", "--set", "sim.duration=1s"]) == 2
    err = capsys.readouterr().err
    assert f"{f}:9" in err and "in step()" in err and "KeyError" in err and "t = 0.03 s" in err
    with pytest.raises(ehalab.SimulationError) as ei:
        main(["run", "case3-sine", "-c", f"{f}:Bad", "--set", "sim.duration=1s", "--debug"])
    assert isinstance(ei.value.__cause__, KeyError)


def test_syntax_error_names_the_line(tmp_path, capsys):
    f = tmp_path / "broken.py"
    f.write_text("class C:\n    def step(self, t, m)\n        return 0\n")
    assert main(["run", "case3-sine", "-c", f"{f}:C", "--set", "sim.duration=1s"]) == 2
    assert f"{f}:2" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# 9. small things
# ---------------------------------------------------------------------------
def test_scenarios_show_prints_a_loadable_copy(tmp_path, capsys):
    assert main(["scenarios", "show", "case3-sine"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("#")  # with its comments
    f = tmp_path / "mine.toml"
    f.write_text(text)
    assert ehalab.load_scenario(f).values == ehalab.load_scenario("case3-sine").values
    assert main(["scenarios", "show", "case3-sin"]) == 2
    assert "did you mean 'case3-sine'" in capsys.readouterr().err


def test_keys_without_match_is_an_error(capsys):
    assert main(["keys", "nonexist"]) == 2
    assert "no scenario key starts with 'nonexist'" in capsys.readouterr().err
    assert main(["keys", "plant.pump"]) == 0


def test_set_one_list_entry():
    sc = ehalab.load_scenario("case2-multistep", ["reference.values[0]=60mm"])
    base = ehalab.load_scenario("case2-multistep")
    assert sc["reference.values"] == [0.06] + base["reference.values"][1:]
    with pytest.raises(ehalab.ScenarioError, match="has 3 entries"):
        ehalab.load_scenario("case2-multistep", ["reference.values[5]=60mm"])
    with pytest.raises(ehalab.ScenarioError, match="not a list-valued key"):
        ehalab.load_scenario("case2-multistep", ["plant.load.mass[0]=60kg"])


def test_example_command_lists_and_prints(capsys):
    assert main(["example"]) == 0
    assert "custom_controller" in capsys.readouterr().out
    assert main(["example", "custom_controller"]) == 0
    assert "class FeedforwardPI" in capsys.readouterr().out
    assert main(["example", "nothing"]) == 2


# ---------------------------------------------------------------------------
# 1. a missing optional package: one line naming the extra
# ---------------------------------------------------------------------------
def test_missing_optional_package_names_the_extra(monkeypatch, capsys):
    from ehalab import _optional

    with pytest.raises(_optional.MissingDependency, match=r'pip install "ehalab\[studies\]"'):
        monkeypatch.setitem(sys.modules, "optuna", None)
        _optional.require("optuna")

    def handler(a):
        raise ModuleNotFoundError("No module named 'fmpy'", name="fmpy")

    from ehalab import cli

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    ns = types.SimpleNamespace(func=handler)
    monkeypatch.setattr(parser, "parse_args", lambda argv: ns)
    assert cli.main(["scenarios"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and 'pip install "ehalab[fmi]"' in err


# ---------------------------------------------------------------------------
# 6. study output in the user's units, a scenario to reuse, readable report plots
# ---------------------------------------------------------------------------
def test_tune_prints_user_units_and_writes_the_best_scenario(tmp_path, capsys):
    best = tmp_path / "best.toml"
    rc = main(["tune", "case1-step-100kg", "case1-step-130kg", "-c", "pid",
               "-p", "controller.pid.kp=0.1rpm/mm:10rpm/mm:log", "--set", "sim.duration=1s",
               "-n", "4", "--executor", "serial", "--no-progress", "-o", str(tmp_path / "t"),
               "--write-scenario", str(best), "--report", str(tmp_path / "rep")])
    assert rc == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("best "))
    import re

    assert re.match(r"best itae = [\d.e+-]+ m\*s\*\*2 at ", line)  # the objective's unit
    assert re.search(r"itae = [\d.e+-]+ m\*s\*\*2\)", best.read_text())

    m = re.search(r"controller\.pid\.kp = ([\d.e+-]+) rpm/mm \(([\d.e+-]+) rad/s/m\)", line)
    assert m, line
    rpm_mm, si = float(m[1]), float(m[2])
    assert si == pytest.approx(rpm_mm * (2 * math.pi / 60) / 1e-3, rel=1e-5)
    assert 0.1 <= rpm_mm <= 10
    sc = ehalab.load_scenario(best)
    assert sc["controller.pid.kp"] == pytest.approx(si, rel=1e-5)
    assert sc.name == "case1-step-100kg-tuned" and sc["sim.duration"] == 1.0
    assert "rpm/mm" in best.read_text()
    page = (tmp_path / "rep" / "report.html").read_text()
    assert "case1-step-100kg, case1-step-130kg" in page  # the title names both scenarios
    assert "rpm/mm" in page and "<style>" in page and "new runs" in out


def test_report_histogram_of_a_constant_is_at_its_value(tmp_path):
    from ehalab import studies
    from ehalab.studies import _report

    r = studies.sweep("case1-step-100kg", "pid", ["plant.cylinder.leakage_resistance=1e13:1e15:3:log"],
                      overrides={"sim.duration": "1 s"}, executor="serial", progress=False)
    assert "plant.cylinder.leakage_resistance" in _report._log_keys(r)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    captured = []
    monkey = plt.Figure.savefig

    def keep(self, *a, **k):
        captured.append(self)
        return monkey(self, *a, **k)

    plt.Figure.savefig = keep
    try:
        _report.make_report(r, tmp_path)
    finally:
        plt.Figure.savefig = monkey
    hist = captured[0]
    ax = next(a for a in hist.axes if a.get_xlabel() == "max_abs_error")
    lo, hi = ax.get_xlim()
    assert lo > 0.03 and hi < 0.05  # around the 40 mm step, not around 0
    curves = captured[1]
    assert curves.axes[0].get_xscale() == "log"
    assert "[Pa s/m^3]" in curves.axes[0].get_xlabel()


def test_results_doc_lists_every_column():
    from pathlib import Path

    from ehalab.model.columns import markdown

    doc = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    assert doc.endswith(markdown())


def test_fmu_export_refuses_other_extensions_and_names_its_scenario(tmp_path):
    from ehalab.fmi import export as fmi

    with pytest.raises(ValueError, match=r"ends in \.fmu"):
        fmi.export_plant(tmp_path / "eha.zip")
    assert not (tmp_path / "eha.zip").exists()
    import zipfile

    p = fmi.export_plant(tmp_path / "eha.fmu")
    md = zipfile.ZipFile(p).read("modelDescription.xml").decode()
    assert "scenario 'defaults'" in md and "<dict>" not in md


def test_paper_plots_take_a_bare_result(step_run, tmp_path):
    from ehalab.paper import plots

    files = plots.position(step_run, tmp_path / "pos", formats=("png",))
    assert files[0].stat().st_size > 20_000
    files = plots.pressures(step_run.data, tmp_path / "p", formats=("svg",))
    assert files[0].read_text().count("<path") > 10


def test_extras_all_holds_every_user_extra_and_hints_name_real_extras():
    from pathlib import Path

    from ehalab._optional import EXTRAS
    from ehalab.model.scenario import tomllib  # tomllib, or tomli before Python 3.11

    meta = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    extras = meta["project"]["optional-dependencies"]
    base = set(meta["project"]["dependencies"])
    for name in ("fmi", "studies", "notebooks", "studio"):
        missing = set(extras[name]) - set(extras["all"]) - base
        assert not missing, (name, missing)
    for module, (_pkg, extra) in EXTRAS.items():
        assert extra in extras, (module, extra)
