"""One process at a time in a study directory: an exclusive POSIX record lock
(``fcntl.lockf``) on ``DIR/_lock``, which holds who took it.

A record lock belongs to the process: the kernel drops it when the process
ends, ``kill -9`` included (no stale lock to clean up), and forked worker
processes do not inherit it. The file's content (pid, host, start time,
command) only serves the message of the process that is refused.

The file is opened without following a symbolic link (``O_NOFOLLOW``) and used
only if it is a regular file with one name: a ``_lock`` planted as a link (or
a hard link) to another file is refused, never truncated or written.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import sys
import threading
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no locking
    fcntl = None

__all__ = ["StudyLock", "StudyLockedError", "LOCK_NAME"]

LOCK_NAME = "_lock"
# record locks are per process: a second lock of the same file in this process
# would succeed (and its release would drop the first), so track them here too
_HELD: set[str] = set()
_GUARD = threading.Lock()


class StudyLockedError(BlockingIOError, ValueError):
    """Another process (or another study in this process) is using the directory."""


def _open_lock(path: Path, directory) -> int:
    """The lock file's descriptor: created if missing, never through a link."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o644)
    except OSError as exc:
        why = "it is a symbolic link" if os.path.islink(path) else exc.strerror
        raise StudyLockedError(f"{path}: cannot use it as the study's lock file ({why}); a "
                               f"study creates {LOCK_NAME} itself: remove it, then run again"
                               ) from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
        os.close(fd)
        what = "not a regular file" if not stat.S_ISREG(st.st_mode) else \
            f"a file with {st.st_nlink} names (a hard link)"
        raise StudyLockedError(f"{path}: cannot use it as the study's lock file ({what}); a "
                               f"study creates {LOCK_NAME} itself: remove it, then run again")
    return fd


def _holder(fd: int) -> str:
    try:
        h = json.loads(os.pread(fd, 4096, 0) or b"{}")
    except (OSError, ValueError):
        h = {}
    if not isinstance(h, dict) or not h:
        return "another process"
    since = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(h.get("time", 0)))
    return (f"process {h.get('pid', '?')} on {h.get('host', '?')} since {since} "
            f"({h.get('command', '?')})")


class StudyLock:
    """Hold the lock of study directory ``directory`` until :meth:`release`.

    Raises
    ------
    StudyLockedError
        When another process holds it; the message names that process.
    """

    def __init__(self, directory: str | Path):
        self.path = Path(directory) / LOCK_NAME
        self._key = os.path.realpath(self.path)
        self._fd: int | None = None
        with _GUARD:
            if self._key in _HELD:
                raise StudyLockedError(f"{directory} is in use by another study in this "
                                       "process")
            fd = _open_lock(self.path, directory)
            if fcntl is not None:
                try:
                    fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    holder = _holder(fd)
                    os.close(fd)
                    raise StudyLockedError(
                        f"{directory} is in use by {holder}: wait for it to "
                        "finish or stop it, then continue with --resume") from None
            info = {"pid": os.getpid(), "host": socket.gethostname(), "time": time.time(),
                    "command": " ".join(sys.argv)[:300]}
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(info).encode(), 0)
            self._fd = fd
            _HELD.add(self._key)

    def release(self) -> None:
        """Drop the lock (idempotent)."""
        with _GUARD:
            if self._fd is None:
                return
            try:
                os.ftruncate(self._fd, 0)
            except OSError:  # pragma: no cover - the directory went away
                pass
            os.close(self._fd)  # closing the descriptor drops the record lock
            self._fd = None
            _HELD.discard(self._key)
