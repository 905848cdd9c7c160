"""Command-line frictions a new user hits (issue 24, point 4): the option a hint
names, controller lists from the registry, shell-safe help examples, "did you
mean", a --set for a controller that is not run, units on printed objectives,
distinct scenario descriptions, the command unit in a summary."""

import shlex
import sys

import pytest

import ehalab
from ehalab.cli import build_parser, main
from ehalab.model.scenario import BUILTIN_CONTROLLERS, scenario_descriptions


def _help(*cmd):
    sub = build_parser()._subparsers._group_actions[0].choices
    p = sub[cmd[0]]
    for c in cmd[1:]:
        p = p._subparsers._group_actions[0].choices[c]
    return p.format_help()


@pytest.mark.parametrize("cmd", ["run", "sweep", "montecarlo", "tune"])
def test_every_controller_help_lists_the_registry(cmd):
    text = " ".join(_help(cmd).split())
    for c in BUILTIN_CONTROLLERS:
        assert c in text, f"{cmd} -c help lacks {c}"


def test_help_examples_survive_the_shell():
    """A help example with parentheses is quoted: shlex (POSIX shell rules) reads it as
    one word, as bash does."""
    text = " ".join(_help("montecarlo").split())
    ex = text[text.index("-d '"):].split("'")[1]
    assert shlex.split(f"ehalab montecarlo case3-sine -d '{ex}'")[-1] == ex
    assert "normal(1.5GPa,10%)" in ex


@pytest.mark.parametrize("argv, hint", [
    (["run", "case3-sin"], "did you mean 'case3-sine'"),
    (["run", "case3-sine", "-c", "afsm"], "did you mean 'afsmc'"),
    (["run", "case3-sine", "-c", "AFSMC"], "did you mean 'afsmc'"),
    (["run", "case1-step-100kg", "--set", "circuit=eha-acumulator"],
     "did you mean 'eha-accumulator'"),
    (["circuit", "check", "valve-cylindre"], "did you mean 'valve-cylinder'"),
    (["keys", "plant.pmp"], "did you mean"),
])
def test_did_you_mean(argv, hint, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert hint in err and len(err.strip().splitlines()) == 1


def test_set_for_another_controller_is_an_error(capsys):
    argv = ["run", "case3-sine", "-c", "afsmc", "--set", "controller.pid.kp=50rpm/mm"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "controller.pid.kp" in err and "afsmc" in err and "-c pid" in err
    assert "a controller.afsmc.* key" in err  # afsmc has no kp: no made-up key suggested
    assert main(["run", "case3-sine", "-c", "afsmc", "--set", "controller.asmc.lambda=5"]) == 2
    assert "set controller.afsmc.lambda or run -c asmc" in capsys.readouterr().err
    assert main(["linearize", "case1-step-100kg", "-c", "afsmc", "--set",
                 "controller.pid.kp=1rpm/mm"]) == 2
    # the scenario's own controller counts when -c is not given (case3-sine: afsmc)
    assert main(["run", "case3-sine", "--set", "controller.pid.kp=50rpm/mm"]) == 2
    capsys.readouterr()
    # the controller that runs, and non-controller keys, are fine
    assert main(["run", "case1-step-100kg", "-c", "pid", "--set", "controller.pid.kp=50rpm/mm",
                 "--set", "sim.duration=0.2s"]) == 0
    # the studies too
    assert main(["sweep", "case3-sine", "-c", "afsmc", "--vary",
                 "controller.pid.kp=10rpm/mm,20rpm/mm", "--executor", "serial"]) == 2
    assert "--vary controller.pid.kp" in capsys.readouterr().err


def test_scenario_descriptions_are_distinct():
    d = scenario_descriptions()
    assert len(set(d.values())) == len(d), [n for n in d if list(d.values()).count(d[n]) > 1]


def test_valve_summary_uses_the_spool_command_unit():
    res = ehalab.simulate("valve-cylinder-step", "pid", overrides={"sim.duration": "0.5 s"})
    text = str(res.summary())
    assert "TV(u)" in text and "rpm" not in text
    pump = ehalab.simulate("case1-step-100kg", "pid", overrides={"sim.duration": "0.5 s"})
    assert "TV(u) = " in str(pump.summary()) and " rpm" in str(pump.summary())


def test_objective_text_has_its_unit():
    from ehalab.studies import METRIC_UNITS, objective_text

    assert objective_text("itae", 0.5) == f"itae = 0.5 {METRIC_UNITS['itae']}"
    assert objective_text("solver_steps", 12.0) == "solver_steps = 12"  # a count: no unit


def test_run_plot_hint_names_plot_option(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["run", "case1-step-100kg", "--plot"]) == 2
    out = capsys.readouterr()
    assert "--plot FIG.png" in out.err and "-o FIG" not in out.err
