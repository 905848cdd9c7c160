"""Executors behind one interface: serial, local processes, Dask, or any
``concurrent.futures.Executor`` given by the caller; and the loop that keeps
a bounded number of batches in flight.

Interrupts: while a study runs, SIGINT (Ctrl-C) and SIGTERM only set a flag
(:func:`interrupts`) that :func:`pump` checks between results, so the
signal never lands inside a library's callback; the study then stops at once
(:class:`StudyInterrupted`), every finished batch stored, workers stopped.
Local worker processes (process pool, Dask LocalCluster) ignore SIGINT: a
Ctrl-C in a terminal reaches the whole process group, and only the study
process answers it (no traceback from each worker).
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from .. import _cancel

__all__ = ["SerialExecutor", "open_executor", "pump", "Progress", "EXECUTORS", "interrupts",
           "StudyInterrupted", "cpu_count", "check_stop", "quiet_worker"]

EXECUTORS = ("processes", "dask", "serial")


class StudyInterrupted(KeyboardInterrupt):
    """A study stopped by SIGINT or SIGTERM.

    Parameters
    ----------
    signum : int
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``).
    """

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_FLAG: list[int] = []  # signals received while a study runs (main thread)


@contextmanager
def interrupts():
    """While the block runs, SIGINT and SIGTERM (unless ignored) set a flag that
    :func:`pump` turns into :class:`StudyInterrupted` at a safe point; a second
    Ctrl-C interrupts at once. The previous handlers are restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        _FLAG.append(signum)
        if len(_FLAG) > 1 and signum == signal.SIGINT:
            raise StudyInterrupted(signum)

    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:  # an ignored signal stays ignored
            old[sig] = signal.signal(sig, handler)
    _FLAG.clear()
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        _FLAG.clear()


def _check_flag() -> None:
    if _FLAG:
        raise StudyInterrupted(_FLAG[0])


def check_stop() -> None:
    """Raise :class:`StudyInterrupted` if SIGINT / SIGTERM arrived inside
    :func:`interrupts` (for loops that wait on studies from another thread, as
    ``ehalab bench`` does)."""
    _check_flag()


def _signal_behind_lost_workers(grace: float = 0.5) -> None:
    """A lost executor right after a SIGTERM to the whole process group (a
    terminal or a job manager stopping the study and its workers together) is
    that signal, not a crashed worker: the workers may die of it a moment
    before the study process runs its handler. Wait ``grace`` seconds for the
    flag and raise :class:`StudyInterrupted` if it comes; otherwise return
    (the caller re-raises the lost executor)."""
    import time

    end = time.monotonic() + grace
    while not _FLAG and time.monotonic() < end:
        time.sleep(0.01)
    _check_flag()


def _quiet_worker(parent: int) -> None:
    """Worker initialiser: the study process handles Ctrl-C; on Linux the worker
    also dies with it (``PR_SET_PDEATHSIG``), so a ``kill -9`` of the study alone
    leaves no orphan running batches nobody will store."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            return
        if os.getppid() != parent:  # the study died before prctl took effect
            os._exit(1)


def quiet_worker(parent: int) -> None:
    """Initialiser of worker processes of any pool: they ignore Ctrl-C (the parent
    handles it) and, on Linux, die with the parent process ``parent``.

    Parameters
    ----------
    parent : int
        The parent's pid (``os.getpid()`` where the pool is made).
    """
    _quiet_worker(parent)


class SerialExecutor(cf.Executor):
    """Runs each submitted call at once, in the calling process."""

    def submit(self, fn, /, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` now; its result or exception in a future.

        Parameters
        ----------
        fn : callable
            The call.
        *args, **kwargs
            Its arguments.
        """
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # recorded, re-raised by result()
            fut.set_exception(exc)
        return fut


