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
_FROM_SRC = importlib.util.find_spec("ehalab") is None
if _FROM_SRC:
    sys.path.insert(0, str(SRC))


def subprocess_env() -> dict:
    """Environment for running ``python -m ehalab`` in a subprocess."""
    env = dict(os.environ)
    if _FROM_SRC:
        env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")])
    return env
