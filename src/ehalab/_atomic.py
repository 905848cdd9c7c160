"""Atomic file output: every file ehalab writes goes through :func:`atomic_path`.

The data is written to a temporary file beside the target (same directory, so
the same file system), flushed to disk with ``fsync``, and renamed over the
target in one step; the directory entry is then synced too. A reader sees the
old file or the new one, never a half-written one; if anything fails on the
way (full disk, a signal, an exception in the writer) the temporary file is
removed and an existing target is left untouched. A target that is a symbolic
link is never written through: the link itself is replaced by the new file and
the file it named is left as it was (a link planted in a shared directory cannot
redirect a write to another file). Links in the directories above are followed.

Temporary names are ``.<name>.<random>.partial<suffix>``: hidden, marked
partial, and ending in the target's suffix for writers that infer the format
from it (matplotlib, scipy's ``savemat``).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "atomic_paths", "fill", "write_text", "write_bytes", "check_writable",
           "PARTIAL_MARK"]

#: part of every temporary file name (``.run.csv.1a2b3c4d.partial.csv``)
PARTIAL_MARK = ".partial"


def _resolve(path: str | Path) -> Path:
    # the directory's links are followed; the last component is the name written: a
    # symlink there (also a dangling one) is replaced, never written through
    p = Path(os.path.abspath(os.fspath(path)))
    return Path(os.path.realpath(p.parent)) / p.name


def check_writable(path: str | Path, what: str = "output file") -> Path:
    """Check, before any work, that ``path`` can be written atomically.

    Parameters
    ----------
    path : str or Path
        The file to be written (a symlink is followed).
    what : str
        How the path is named in messages (e.g. ``"-o"``).

    Returns
    -------
    Path
        The resolved target.

    Raises
    ------
    ValueError
        If the target is a directory, its directory is missing, or a file
        cannot be created there (read-only file system, permissions).
    """
    given = str(path)
    target = _resolve(path)
    link = ""
    if target.is_dir() and not target.is_symlink():
        raise ValueError(f"{what} {given!r}{link} is a directory")
    if not target.parent.is_dir():
        raise ValueError(f"{what} {given!r}{link}: directory {str(target.parent)!r} does not exist")
    try:  # the only reliable test: create (and remove) a file where the temporary will go
        with _temporary(target) as tmp:
            tmp.write_bytes(b"")
    except OSError as exc:
        raise ValueError(f"{what} {given!r}{link}: cannot write in {str(target.parent)!r} "
                         f"({exc.strerror or exc})") from None
    return target


@contextlib.contextmanager
def _temporary(target: Path) -> Iterator[Path]:
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}{PARTIAL_MARK}{target.suffix}")
    try:
        yield tmp
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - some platforms cannot open directories
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - e.g. file systems without directory sync
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path to write instead of ``path``; renamed over it on success.

    Parameters
    ----------
    path : str or Path
        The final file (a symlink is followed; its directory must exist).

    Yields
    ------
    Path
        Where the writer must write (beside the target, same suffix).

    Notes
    -----
    On leaving the block normally the temporary file is fsynced and renamed
    over the target (``os.replace``); on any exception, ``KeyboardInterrupt``
    and ``SystemExit`` included, it is removed and the target is untouched.
    """
    target = _resolve(path)
    try:
        with _temporary(target) as tmp:
            yield tmp
            if not tmp.exists():
                raise OSError(f"writing {str(path)!r}: the writer produced no file")
            _fsync_file(tmp)
            os.replace(tmp, target)
    except OSError as exc:  # name the file the user asked for, not the temporary
        if exc.errno is None:
            raise
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    _fsync_dir(target.parent)


@contextlib.contextmanager
def atomic_paths(*paths: str | Path) -> Iterator[list[Path]]:
    """Temporary paths for several files that are written as one unit: all of
    them or none.

    Parameters
    ----------
    *paths : str or Path
        The final files (a CSV and its units sidecar), in the same directory.

    Yields
    ------
    list of Path
        Where the writer must write, one per target.

    Notes
    -----
    Every temporary file is written and fsynced before any target changes, so
    a failure while writing (a full disk on the second file) leaves every
    target untouched. The renames follow, the last target first; the earlier
    contents of the targets renamed before a failing rename are kept as hard
    links and put back, so a reader never pairs a new file with a stale one.
    """
    targets = [_resolve(p) for p in paths]
    with contextlib.ExitStack() as stack:
        tmps = [stack.enter_context(_temporary(t)) for t in targets]
        yield tmps
        try:
            for tmp in tmps:
                if not tmp.exists():
                    raise OSError(f"writing {str(paths[tmps.index(tmp)])!r}: the writer "
                                  "produced no file")
                _fsync_file(tmp)
            _replace_all(tmps[::-1], targets[::-1])
        except OSError as exc:
            if exc.errno is None:
                raise
            raise OSError(exc.errno, exc.strerror, ", ".join(map(str, paths))) from exc
    for d in {t.parent for t in targets}:
        _fsync_dir(d)


def _replace_all(tmps: list[Path], targets: list[Path]) -> None:
    """Rename each temporary over its target; on a failure put back the targets
    already replaced (from hard links of their earlier contents)."""
    backups: list[tuple[Path, Path | None]] = []
    try:
        for tmp, target in zip(tmps, targets):
            keep = None
            if os.path.lexists(target) and len(backups) < len(targets) - 1:
                keep = target.with_name(f".{target.name}.{secrets.token_hex(4)}{PARTIAL_MARK}"
                                        ".bak")
                os.link(target, keep, follow_symlinks=False)
            os.replace(tmp, target)
            backups.append((target, keep))
    except BaseException:
        for target, keep in reversed(backups):
            with contextlib.suppress(OSError):
                os.replace(keep, target) if keep is not None else os.unlink(target)
        raise
    finally:
        for _, keep in backups:
            if keep is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(keep)


def fill(tmp: Path, data: bytes) -> None:
    """Write ``data`` into the temporary file ``tmp`` (of :func:`atomic_paths`)."""
    with open(tmp, "wb") as f:
        f.write(data)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``Path(path)``."""
    with atomic_path(path) as tmp:
        fill(tmp, data)
    return Path(path)


def write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns ``Path(path)``."""
    return write_bytes(path, text.encode(encoding))
