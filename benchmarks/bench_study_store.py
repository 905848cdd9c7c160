"""What the study store's guarantees cost (issue 11, studies).

Side by side in one run, for parts of ``--runs-per-part`` run rows (the
columns of a sweep of one key):

* Parquet encoding with and without page CRCs (``write_page_checksum``);
* the part's SHA-256 (its name);
* the atomic write (temporary file, fsync, rename, directory fsync) against a
  plain ``write_bytes``;
* ``ResultStore.write`` (all of the above) against a plain
  ``pyarrow.parquet.write_table``;
* ``ResultStore.verify`` (what ``--resume`` does: digest, page CRCs, run ids)
  and ``studies.read_results`` against ``pandas.read_parquet`` of the same
  directory.

Usage::

    EHALAB_CORE_LIB=build/libehacore.so PYTHONPATH=src \\
        python3 benchmarks/bench_study_store.py [--parts 500] [--runs-per-part 200]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def _best(fn, k: int) -> float:
    """Mean seconds per call over ``k`` calls, best of 3 rounds."""
    out = []
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(k):
            fn(i)
        out.append((time.perf_counter() - t0) / k)
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=500)
    ap.add_argument("--runs-per-part", type=int, default=200)
    a = ap.parse_args()

    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ehalab import _atomic, studies
    from ehalab.studies._store import ResultStore, _sha

    n = a.runs_per_part
    rng = np.random.default_rng(0)
    schema = studies._common._schema({"plant.load.mass": "float64"})

    def records(first: int) -> dict:
        r = {"run": list(range(first, first + n)), "seed": [1] * n, "status": ["ok"] * n,
             "error": [""] * n, "code": [0] * n, "fail_t": [float("nan")] * n,
             "plant.load.mass": rng.uniform(80, 160, n).tolist()}
        r.update({m: rng.random(n).tolist() for m in studies.METRICS})
        return r

    tmp = Path(tempfile.mkdtemp(prefix="bench-store-"))
    try:
        store = ResultStore(tmp / "s.parquet", {"kind": "bench"}, schema)
        rec = records(0)
        table = pa.Table.from_pydict(rec, schema=store.arrow_schema(list(rec)))

        def encode(crc: bool) -> bytes:
            sink = pa.BufferOutputStream()
            pq.write_table(table, sink, write_page_checksum=crc)
            return sink.getvalue().to_pybytes()

        data = encode(True)
        t_plain_enc = _best(lambda i: encode(False), 50)
        t_crc_enc = _best(lambda i: encode(True), 50)
        t_sha = _best(lambda i: _sha(data), 200)
        t_atomic = _best(lambda i: _atomic.write_bytes(tmp / f"a{i}", data), 30)
        t_bytes = _best(lambda i: (tmp / f"b{i}").write_bytes(data), 30)

        recs = [records(i * n) for i in range(a.parts)]
        t0 = time.perf_counter()
        for r in recs:
            store.write(r)
        t_store = (time.perf_counter() - t0) / a.parts
        plain = tmp / "plain"
        plain.mkdir()
        tabs = [pa.Table.from_pydict(r, schema=store.arrow_schema(list(r))) for r in recs]
        t0 = time.perf_counter()
        for i, t in enumerate(tabs):
            pq.write_table(t, plain / f"part-{i}.parquet")
        t_pq = (time.perf_counter() - t0) / a.parts
        t0 = time.perf_counter()
        ids = store.verify()
        t_verify = time.perf_counter() - t0
        t0 = time.perf_counter()
        studies.read_results(store.path)
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        pd.read_parquet(store.path)
        t_pd = time.perf_counter() - t0
        store.close()
        runs = len(ids)
        print(f"one part: {n} runs, {len(data):,} bytes; {a.parts} parts = {runs:,} runs")
        print(f"encode with page CRCs {t_crc_enc * 1e3:.2f} ms vs without {t_plain_enc * 1e3:.2f} "
              f"ms (x{t_crc_enc / t_plain_enc:.2f}); SHA-256 {t_sha * 1e3:.3f} ms")
        print(f"atomic write (fsync, rename, dir fsync) {t_atomic * 1e3:.2f} ms vs plain "
              f"write_bytes {t_bytes * 1e3:.3f} ms")
        print(f"ResultStore.write {t_store * 1e3:.2f} ms/part vs pq.write_table "
              f"{t_pq * 1e3:.2f} ms/part (x{t_store / t_pq:.1f})")
        print(f"resume check (verify) {t_verify:.2f} s for {runs:,} runs "
              f"({t_verify / runs * 1e6:.1f} us/run); read_results {t_read:.2f} s vs "
              f"pandas.read_parquet {t_pd:.2f} s (x{t_read / t_pd:.2f})")
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
