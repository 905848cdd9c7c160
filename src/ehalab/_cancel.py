"""Cooperative cancellation of long work in a thread that no signal reaches (the
studio's request threads): a check installed with :func:`scope` is called by
``simulate`` between chunks of the C loop (about every 20 ms, at most one
control sample late) and by a study's result loop (every 0.2 s). The check
raises to stop the work; the exception reaches the caller of the work.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["scope", "current", "check"]

_LOCAL = threading.local()


@contextmanager
def scope(fn: Callable[[], None] | None) -> Iterator[None]:
    """Install ``fn`` as this thread's cancellation check while the block runs.

    Parameters
    ----------
    fn : callable or None
        Called without arguments between units of work; raises to stop it.
    """
    old = getattr(_LOCAL, "fn", None)
    _LOCAL.fn = fn
    try:
        yield
    finally:
        _LOCAL.fn = old


def current() -> Callable[[], None] | None:
    """This thread's cancellation check (None when there is none)."""
    return getattr(_LOCAL, "fn", None)


def check() -> None:
    """Call this thread's cancellation check, if any (it raises to stop)."""
    fn = getattr(_LOCAL, "fn", None)
    if fn is not None:
        fn()
