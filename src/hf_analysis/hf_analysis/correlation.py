"""Covariance (table 4.2) and Pearson / Spearman tests with Cohen strength (table 4.3)."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats


def covariance(data: pd.DataFrame) -> pd.DataFrame:
    """Sample covariance (ddof=1), table 4.2."""
    return data.cov(ddof=1)


def pearson_matrix(data: pd.DataFrame) -> pd.DataFrame:
    """Pearson correlation matrix (the covariance of the standardised data)."""
    return data.corr(method="pearson")


def cohen_strength(r: float) -> str:
    """Cohen's label of a correlation: large >= 0.50, medium 0.30-0.49, small 0.10-0.29.

    Below 0.10 the label is ``"negligible"`` (the thesis prints those as "Small").
    Boundaries use the two-decimal value as the thesis does (0.295 counts as medium).
    """
    a = round(abs(float(r)), 2)
    if a >= 0.50:
        return "large"
    if a >= 0.30:
        return "medium"
    if a >= 0.10:
        return "small"
    return "negligible"


@dataclass(frozen=True)
class PairTest:
    """Pearson and Spearman tests of one factor pair (one row of table 4.3)."""

    a: str
    b: str
    pearson_r: float
    pearson_p: float
    pearson_strength: str
    spearman_rho: float
    spearman_p: float
    spearman_strength: str


def pair_tests(data: pd.DataFrame) -> list[PairTest]:
    """Both tests for every pair of columns (45 pairs for 10 factors), in column order."""
    out = []
    for a, b in combinations(data.columns, 2):
        x, y = data[a].to_numpy(), data[b].to_numpy()
        pr = stats.pearsonr(x, y)
        sr = stats.spearmanr(x, y)
        out.append(
            PairTest(
                a,
                b,
                float(pr.statistic),
                float(pr.pvalue),
                cohen_strength(pr.statistic),
                float(sr.statistic),
                float(sr.pvalue),
                cohen_strength(sr.statistic),
            )
        )
    return out


def pairs_frame(tests: list[PairTest]) -> pd.DataFrame:
    """Return the pair tests as a table (one row per pair)."""
    return pd.DataFrame([t.__dict__ for t in tests])


def largest_abs(matrix: pd.DataFrame, mask: np.ndarray | None = None) -> tuple[str, str, float]:
    """Return the off-diagonal entry of largest magnitude (restricted to ``mask`` if given)."""
    values = matrix.to_numpy(copy=True)
    allowed = ~np.eye(len(values), dtype=bool) if mask is None else mask.copy()
    np.fill_diagonal(allowed, False)
    if not allowed.any():
        return "", "", 0.0
    masked = np.where(allowed, np.abs(values), -1.0)
    i, j = np.unravel_index(int(np.argmax(masked)), masked.shape)
    return str(matrix.index[i]), str(matrix.columns[j]), float(values[i, j])
