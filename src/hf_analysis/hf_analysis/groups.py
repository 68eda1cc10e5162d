"""Groups of jointly distributed factors, found from the data, and a test of their independence.

The thesis groups the factors whose pairwise Pearson correlation is large (|r| >= 0.5,
table 4.3) and treats the groups as independent, so that
``P(HF) = P(SpO, SpV, VP) P(GD, FD) P(WV, SV) P(RT) P(WM) P(DP)``. Here the groups are the
connected components of the graph whose edges are the large correlations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from hf_analysis.correlation import largest_abs

LARGE_R = 0.5
"""Cohen's threshold of a large correlation."""


def find_groups(corr: pd.DataFrame, threshold: float = LARGE_R) -> list[tuple[str, ...]]:
    """Return connected components of the graph with an edge where ``|r| >= threshold``.

    Groups are ordered by size (largest first), then by the position of their first factor;
    factors inside a group keep the column order.
    """
    if not 0.0 < threshold <= 1.0:
        raise ValueError(f"threshold must be in (0, 1], not {threshold}")
    adjacency = np.abs(corr.to_numpy()) >= threshold
    np.fill_diagonal(adjacency, False)
    _, labels = connected_components(csr_matrix(adjacency), directed=False)
    names = list(corr.columns)
    members: dict[int, list[int]] = {}
    for index, label in enumerate(labels):
        members.setdefault(int(label), []).append(index)
    ordered = sorted(members.values(), key=lambda idx: (-len(idx), idx[0]))
    return [tuple(names[i] for i in idx) for idx in ordered]


@dataclass(frozen=True)
class IndependenceTest:
    """Likelihood-ratio test of block-diagonal (independent groups) vs full covariance."""

    statistic: float
    df: int
    p_value: float
    log_det_ratio: float
    largest_cross_group: tuple[str, str, float]


def independence_test(data: pd.DataFrame, groups: list[tuple[str, ...]]) -> IndependenceTest:
    """Test that the groups are mutually independent (Gaussian model).

    Uses the likelihood-ratio statistic for independence of sets of variables with Box's
    correction (Anderson, *An Introduction to Multivariate Statistical Analysis*, 3rd ed.,
    section 9.4), for ``n`` observations: ``-m ln(|R| / prod |R_gg|)`` with
    ``m = n - 3/2 - (p^3 - sum p_g^3) / (3 (p^2 - sum p_g^2))``, asymptotically chi-square
    with ``(p^2 - sum p_g^2) / 2`` degrees of freedom. With every group a single factor it
    is Bartlett's test of sphericity, ``-(n - 1 - (2 p + 5) / 6) ln |R|``.
    """
    columns = [c for g in groups for c in g]
    corr = data[columns].corr().to_numpy()
    n, p = len(data), len(columns)
    sizes = np.array([len(g) for g in groups])
    _, logdet_full = np.linalg.slogdet(corr)
    logdet_blocks, start = 0.0, 0
    group_of = np.empty(p, dtype=int)
    for k, size in enumerate(sizes):
        block = corr[start : start + size, start : start + size]
        logdet_blocks += np.linalg.slogdet(block)[1]
        group_of[start : start + size] = k
        start += size
    log_ratio = float(logdet_full - logdet_blocks)
    f2 = p**2 - int(np.sum(sizes**2))
    cross = group_of[:, None] != group_of[None, :]
    largest = largest_abs(pd.DataFrame(corr, index=columns, columns=columns), cross)
    if f2 == 0:
        return IndependenceTest(0.0, 0, 1.0, log_ratio, largest)
    f3 = p**3 - int(np.sum(sizes**3))
    m = n - 1.5 - f3 / (3.0 * f2)
    statistic = max(-m * log_ratio, 0.0)
    df = f2 // 2
    return IndependenceTest(
        float(statistic), df, float(stats.chi2.sf(statistic, df)), log_ratio, largest
    )
