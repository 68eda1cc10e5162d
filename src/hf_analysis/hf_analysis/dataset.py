"""Loading and validating a human-factors CSV (one row per participant).

Policy: the ten factor columns (:data:`~hf_analysis.factors.FACTORS`) must be present;
extra columns are ignored. Empty cells and NA/NaN are missing values: rows with any
missing factor are dropped and counted. Everything else is an error
(:class:`DataError`, a one-line message naming the column and, where one cell is the
cause, the data row): unreadable or empty file, a missing column, a non-numeric or
infinite cell, a column with no values, fewer complete rows than factors + 1 (the
covariance matrix would be singular), and data the statistics cannot be computed from in
floating point: a value so far out that the column's variance overflows (beyond
:data:`MAX_ABS`), a constant or nearly constant column (its spread below
:data:`MIN_RELATIVE_SPREAD` of its magnitude, or a variance that underflows), columns
that are linear combinations of each other (the correlation matrix is singular), and
columns whose scales differ so much that the covariance matrix in their units is singular
in floating point.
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


MAX_ABS = 1e150
"""Largest magnitude of a value: squares and cross products (covariances) stay finite."""
MIN_RELATIVE_SPREAD = 1e-9
"""Smallest standard deviation of a column relative to its largest magnitude: below it the
column's variations are lost in rounding (float64 keeps about 16 digits) and the
covariance matrix is singular in practice."""
MIN_CORRELATION_EIGENVALUE = 1e-10
"""Smallest eigenvalue of the correlation matrix: below it columns are linearly dependent."""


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
        raise DataError(
            f"column {name}: non-numeric value {column.iloc[row]!r} in data row {row + 1}"
        )
    values = numeric.to_numpy(dtype=float)
    out_of_range = np.flatnonzero(np.isinf(values) | (np.abs(values) > MAX_ABS))
    if out_of_range.size:
        row = int(out_of_range[0])
        if np.isinf(values[row]):
            raise DataError(
                f"column {name}: infinite value {column.iloc[row]!r} in data row {row + 1}"
            )
        raise DataError(
            f"column {name}: value {column.iloc[row]!r} in data row {row + 1} is "
            f"too large (beyond {MAX_ABS:g} the variance overflows)"
        )
    return numeric.astype(float)


def _check_spread(complete: pd.DataFrame, source: str) -> None:
    """Every column must vary well above its rounding error (DataError)."""
    constant = [f for f in FACTORS if np.ptp(complete[f].to_numpy()) == 0.0]
    if constant:
        raise DataError(f"{source}: column(s) {', '.join(constant)} are constant")
    for f in FACTORS:
        x = complete[f].to_numpy()
        std = float(np.std(x))
        magnitude = float(np.max(np.abs(x)))
        if std == 0.0:
            raise DataError(
                f"{source}: column {f}: its variance underflows (values of "
                f"magnitude {magnitude:.3g}): nothing to correlate"
            )
        if std < MIN_RELATIVE_SPREAD * magnitude:
            raise DataError(
                f"{source}: column {f} is nearly constant (standard deviation "
                f"{std:.3g} on values up to {magnitude:.3g}): nothing to correlate"
            )


def _check_independent(complete: pd.DataFrame, source: str) -> None:
    """No column may be a linear combination of the others (DataError)."""
    x = complete.to_numpy(dtype=float)
    z = (x - x.mean(axis=0)) / x.std(axis=0)
    corr = z.T @ z / len(z)
    eigenvalues, eigenvectors = np.linalg.eigh(corr)
    if eigenvalues[0] >= MIN_CORRELATION_EIGENVALUE:
        return
    names = list(complete.columns)
    off = np.abs(corr - np.eye(len(names)))
    i, j = np.unravel_index(int(np.argmax(off)), off.shape)
    if off[i, j] >= 1.0 - 1e-9:
        raise DataError(
            f"{source}: columns {names[i]} and {names[j]} are perfectly "
            f"correlated (r = {corr[i, j]:+.6f}): the covariance matrix is "
            f"singular"
        )
    weights = np.abs(eigenvectors[:, 0])
    involved = [names[k] for k in np.flatnonzero(weights >= 0.1 * weights.max())]
    raise DataError(
        f"{source}: columns {', '.join(involved)} are linearly dependent (the "
        f"correlation matrix is singular, smallest eigenvalue "
        f"{eigenvalues[0]:.2g})"
    )


def _check_scales(complete: pd.DataFrame, source: str) -> None:
    """Check that the covariance matrix in the data's own units is positive definite.

    It must be positive definite in floating point, as the Gaussian fits need it (DataError naming
    the columns whose scales differ too much).
    """
    x = complete.to_numpy(dtype=float)
    eigenvalues = np.linalg.eigvalsh(np.cov(x, rowvar=False))
    # scipy.stats.multivariate_normal's own test of a singular covariance
    if eigenvalues[0] > 1e6 * np.finfo(float).eps * np.abs(eigenvalues).max():
        return
    std = complete.std()
    big, small = std.idxmax(), std.idxmin()
    raise DataError(
        f"{source}: columns {big} (standard deviation {std[big]:.3g}) and "
        f"{small} ({std[small]:.3g}) differ in scale by {std[big] / std[small]:.2g}: "
        f"the covariance matrix is singular in floating point; give them in units "
        f"closer to each other"
    )


def validate_frame(frame: pd.DataFrame, source: str = "<data>") -> LoadedData:
    """Check a raw table against the policy of this module and keep the factor columns."""
    frame = frame.rename(columns=lambda c: str(c).strip())
    missing = [f for f in FACTORS if f not in frame.columns]
    if missing:
        raise DataError(
            f"{source}: missing column(s) {', '.join(missing)} (required: {', '.join(FACTORS)})"
        )
    rows_read = len(frame)
    if rows_read == 0:
        raise DataError(f"{source}: no data rows")
    numeric = pd.DataFrame({f: _to_numeric(frame[f], f) for f in FACTORS})
    empty = [f for f in FACTORS if numeric[f].isna().all()]
    if empty:
        raise DataError(f"{source}: column(s) {', '.join(empty)} have no values")
    complete = numeric.dropna().reset_index(drop=True)
    if len(complete) <= len(FACTORS):
        raise DataError(
            f"{source}: {len(complete)} complete rows; at least "
            f"{len(FACTORS) + 1} are needed for {len(FACTORS)} factors"
        )
    _check_spread(complete, source)
    _check_independent(complete, source)
    _check_scales(complete, source)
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
