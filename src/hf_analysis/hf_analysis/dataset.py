"""Loading and validating a human-factors CSV (one row per participant).

Policy: the ten factor columns (:data:`~hf_analysis.factors.FACTORS`) must be present;
extra columns are ignored. Empty cells and NA/NaN are missing values: rows with any
missing factor are dropped and counted. Everything else is an error
(:class:`DataError`, a one-line message): unreadable or empty file, a missing column, a
non-numeric or infinite cell, a column with no values, a constant column, or fewer
complete rows than factors + 1 (the covariance matrix would be singular).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hf_analysis.factors import FACTORS

SHIPPED_CSV = Path(__file__).resolve().parent / "data" / "human_factors.csv"
SHIPPED_META = Path(__file__).resolve().parent / "data" / "human_factors.meta.json"


class DataError(ValueError):
    """The input data cannot be analysed; the message says why, in one line."""


@dataclass(frozen=True)
class LoadedData:
    """A validated dataset: complete rows of the ten factors, in thesis column order."""

    frame: pd.DataFrame
    source: str
    rows_read: int
    rows_dropped_nan: int

    @property
    def values(self) -> np.ndarray:
        """The data as an ``n x 10`` float array."""
        return self.frame.to_numpy(dtype=float)


def shipped_dataset_path() -> Path:
    """Path of the synthetic dataset shipped with the package."""
    return SHIPPED_CSV


def _to_numeric(column: pd.Series, name: str) -> pd.Series:
    if column.dtype == object:
        column = column.str.strip().replace("", np.nan)
    numeric = pd.to_numeric(column, errors="coerce")
    bad = numeric.isna() & column.notna()
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        raise DataError(f"column {name}: non-numeric value {column.iloc[row]!r} "
                        f"in data row {row + 1}")
    if np.isinf(numeric.to_numpy(dtype=float)).any():
        raise DataError(f"column {name}: infinite value")
    return numeric.astype(float)


def validate_frame(frame: pd.DataFrame, source: str = "<data>") -> LoadedData:
    """Check a raw table against the policy of this module and keep the factor columns."""
    frame = frame.rename(columns=lambda c: str(c).strip())
    missing = [f for f in FACTORS if f not in frame.columns]
    if missing:
        raise DataError(f"{source}: missing column(s) {', '.join(missing)} "
                        f"(required: {', '.join(FACTORS)})")
    rows_read = len(frame)
    if rows_read == 0:
        raise DataError(f"{source}: no data rows")
    numeric = pd.DataFrame({f: _to_numeric(frame[f], f) for f in FACTORS})
    empty = [f for f in FACTORS if numeric[f].isna().all()]
    if empty:
        raise DataError(f"{source}: column(s) {', '.join(empty)} have no values")
    complete = numeric.dropna().reset_index(drop=True)
    if len(complete) <= len(FACTORS):
        raise DataError(f"{source}: {len(complete)} complete rows; at least "
                        f"{len(FACTORS) + 1} are needed for {len(FACTORS)} factors")
    constant = [f for f in FACTORS if np.ptp(complete[f].to_numpy()) == 0.0]
    if constant:
        raise DataError(f"{source}: column(s) {', '.join(constant)} are constant")
    return LoadedData(complete, source, rows_read, rows_read - len(complete))


def load_csv(path: str | Path | None = None) -> LoadedData:
    """Read and validate a CSV; ``None`` or ``""`` reads the shipped synthetic dataset.

    Raises
    ------
    DataError
        When the file is unreadable or violates the policy of this module.
    """
    path = SHIPPED_CSV if path is None or str(path) == "" else Path(path)
    try:
        frame = pd.read_csv(path, dtype=str, skipinitialspace=True)
    except FileNotFoundError:
        raise DataError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise DataError(f"{path}: is a directory, not a CSV file") from None
    except pd.errors.EmptyDataError:
        raise DataError(f"{path}: empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, PermissionError) as exc:
        text = str(exc).strip()
        first = text.splitlines()[0] if text else type(exc).__name__
        raise DataError(f"{path}: cannot read CSV ({first})") from None
    return validate_frame(frame, str(path))
