"""Property-based fuzzing of study specifications (Hypothesis): every
``--vary`` / ``--dist`` / ``--param`` text, every option value and every small
study ends in a result or a clear ``ScenarioError`` within a time bound (the
Hypothesis deadline) - never another exception, never a hang, never a design
materialised before its size is checked."""

import math

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import ehalab
from ehalab import studies
from ehalab.model.scenario import schema

KEYS = [k for k, v in schema().items() if v.kind in ("float", "int", "str")]
KEYS += ["reference.values[0]", "reference.values[ 01 ]", "reference.times[7]", "load.values",
         "plant.load.mas", "", "=", "plant..mass", "reference.values[-1]", "x" * 300]
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(2**70), 2**70).map(str),
    st.sampled_from(["80kg", "1.5 GPa", "10%", "-3", "1e400", "nan", "inf", "0x10", "1_000",
                     "2**63", "1 m", "24 cc/rev", "1000 rpm", "90 deg", "kg", "", " ", "(",
                     "1e-320", "9223372036854775808", "1e12", "inf%", "nan%", "1e400%",
                     "-1e308", "1.7e308"]),
    st.text(max_size=12),
)
COUNTS = st.one_of(st.integers(-5, 10**14).map(str), st.sampled_from(["1.5", "x", "", "1e3"]))


def _rhs():
    sep = st.sampled_from([":", ",", "(", ")", ":log", ""])
    ranges = st.tuples(NUMBERS, NUMBERS, COUNTS, st.sampled_from(["", ":log", ":lin", ":"])) \
        .map(lambda t: f"{t[0]}:{t[1]}:{t[2]}{t[3]}")
    lists = st.lists(NUMBERS, min_size=0, max_size=5).map(",".join)
    dists = st.tuples(st.sampled_from(["normal", "uniform", "loguniform", "gauss", ""]),
                      st.lists(NUMBERS, max_size=3)).map(lambda t: f"{t[0]}({','.join(t[1])})")
    junk = st.lists(st.one_of(NUMBERS, sep), max_size=6).map("".join)
    return st.one_of(ranges, lists, dists, junk)


SPECS = st.tuples(st.sampled_from(KEYS), st.sampled_from(["=", " = ", "", "=="]), _rhs()) \
    .map("".join)
FUZZ = settings(max_examples=300, deadline=2000, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def _outcome(fn, *a, **kw):
    try:
        return fn(*a, **kw)
    except ehalab.ScenarioError as exc:
        msg = str(exc)
        assert msg and "Traceback" not in msg
        return exc


@FUZZ
@given(SPECS)
@example("sensor.seed=9223372036854775807")
@example("plant.load.mass=1:2:100000000000000")
def test_vary_specs(spec):
    ax = _outcome(studies.parse_vary, spec)
    if isinstance(ax, studies.Axis):
        assert 1 <= len(ax.values) <= studies.MAX_RUNS
        assert ax.key == studies._spec.canonical_key(ax.key)
        k = studies._spec.key_info(ax.key)
        for v in (ax.values[0], ax.values[-1]):
            if k.kind == "int":
                assert isinstance(v, int) and abs(v) < 2**63
            elif k.kind != "str":
                assert isinstance(v, float) and math.isfinite(v)


@FUZZ
@given(SPECS)
@example("plant.load.mass=normal(100kg,inf%)")
@example("plant.load.mass=uniform(-1.7e308,1.7e308)")
def test_dist_specs(spec):
    d = _outcome(studies.parse_dist, spec)
    if isinstance(d, studies.Dist):
        assert math.isfinite(d.a) and math.isfinite(d.b)
        assert d.b >= 0 if d.kind == "normal" else d.a < d.b


@FUZZ
@given(SPECS)
def test_param_specs(spec):
    p = _outcome(studies.parse_param, spec)
    if isinstance(p, studies.TuneParam) and p.kind != "str":
        assert p.lo < p.hi


OPTION = st.one_of(st.none(), st.integers(-3, 10**12), st.floats(allow_nan=True),
                   st.booleans(), st.sampled_from(["3", [1], 2.5]))


@settings(max_examples=60, deadline=10000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(axes=st.lists(st.sampled_from(["plant.load.mass=80kg:160kg:2", "sim.solver=rk4",
                                      "plant.load.mass=90kg", "reference.offset=1mm,2mm",
                                      "plant.fluid.bulk_modulus=1GPa:2GPa:20000000",
                                      "sensor.seed=1,9223372036854775807",
                                      "sim.max_steps=1,1000000"]), max_size=3),
       t_start=OPTION, batch=OPTION)
def test_small_sweeps_end_in_a_result_or_a_clear_error(axes, t_start, batch):
    res = _outcome(studies.sweep, "case1-step-100kg", "pid", axes,
                   overrides={"sim.duration": "0.05 s"}, executor="serial", progress=False,
                   t_start=t_start, batch_size=batch)
    if isinstance(res, studies.StudyResult):
        assert len(res.df) == res.new_runs >= 1
        assert set(res.df["status"]) <= {"ok", "failed", "invalid"}


@settings(max_examples=60, deadline=10000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(runs=OPTION, seed=OPTION, dists=st.lists(SPECS, max_size=2))
def test_small_montecarlos_end_in_a_result_or_a_clear_error(runs, seed, dists):
    if isinstance(runs, int) and not isinstance(runs, bool) and 1 <= runs:
        runs = min(runs, 3) if runs <= studies.MAX_RUNS else runs  # keep the runs few
    res = _outcome(studies.montecarlo, "case1-step-100kg", "pid", runs, dists,
                   seed=seed, overrides={"sim.duration": "0.05 s"}, executor="serial",
                   progress=False)
    if isinstance(res, studies.StudyResult):
        assert len(res.df) == runs


@pytest.mark.parametrize("trials,samples", [(0, 0), (-5, 0), (3, -3), (True, 0), (2.5, 0),
                                            (10**12, 0), (1, 10**9)])
def test_tune_counts(trials, samples):
    with pytest.raises(ehalab.ScenarioError):
        studies.tune("case1-step-100kg", "pid", ["controller.pid.kp=1:2"], trials=trials,
                     samples=samples, dists=["plant.load.mass=uniform(80kg,90kg)"],
                     progress=False)