def cpu_count() -> int:
    """The CPUs this process may run on (its affinity mask; else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def check_executor(executor, workers: int | None) -> None:
    """Validate an executor name and worker count (before anything is written)."""
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 1):
        raise ValueError(f"workers = {workers}: must be an integer of at least 1")
    if isinstance(executor, cf.Executor) or executor is None:
        return
    if hasattr(executor, "get_executor") and hasattr(executor, "nthreads"):
        return
    if executor not in EXECUTORS:
        raise ValueError(f"executor {executor!r}: must be one of {', '.join(EXECUTORS)}, a "
                         "concurrent.futures.Executor or a dask Client")


@contextmanager
def open_executor(executor: str | cf.Executor | Any | None = "processes",
                  workers: int | None = None, scheduler: str | None = None):
    """Yield ``(executor, n_workers)``.

    Parameters
    ----------
    executor : {"processes", "dask", "serial"}, Executor or dask Client, optional
        ``processes``: a local ProcessPoolExecutor; ``dask``: a
        ``dask.distributed`` client (on ``scheduler``, or on a LocalCluster of
        ``workers`` single-threaded worker processes) used through
        ``Client.get_executor()``; ``serial``: in this process. A
        ``concurrent.futures.Executor`` (or a dask ``Client``) is used as
        given and not shut down. None: ``dask`` if a scheduler is given, else
        ``processes``.
    workers : int, optional
        Number of workers (default: all cores of this machine).
    scheduler : str, optional
        Dask scheduler address, e.g. ``tcp://10.0.0.5:8786``.
    """
    if executor is None:
        executor = "dask" if scheduler else "processes"
    if isinstance(executor, cf.Executor):
        yield executor, workers or getattr(executor, "_max_workers", None) or cpu_count()
        return
    if hasattr(executor, "get_executor") and hasattr(executor, "nthreads"):  # dask Client
        yield executor.get_executor(), workers or sum(executor.nthreads().values())
        return
    check_executor(executor, workers)
    if executor == "serial":
        yield SerialExecutor(), 1
        return
    if executor == "processes":
        n = workers or cpu_count()
        ex = cf.ProcessPoolExecutor(max_workers=n, initializer=_quiet_worker,
                                    initargs=(os.getpid(),))
        try:
            yield ex, n
        except BaseException:
            # stop now: running batches are lost anyway (only finished ones are stored)
            with _quiet_broken_pool():
                for p in list(getattr(ex, "_processes", {}).values()):
                    p.terminate()
                ex.shutdown(wait=True, cancel_futures=True)
            raise
        ex.shutdown(wait=True)
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover
        raise ImportError("the dask executor needs dask.distributed: pip install "
                          "'ehalab[studies]'") from exc
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        # spawned workers inherit SIGINT ignored: a Ctrl-C reaches the study process only
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) \
            if threading.current_thread() is threading.main_thread() else None
        try:
            # no dashboard; its HTTP server on a free port (8787 may be another's)
            cluster = LocalCluster(n_workers=workers or cpu_count(), threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   scheduler_kwargs={"dashboard": False,
                                                     "dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.ERROR)
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
        client = Client(cluster)
    log = logging.getLogger("distributed")
    level = log.level
    try:
        n = workers or sum(client.nthreads().values()) or 1
        yield client.get_executor(), n
    except BaseException:
        # interrupted: the shutdown of workers in mid-batch is expected, not news, here
        # and in the local workers (a heartbeat that misses the closing scheduler)
        log.setLevel(logging.CRITICAL)
        if cluster is not None:
            _quiet_workers(client)
        raise
    finally:
        try:
            client.close()
            if cluster is not None:
                cluster.close()
        finally:
            log.setLevel(level)


@contextmanager
def _quiet_broken_pool():
    """While a process pool is stopped on purpose, drop the ``InvalidStateError`` its
    manager thread raises (Python 3.11) when it marks the futures we cancelled as broken
    (``terminate_broken`` calls ``set_exception`` on them): a traceback on stderr before
    the interrupt's one-line message, about a state we chose. Any other exception of any
    thread still goes to the previous hook."""
    old = threading.excepthook

    def hook(args):
        if issubclass(args.exc_type, cf.InvalidStateError) and \
                type(args.thread).__name__ == "_ExecutorManagerThread":
            return
        old(args)

    threading.excepthook = hook
    try:
        yield
    finally:
        threading.excepthook = old


def _quiet_distributed_log() -> None:
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def _quiet_workers(client, timeout: float = 2.0) -> None:
    """Silence ``distributed``'s log in the local workers and nannies before they are
    closed; at most `timeout` seconds, and never an error of its own."""
    def run() -> None:
        for nanny in (False, True):
            try:
                client.run(_quiet_distributed_log, nanny=nanny, on_error="ignore")
            except Exception:  # noqa: BLE001 - a closing cluster: nothing left to quiet
                pass

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)


def pump(ex: cf.Executor, fn: Callable, tasks: Iterator, on_done: Callable[[Any, Any, Any], None],
         max_inflight: int) -> None:
    """Submit ``fn(task)`` for each task with at most ``max_inflight`` in flight;
    call ``on_done(task, result, exception)`` as each finishes (in this process).
    ``tasks`` may be a generator that looks at what finished so far.

    A task that raises is passed to ``on_done`` with its exception (recorded as
    failed runs); a lost executor (``BrokenExecutor``: a worker process killed)
    or a cancelled task stops the study instead, so that its runs stay missing
    and a resume runs them. SIGINT / SIGTERM raise :class:`StudyInterrupted`
    (see :func:`interrupts`)."""
    inflight: dict[cf.Future, Any] = {}
    it = iter(tasks)
    exhausted = False
    try:
        while True:
            _check_flag()
            _cancel.check()  # a studio request's deadline or its client gone
            while not exhausted and len(inflight) < max_inflight:
                try:
                    task = next(it)
                except StopIteration:
                    exhausted = True
                    break
                if task is None:  # the generator waits for results
                    break
                inflight[ex.submit(fn, task)] = task
            if not inflight:
                if exhausted:
                    return
                continue
            done, _ = cf.wait(list(inflight), timeout=0.2, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                task = inflight.pop(fut)
                try:
                    res, err = fut.result(), None
                except (cf.BrokenExecutor, cf.CancelledError):
                    _signal_behind_lost_workers()
                    raise
                except Exception as exc:  # the task raised: its runs are recorded as failed
                    if type(exc).__name__ in ("KilledWorker", "CommClosedError"):  # dask
                        _signal_behind_lost_workers()
                        raise
                    res, err = None, exc
                on_done(task, res, err)
    except BaseException:
        for fut in inflight:
            fut.cancel()
        raise


class Progress:
    """A progress bar with rate and ETA (tqdm when installed, else a plain line
    on stderr); ``enabled=False`` shows nothing.

    Parameters
    ----------
    total : int
        Units of work in all.
    initial : int
        Units already done (a resume).
    desc : str
        Label in front of the bar.
    unit : str
        What a unit is called (``run``, ``trial``).
    enabled : bool
        Show the bar at all.
    """

    def __init__(self, total: int, initial: int = 0, desc: str = "", unit: str = "run",
                 enabled: bool = True):
        self._bar = None
        self.enabled = enabled
        self.total, self.n, self.desc, self.unit = total, initial, desc, unit
        if not enabled:
            return
        try:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit=unit,
                             dynamic_ncols=True, smoothing=0.1)
        except ImportError:  # pragma: no cover - fallback
            import time

            self._t0 = time.perf_counter()
            self._n0 = initial

    def update(self, k: int) -> None:
        """Count ``k`` more units done.

        Parameters
        ----------
        k : int
            Units finished since the last call.
        """
        self.n += k
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(k)
            return
        import time  # pragma: no cover

        dt = time.perf_counter() - self._t0
        rate = (self.n - self._n0) / dt if dt > 0 else 0.0
        eta = (self.total - self.n) / rate if rate > 0 else float("nan")
        print(f"\r{self.desc}: {self.n}/{self.total} {self.unit}s, {rate:.1f} {self.unit}/s, "
              f"ETA {eta:.0f} s", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:  # pragma: no cover
            print(file=sys.stderr)
