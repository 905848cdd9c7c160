"""A study or bench stopped by SIGTERM says so in one line (issue 22, residual 3): the
process pool's manager thread (Python 3.11) raised ``InvalidStateError: CANCELLED`` when
it marked the futures the interrupt had cancelled as broken, and its traceback reached
stderr before the message."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import signal
import subprocess
import sys
import threading
import time

from conftest import subprocess_env
from ehalab.studies import _exec


def _stop_a_pool_with_cancelled_futures(quiet: bool) -> list:
    """The race made certain: a pool with pending futures cancelled, its worker killed,
    and its manager thread left time to mark them broken; the thread exceptions the
    hook in place at the start saw."""
    seen: list = []
    old = threading.excepthook
    threading.excepthook = lambda args: seen.append(args.exc_type)
    try:
        with _exec._quiet_broken_pool() if quiet else contextlib.nullcontext():
            ex = cf.ProcessPoolExecutor(max_workers=1)
            futs = [ex.submit(time.sleep, 5.0) for _ in range(5)]
            time.sleep(0.5)
            for f in futs:
                f.cancel()                  # the pending ones (2 are in the call queue)
            for p in list(ex._processes.values()):
                p.terminate()
            ex._executor_manager_thread.join(10)  # terminate_broken has run
            ex.shutdown(wait=True)
    finally:
        threading.excepthook = old
    return seen


def test_the_stopped_pool_raises_in_its_thread_and_the_hook_drops_it_only():
    assert cf.InvalidStateError in _stop_a_pool_with_cancelled_futures(False)   # the race
    assert _stop_a_pool_with_cancelled_futures(True) == []
    # any other thread's exception still reaches the previous hook
    seen: list = []
    old = threading.excepthook
    threading.excepthook = lambda args: seen.append(args.exc_type)
    try:
        with _exec._quiet_broken_pool():
            t = threading.Thread(target=lambda: (_ for _ in ()).throw(cf.InvalidStateError()))
            t.start()
            t.join()
    finally:
        threading.excepthook = old
    assert seen == [cf.InvalidStateError]


SCRIPT = """
import sys, time
from ehalab import studies
from ehalab.studies._exec import pump

def tasks():
    print("started", flush=True)
    for _ in range(12):
        yield 2.0

try:
    with studies.interrupts(), studies.open_executor("processes", 2) as (ex, nw):
        pump(ex, time.sleep, tasks(), lambda *a: None, max_inflight=8)
except studies.StudyInterrupted as exc:
    print(f"ehalab: interrupted ({exc})", file=sys.stderr)
    sys.exit(128 + exc.signum)
"""


def test_sigterm_mid_run_leaves_one_line_on_stderr():
    # several batches pending (8 in flight on 2 workers) when SIGTERM arrives mid-run
    for _ in range(2):
        p = subprocess.Popen([sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=subprocess_env())
        assert p.stdout.readline() == "started\n"
        time.sleep(0.8)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 128 + signal.SIGTERM
        assert err == "ehalab: interrupted (SIGTERM)\n", err
