"""Incremental, resumable, verified Parquet results: a dataset directory with
one part file per finished batch.

Layout of ``RESULTS.parquet/``::

    _study.json                              specification and its content digest
    _lock                                    held by the process running the study
    part-<first>-<last>-<n>-<sha>.parquet    one file per finished batch (rows = runs)
    _series/part-<first>-<last>-<n>-<sha>.parquet   time series of that batch (on request)

``<sha>`` is the first 16 hex digits of the file's SHA-256, and every Parquet
page carries a CRC (``write_page_checksum``): a resume, and
:func:`read_results`, verify both, so a damaged part is named, never read as
good data. A part is written to a hidden temporary file, fsynced and renamed
into place (``ehalab._atomic``: ``os.replace`` is atomic), so after any interruption, ``kill -9``
included, each run is either in exactly one part or in none. ``--resume``
deletes the temporaries, verifies the parts and runs only the missing runs.
``pandas.read_parquet(dir)`` and ``pyarrow.dataset`` read the run table alone:
they skip names starting with ``_`` or ``.``, hence ``_series`` (a dataset of
its own: ``pandas.read_parquet(dir / "_series")``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import PARTIAL_MARK, write_bytes
from ._lock import LOCK_NAME, StudyLock

__all__ = ["ResultStore", "read_results", "StudyExistsError", "CorruptPartError",
           "SERIES_DIR", "FORMAT"]

FORMAT = 3  # 3: every part carries its study's digest (``ehalab.study`` metadata)
SERIES_DIR = "_series"
#: the key of a part's Parquet metadata that holds its study's digest
STUDY_KEY = b"ehalab.study"
#: largest ``_study.json`` read (a study's spec and identity are kilobytes)
MAX_META = 16 * 2**20
#: largest part read (a batch of at most a few hundred runs, series included)
MAX_PART = 4 * 2**30
_PART = re.compile(r"^part-(\d{10})-(\d{10})-(\d+)-([0-9a-f]{16})\.parquet$")


class StudyExistsError(FileExistsError, ValueError):
    """The output exists and neither resume nor overwrite was asked for."""


class CorruptPartError(ValueError):
    """A stored part fails its checks; the message names it and the remedy."""


def _pa():
    import pyarrow as pa
    import pyarrow.parquet as pq

    return pa, pq


def _is_temporary(name: str) -> bool:
    """A file an interrupted write left (``ehalab._atomic`` names them
    ``.NAME.RANDOM.partial.SUFFIX``; ``.tmp-*`` from earlier versions)."""
    return name.startswith(".tmp-") or (name.startswith(".") and PARTIAL_MARK in name)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _corrupt(path: Path, why: str) -> CorruptPartError:
    m = _PART.match(path.name)
    runs = f"runs {int(m[1])}..{int(m[2])}" if m else "its runs"
    return CorruptPartError(
        f"{path}: {why}. The part is damaged (disk or copy error, or edited): delete it "
        f"(rm '{path}') and run again with --resume; {runs} will be run again")


def read_regular(path: Path, limit: int) -> bytes:
    """The bytes of ``path`` if it is a regular file (not a symbolic link, FIFO or
    device: those could hang the reader or read another file) of at most ``limit``
    bytes; ``OSError`` otherwise."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise OSError(f"{path}: not a regular file")
        if st.st_size > limit:
            raise OSError(f"{path}: {st.st_size:,} bytes, the limit is {limit:,}")
        chunks, n = [], 0
        while True:
            b = os.read(fd, min(1 << 24, limit + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
            if n > limit:
                raise OSError(f"{path}: more than {limit:,} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _read_part(path: Path, columns: list[str] | None = None, study: str | None = None):
    """Read and verify one part: name digest, page checksums, structure, and
    (``study``) that it was written by the study of that digest."""
    pa, pq = _pa()
    m = _PART.match(path.name)
    if not m:
        raise _corrupt(path, "not a part name this store writes (part-FIRST-LAST-N-SHA.parquet)")
    try:
        data = read_regular(path, MAX_PART)
    except OSError as exc:
        raise _corrupt(path, f"cannot be read ({exc})") from None
    if _sha(data) != m[4]:
        raise _corrupt(path, f"its SHA-256 starts {_sha(data)}, its name says {m[4]}")
    try:
        table = pq.read_table(pa.BufferReader(data), columns=columns,
                              page_checksum_verification=True)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise _corrupt(path, f"unreadable Parquet ({exc})") from None
    if study is not None:
        own = (table.schema.metadata or {}).get(STUDY_KEY, b"").decode(errors="replace")
        if own != study:
            raise CorruptPartError(
                f"{path}: this part belongs to another study (its study digest is "
                f"{own[:16] or 'missing'}, this study's is {study[:16]}): it was copied in. "
                f"Delete it (rm '{path}') and run again with --resume; runs "
                f"{int(m[1])}..{int(m[2])} will be run again")
    return table


def read_meta(meta: Path) -> dict:
    """A study's ``_study.json`` as a dict (a regular file of at most
    :data:`MAX_META` bytes holding a JSON object), else ``CorruptPartError``
    naming the file."""
    try:
        old = json.loads(read_regular(meta, MAX_META))
    except (OSError, ValueError, RecursionError) as exc:
        raise CorruptPartError(f"{meta}: unreadable ({exc}); the study cannot be resumed: "
                               "--overwrite or another -o") from None
    if not isinstance(old, dict):
        raise CorruptPartError(f"{meta}: holds {type(old).__name__} {_brief(old)}, not a "
                               "study's description (a JSON object); the study cannot be "
                               "resumed: --overwrite or another -o")
    return old


def _brief(v: Any) -> str:
    s = json.dumps(v)
    return s if len(s) <= 40 else s[:37] + "..."


def _is_study_file(name: str) -> bool:
    return bool(_PART.match(name)) or _is_temporary(name) or name == "_study.json"


def _remove_study_files(path: Path) -> None:
    """``--overwrite``: delete what a study writes (``_study.json``, its parts, the
    parts of ``_series``, leftover temporaries) and nothing else: another file
    put in the directory stays, and so does ``_series`` if it holds one."""
    for p in path.iterdir():
        if p.name == SERIES_DIR and p.is_dir() and not p.is_symlink():
            for q in p.iterdir():
                if _is_study_file(q.name) and not q.is_dir():
                    q.unlink()
            with contextlib.suppress(OSError):  # not empty: something else is in it
                p.rmdir()
        elif _is_study_file(p.name) and (p.is_symlink() or not p.is_dir()):
            p.unlink()


class ResultStore:
    """A study's result directory, locked while this object is open.

    Parameters
    ----------
    path : str or Path
        The dataset directory (conventionally ``NAME.parquet``).
    spec : dict
        JSON-serialisable study specification (stored for information).
    schema : dict of str to str
        Column name -> ``int64`` | ``float64`` | ``string``, fixing the type of
        every column of every part.
    resume : bool
        Continue an existing study.
    overwrite : bool
        Delete an existing output first.
    identity : dict, optional
        What makes two studies the same (resolved scenario values and design);
        on resume its digest must equal the stored one. Default: ``spec``.

    Raises
    ------
    StudyExistsError
        The output exists and neither resume nor overwrite was asked for.
    StudyLockedError
        Another process is running a study in this directory.
    ValueError
        ``resume`` with a different study (the message lists what differs).
    CorruptPartError
        ``resume`` over a damaged part.
    """

    def __init__(self, path: str | Path, spec: dict, schema: dict[str, str],
                 resume: bool = False, overwrite: bool = False, identity: dict | None = None):
        from ._identity import digest

        self.path = Path(path)
        self.spec = json.loads(json.dumps(spec))
        self.schema_spec = dict(schema)
        self.identity = json.loads(json.dumps(spec if identity is None else identity))
        self.digest = digest(self.identity)
        self.lock: StudyLock | None = None
        meta = self.path / "_study.json"
        if self._claim_empty(meta):
            return
        if self.path.exists() or self.path.is_symlink():
            if not (self.path.is_dir() and meta.exists()):
                what = "--overwrite" if overwrite else f"{self.path} exists"
                raise StudyExistsError(
                    f"{what}: {self.path} is not a study directory (no _study.json); "
                    "refusing to touch it - remove it yourself or choose another -o")
            if not (resume or overwrite):
                raise StudyExistsError(f"{self.path} exists: pass --resume to continue that "
                                       "study or --overwrite to start again")
            self.lock = StudyLock(self.path)
            try:
                if overwrite:
                    _remove_study_files(self.path)
                    self._write_meta(meta)
                else:
                    self._check_same(meta)
                    for d in (self.path, self.path / SERIES_DIR):
                        if d.exists():
                            for p in d.iterdir():
                                if _is_temporary(p.name):
                                    p.unlink()
            except BaseException:
                self.close()
                raise
        else:
            try:
                self.path.mkdir(parents=True)
            except FileExistsError:  # another process created it just now
                raise StudyExistsError(f"{self.path} was created by another process just "
                                       "now: pass --resume to join it after it finishes") \
                    from None
            self.lock = StudyLock(self.path)
            self._write_meta(meta)

    def _claim_empty(self, meta: Path) -> bool:
        """An existing empty directory (made by the user, or by another study a
        moment ago: then it holds only ``_lock``) is claimed through the lock, so
        two fresh studies racing for one folder end in one study and one clear
        refusal naming the other process."""
        p = self.path
        if p.is_symlink() or not p.is_dir() or meta.exists():
            return False
        if {q.name for q in p.iterdir()} - {LOCK_NAME}:
            return False
        self.lock = StudyLock(p)  # the other study's lock: StudyLockedError naming it
        try:
            if meta.exists() or {q.name for q in p.iterdir()} - {LOCK_NAME}:
                raise StudyExistsError(f"{p} was created by another study just now: pass "
                                       "--resume to continue it once it has finished")
            self._write_meta(meta)
        except BaseException:
            self.close()
            raise
        return True

    # ------------------------------------------------------------------
    def close(self) -> None:
        """Release the directory lock."""
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    def _write_meta(self, meta: Path) -> None:
        write_bytes(meta, json.dumps(
            {"format": FORMAT, "digest": self.digest, "spec": self.spec,
             "identity": self.identity, "schema": self.schema_spec}, indent=1).encode())

    def _check_same(self, meta: Path) -> None:
        from ._identity import differences

        old = read_meta(meta)
        if old.get("format") != FORMAT:
            raise ValueError(f"{self.path}: written by another ehalab version (format "
                             f"{old.get('format')}, this one writes {FORMAT}); --resume "
                             "cannot continue it: use another -o or --overwrite")
        if old.get("digest") != self.digest:
            diff = differences(old.get("identity", {}), self.identity)
            raise ValueError(f"{self.path}: --resume with a different study (differs in: "
                             f"{'; '.join(diff) or 'the stored digest'}); use another -o or "
                             "--overwrite")

    def parts(self) -> list[Path]:
        """The finished part files."""
        return sorted(p for p in self.path.glob("part-*.parquet"))

    def verify(self) -> np.ndarray:
        """Check every stored part (digest, page checksums, run ids) and return the
        stored run ids; drop time-series parts whose results part is missing
        (killed between the two writes).

        Raises
        ------
        CorruptPartError
            Naming the first damaged part and the remedy.
        """
        has_series = bool(self.spec.get("series"))
        sdir = self.path / SERIES_DIR
        series = {}
        if sdir.exists():
            for p in sdir.glob("part-*.parquet"):
                m = _PART.match(p.name)
                series[m[1] + m[2] + m[3] if m else p.name] = p
        ids, kept = [], set()
        for p in self.parts():
            runs = _read_part(p, ["run"], self.digest).column("run").to_numpy()
            m = _PART.match(p.name)
            first, last, n = int(m[1]), int(m[2]), int(m[3])
            if len(runs) != n or len(runs) == 0 or runs.min() != first or runs.max() != last \
                    or len(np.unique(runs)) != n:
                raise _corrupt(p, f"its run ids do not match its name ({len(runs)} rows)")
            ids.append(runs)
            rng = m[1] + m[2] + m[3]
            if has_series:
                if rng not in series:
                    raise _corrupt(p, f"its time series part is missing from {sdir}")
                _read_part(series[rng], ["run"], self.digest)
                kept.add(rng)
        for rng, p in series.items():
            if rng not in kept:
                p.unlink()
        allids = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
        uniq, counts = np.unique(allids, return_counts=True)
        if len(uniq) != len(allids):
            dup = int(uniq[counts > 1][0])
            holders = [str(p) for p in self.parts()
                       if int(_PART.match(p.name)[1]) <= dup <= int(_PART.match(p.name)[2])]
            raise CorruptPartError(f"{self.path}: run {dup} is stored twice ({', '.join(holders)})"
                                   ": delete one of these parts and run again with --resume")
        return allids

    def arrow_schema(self, columns: list[str]):
        pa, _ = _pa()
        types = {"int64": pa.int64(), "float64": pa.float64(), "string": pa.string()}
        return pa.schema([(c, types[self.schema_spec.get(c, "float64")]) for c in columns])

    def write(self, records: dict[str, list], series: dict[str, Any] | None = None) -> Path:
        """Store one finished batch (``records``: column -> list, one entry per run)."""
        pa, pq = _pa()
        runs = records["run"]
        cols = [c for c in self.schema_spec if c in records] + \
            [c for c in records if c not in self.schema_spec]
        table = pa.Table.from_pydict({c: records[c] for c in cols},
                                     schema=self.arrow_schema(cols))
        stem = f"part-{min(runs):010d}-{max(runs):010d}-{len(runs)}"
        if series is not None:
            sdir = self.path / SERIES_DIR
            sdir.mkdir(exist_ok=True)
            self._write_table(pq, pa.Table.from_pydict(series), sdir, stem)
        return self._write_table(pq, table, self.path, stem)

    def _write_table(self, pq, table, directory: Path, stem: str) -> Path:
        pa, _ = _pa()
        sink = pa.BufferOutputStream()
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               STUDY_KEY: self.digest.encode()})
        pq.write_table(table, sink, write_page_checksum=True)
        data = sink.getvalue().to_pybytes()
        path = directory / f"{stem}-{_sha(data)}.parquet"
        write_bytes(path, data)
        return path

    def read(self):
        """All stored runs as a DataFrame sorted by run id."""
        return read_results(self.path)


def read_results(path: str | Path, series: bool = False):
    """Read a study's results (or, with ``series=True``, its time series), verifying
    every part (SHA-256 in its name, Parquet page checksums).

    Parameters
    ----------
    path : str or Path
        The study's ``-o`` directory (or a plain Parquet file).
    series : bool
        Return the long-format time series (``run, t, ...``) instead.

    Returns
    -------
    pandas.DataFrame
        One row per run, sorted by ``run`` (series: by run and time).

    Raises
    ------
    CorruptPartError
        Naming a damaged part and the remedy.
    """
    import pandas as pd

    pa, pq = _pa()
    path = Path(path)
    if path.is_file():
        return pd.read_parquet(path)
    d = path / SERIES_DIR if series else path
    files = sorted(d.glob("part-*.parquet"))
    if not files:
        return pd.DataFrame()
    meta = path / "_study.json"
    study = None
    if meta.exists() or meta.is_symlink():
        info = read_meta(meta)
        study = info.get("digest") if info.get("format") == FORMAT else None
    df = pa.concat_tables([_read_part(p, study=study) for p in files],
                          promote_options="default").to_pandas()
    keys = ["run", "t"] if series and "t" in df else ["run"]
    return df.sort_values(keys, kind="stable").reset_index(drop=True)
