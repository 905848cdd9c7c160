"""Make ``src/`` importable when the package is not installed (development
runs set EHALAB_CORE_LIB to a CMake-built core), and give subprocesses the
same view."""

import importlib.util
import os
import signal
import sys
from pathlib import Path

# A test run started in the background of a non-interactive shell inherits SIGINT ignored,
# and so would every subprocess it starts: the Ctrl-C tests would then wait forever. Give
# this process Python's own handler, so that the children start with the default, as they
# do under an interactive shell or CI.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

SRC = Path(__file__).resolve().parents[1] / "src"
_SPEC = importlib.util.find_spec("ehalab")
# from src/: not installed, or found through PYTHONPATH=src (a relative entry, which a
# subprocess or a notebook kernel started in another folder would not resolve)
_FROM_SRC = _SPEC is None or SRC in Path(_SPEC.origin).resolve().parents
if _SPEC is None:
    sys.path.insert(0, str(SRC))
if _FROM_SRC:  # every subprocess and notebook kernel imports these same sources
    os.environ["PYTHONPATH"] = os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])
# the README's development command gives the core and the FMU binaries relative to the
# checkout: a subprocess started in a test's folder finds them only as absolute paths
for _var in ("EHALAB_CORE_LIB", "EHALAB_FMU_BIN_DIR"):
    if os.environ.get(_var):
        os.environ[_var] = str(Path(os.environ[_var]).resolve())


def subprocess_env() -> dict:
    """Environment for running ``python -m ehalab`` in a subprocess."""
    return dict(os.environ)


# The modules that cost the most CPU, most expensive first (CPU of each module's tests,
# their subprocesses included, in one full `-n auto` run on the 2-core machine, 2026-12-22,
# load average 1-4; docs/architecture.md, "The test suite's time"). `pytest -n auto --dist
# loadscope` hands whole modules to the workers in collection order: these go first and
# the cheap ones fill in behind them, so no worker is left alone with a long module at the
# end (longest-processing-time-first scheduling). A module missing from the list runs after
# them in its usual order.
HEAVY_FIRST = [
    "test_accuracy.py",             # 126 s (40 cases x 3 solvers and their references)
    "test_reproduction.py",         # 35 s (one `ehalab reproduce`, ranges included)
    "test_studies_reliability.py",  # 34 s
    "test_bench.py",                # 24 s (one bench --quick league)
    "test_notebooks.py",            # 23 s
    "test_studio_browser.py",       # 22 s, Chromium's included
    "test_studies.py",              # 21 s
    "test_fit.py",                  # 19 s
    "test_fmi.py",                  # 18 s (fmpy compiles 2 x 4.5 s at Debug)
    "test_studio_api.py",           # 18 s
    "test_faults.py",               # 17 s
    "test_reliability_round3.py",   # 16 s
    "test_circuits.py", "test_solvers.py", "test_studio_abuse.py", "test_everyday.py",
    "test_margins.py", "test_circuit_drawing.py", "test_docs_index.py", "test_studies_fuzz.py",
]


def pytest_configure(config):
    """Keep the collection order set below under xdist (its own reorder sorts modules by
    their number of tests)."""
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    """Run the :data:`HEAVY_FIRST` modules first, each module's tests in their own order."""
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}
    first = {}
    for i, item in enumerate(items):
        first.setdefault(item.path, i)
    items.sort(key=lambda it: (rank.get(it.path.name, len(rank)), first[it.path]))
