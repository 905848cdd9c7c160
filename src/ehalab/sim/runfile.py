"""Run files with their units: CSV with a CSVW metadata sidecar
(``run.csv-metadata.json``, the W3C "CSV on the Web" convention), Parquet with
the units in the schema metadata, and the reader for both
(``docs/results.md``).

Every writer goes through :func:`atomic_write`: a temporary file in the target
directory, renamed over the target only once complete.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..model.columns import table

__all__ = ["atomic_write", "write_csv_text", "write_parquet", "read_run", "sidecar_path"]


def atomic_write(path: str | Path, write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp)`` on a temporary path next to ``path``, then rename it over
    ``path`` (:func:`ehalab._atomic.atomic_path`).

    Parameters
    ----------
    path : str or Path
        Target file.
    write : callable
        Writes the complete file to the path it is given.

    Returns
    -------
    Path
        ``path``; on any failure the earlier file (if any) is left untouched and
        the temporary file removed.
    """
    from .._atomic import atomic_path

    with atomic_path(path) as tmp:
        write(Path(tmp))
    return Path(path)


def sidecar_path(csv_path: str | Path) -> Path:
    """The CSVW metadata file of a CSV: ``run.csv`` -> ``run.csv-metadata.json``.

    Parameters
    ----------
    csv_path : str or Path
        The CSV file.
    """
    p = Path(csv_path)
    return p.with_name(p.name + "-metadata.json")


def _metadata(columns: list[str], title: str, url: str, circuit=None) -> dict:
    known = table(circuit)
    return {
        "@context": "http://www.w3.org/ns/csvw",
        "url": url,
        "dc:title": title,
        "dc:creator": "ehalab",
        "tableSchema": {"columns": [
            {"name": c, "titles": c, "datatype": "double",
             "schema:unitText": known.get(c, ("", ""))[0],
             "dc:description": known.get(c, ("", ""))[1]} for c in columns]},
    }


def write_csv_text(path: str | Path, text: str, columns: list[str], title: str = "",
                   circuit=None, extra: dict | None = None) -> Path:
    """Write a CSV file's text and its units sidecar atomically, as one unit:
    both are written or neither (:func:`ehalab._atomic.atomic_paths`).

    Parameters
    ----------
    path : str or Path
        The ``.csv`` file; the sidecar is :func:`sidecar_path` of it.
    text : str
        The complete CSV text (header row of ``columns``, then the rows).
    columns : list of str
        Column names, named as in :data:`ehalab.model.columns.COLUMNS`.
    title : str
        What the run is (scenario / controller), stored in the sidecar.
    circuit : Circuit, optional
        The run's circuit (units of its outputs; default ``eha-paper``).
    extra : dict, optional
        More sidecar entries (the energy ledger: ``ehalab:energy``).
    """
    path = Path(path)
    meta = _metadata(list(columns), title, path.name, circuit)
    meta.update(extra or {})
    from .._atomic import atomic_paths, fill

    with atomic_paths(path, sidecar_path(path)) as (tmp, side):
        fill(tmp, text.encode())
        fill(side, (json.dumps(meta, indent=1) + "\n").encode())
    return path


def write_parquet(df, path: str | Path, title: str = "", circuit=None) -> Path:
    """Write a DataFrame as Parquet with each column's unit in its field
    metadata (``unit``) and ``ehalab`` schema metadata (title and units as JSON).

    Parameters
    ----------
    df : pandas.DataFrame
        Columns named as in :data:`ehalab.model.columns.COLUMNS`.
    path : str or Path
        The ``.parquet`` file.
    title : str
        What the run is (scenario / controller).
    circuit : Circuit, optional
        The run's circuit (units of its outputs; default ``eha-paper``).
    """
    from .._optional import require

    pa = require("pyarrow", "io")
    import pyarrow.parquet as pq

    known = table(circuit)
    arrow = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_metadata({"unit": known.get(f.name, ("", ""))[0],
                               "description": known.get(f.name, ("", ""))[1]})
              for f in arrow.schema]
    units = {c: known.get(c, ("", ""))[0] for c in df.columns}
    meta = dict(arrow.schema.metadata or {})
    meta[b"ehalab"] = json.dumps({"title": title, "units": units}).encode()
    arrow = arrow.cast(pa.schema(fields, metadata=meta))
    return atomic_write(path, lambda p: pq.write_table(arrow, p))


def read_run(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str], str]:
    """Read a run file written by ehalab (or any CSV/Parquet with its columns).

    Parameters
    ----------
    path : str or Path
        ``.csv`` (units from its sidecar if present, else the standard column
        units) or ``.parquet`` (units from the schema metadata).

    Returns
    -------
    data : dict of str to ndarray
        The columns.
    units : dict of str to str
        SI unit of each column (``""`` if unknown).
    title : str
        The run's title, if stored.

    Raises
    ------
    ValueError
        For an unknown extension, a missing file or a file without a ``t`` column.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"run file {str(path)!r} does not exist")
    ext = p.suffix.lower()
    title = ""
    if ext == ".csv":
        import pandas as pd

        df = pd.read_csv(p)
        known = table()
        units = {c: known.get(c, ("", ""))[0] for c in df.columns}
        side = sidecar_path(p)
        if side.is_file():
            meta = json.loads(side.read_text())
            title = meta.get("dc:title", "")
            for col in meta.get("tableSchema", {}).get("columns", []):
                if col.get("name") in units:
                    units[col["name"]] = col.get("schema:unitText", "")
    elif ext == ".parquet":
        from .._optional import require

        require("pyarrow", "io")
        import pyarrow.parquet as pq

        arrow = pq.read_table(p)
        df = arrow.to_pandas()
        known = table()
        units = {}
        for f in arrow.schema:
            md = f.metadata or {}
            units[f.name] = md.get(b"unit", known.get(f.name, ("", ""))[0].encode()).decode()
        raw = (arrow.schema.metadata or {}).get(b"ehalab")
        if raw:
            title = json.loads(raw).get("title", "")
    else:
        raise ValueError(f"run file {str(path)!r}: extension {p.suffix!r} is not .csv or .parquet")
    if "t" not in df.columns:
        raise ValueError(f"run file {str(path)!r} has no column 't' (columns: "
                         f"{', '.join(map(str, df.columns[:12]))})")
    data = {str(c): df[c].to_numpy(dtype=float) for c in df.columns}
    return data, units, title
