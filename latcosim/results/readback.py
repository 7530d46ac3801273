"""Reading a results folder back (``latcosim plot``, ``check``), with one-line errors.

Every reader here raises :class:`ResultsError` naming the file and what is wrong with it
(missing, empty, not CSV or JSON, columns missing, an unfinished write, an incomplete run)
instead of letting pandas or json fail with a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

try:
    from pyarrow import ArrowException as ArrowError
except ImportError:  # pragma: no cover
    ArrowError = ValueError

from latcosim.exceptions import LatcosimError

COLUMNS = {
    "path.csv": ["l", "x", "y", "heading", "curvature"],
    "trajectory.csv": ["t", "vehicle", "index", "x", "y", "heading", "e_lat"],
    "errors.csv": ["vehicle", "index", "l", "e_lat", "e_heading"],
    "summary.csv": ["vehicle", "index", "l2_e_lat", "l2_e", "ratio_e_lat", "ratio_e"],
    "events.csv": ["t", "l", "vehicle", "kind", "detail"],
}
"""Columns a reader needs in each table (the results contract has more)."""

NUMERIC = {
    "path.csv": ["l", "x", "y", "heading", "curvature"],
    "errors.csv": ["l", "e_lat", "e_heading"],
    "summary.csv": ["l2_e_lat", "l2_e"],
}
"""Columns that must hold numbers."""


class ResultsError(LatcosimError):
    """A results folder, or one of its files, cannot be read."""


def folder_of(results: Path) -> Path:
    """``results`` if it is a folder; raise otherwise."""
    results = Path(results)
    if not results.exists():
        raise ResultsError(f"results folder not found: {results}")
    if not results.is_dir():
        raise ResultsError(f"{results} is a file: give the folder of a latcosim run")
    return results


def read_meta(results: Path, required: bool = True) -> dict:
    """``meta.json`` of a results folder as a dict (``{}`` if absent and not ``required``)."""
    file = Path(results) / "meta.json"
    if not file.is_file():
        if not required:
            return {}
        tables = [n for n in COLUMNS if (Path(results) / n).is_file()]
        if tables:
            raise ResultsError(f"{file} is missing: the run's results were not completely "
                               "written (run it again)")
        raise ResultsError(f"{Path(results)} holds no latcosim results (no meta.json): give "
                           "the folder of a latcosim run")
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ResultsError(f"{file} is not text (damaged): run again") from None
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{file} is not valid JSON (line {exc.lineno}: {exc.msg}): the "
                           "file is damaged, run again") from None
    except OSError as exc:
        raise ResultsError(f"cannot read {file}: {exc.strerror}") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{file} holds a JSON {type(data).__name__}, not latcosim's "
                           "metadata object: the file is damaged, run again")
    return data


def read_table(results: Path, name: str, rows: bool = True) -> pd.DataFrame:
    """One table of a results folder (``name.csv``, else ``name.parquet``), checked: it exists, parses, has the columns readers
    need (:data:`COLUMNS`) with numbers where needed and, with ``rows``, at least one row."""
    from latcosim.results.exports import table_file

    name = name if name.endswith(".csv") else f"{name}.csv"
    file = table_file(Path(results), name.removesuffix(".csv"))
    if not file.is_file():
        raise ResultsError(f"{file} is missing: give the folder of a complete latcosim run")
    try:
        if file.suffix == ".parquet":
            table = pd.read_parquet(file)
        else:
            table = pd.read_csv(file, low_memory=False)
    except pd.errors.EmptyDataError:
        raise ResultsError(f"{file} is empty (not even a header): the file is damaged, run "
                           "again") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, ArrowError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ResultsError(f"{file} is not a readable CSV table ({first})") from None
    except OSError as exc:
        raise ResultsError(f"cannot read {file}: {exc.strerror}") from None
    missing = [c for c in COLUMNS.get(name, []) if c not in table.columns]
    if missing:
        raise ResultsError(f"{file} lacks the column(s) {', '.join(missing)}: not a latcosim "
                           "table, or renamed")
    if rows and table.empty:
        raise ResultsError(f"{file} has no rows (header only): the run recorded nothing to "
                           "read here")
    for column in NUMERIC.get(name, []):
        if not table.empty and not pd.api.types.is_numeric_dtype(table[column]):
            raise ResultsError(f"{file}: column {column} holds values that are not numbers")
    return table
