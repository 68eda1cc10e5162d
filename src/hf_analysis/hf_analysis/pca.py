"""PCA of the standardised factors (tables 4.4-4.6) and varimax rotation (tables 4.7, 4.8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment
from statsmodels.multivariate.factor_rotation import rotate_factors

DEFAULT_CUMULATIVE = 0.85
"""Keep the smallest number of components explaining at least this share of variance."""


@dataclass(frozen=True)
class PCAResult:
    """Principal components of the correlation matrix (the standardised data)."""

    eigenvalues: np.ndarray  # descending, table 4.4
    proportion: np.ndarray  # eigenvalue / p
    cumulative: np.ndarray
    eigenvectors: np.ndarray  # p x p, columns = PCs, table 4.5
    score_correlation: np.ndarray  # corr(factor i, score j), table 4.6
    n_components: int  # kept by the cumulative-variance rule
    threshold: float
    scores: np.ndarray  # n x p


def standardise(x: np.ndarray) -> np.ndarray:
    """Subtract the column means and divide by the column SDs (ddof=1)."""
    return (x - x.mean(axis=0)) / x.std(axis=0, ddof=1)


def orient(vectors: np.ndarray) -> np.ndarray:
    """Fix the sign of each column so that its entry of largest magnitude is positive."""
    idx = np.argmax(np.abs(vectors), axis=0)
    signs = np.sign(vectors[idx, np.arange(vectors.shape[1])])
    return vectors * np.where(signs == 0, 1.0, signs)


def n_components_for(cumulative: np.ndarray, threshold: float) -> int:
    """Smallest ``k`` with ``cumulative[k-1] >= threshold`` (cumulative as a fraction)."""
    if not 0.0 < threshold <= 1.0:
        raise ValueError(f"cumulative threshold must be in (0, 1], not {threshold}")
    return int(np.argmax(cumulative >= threshold - 1e-12) + 1)


def cross_correlation(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``corr(x[:, i], y[:, j])`` for all column pairs."""
    xs, ys = standardise(x), standardise(y)
    return xs.T @ ys / (len(x) - 1)


def principal_components(corr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (descending) and oriented eigenvectors (columns) of a correlation matrix."""
    eigval, eigvec = np.linalg.eigh(np.asarray(corr, dtype=float))
    order = np.argsort(eigval)[::-1]
    return eigval[order], orient(eigvec[:, order])


def pca(data: pd.DataFrame, threshold: float = DEFAULT_CUMULATIVE) -> PCAResult:
    """PCA of the standardised data: eigen-decomposition of the correlation matrix."""
    x = data.to_numpy(float)
    z = standardise(x)
    eigval, eigvec = principal_components(np.corrcoef(x, rowvar=False))
    proportion = eigval / eigval.sum()
    cumulative = np.cumsum(proportion)
    scores = z @ eigvec
    return PCAResult(
        eigval,
        proportion,
        cumulative,
        eigvec,
        cross_correlation(x, scores),
        n_components_for(cumulative, threshold),
        threshold,
        scores,
    )


@dataclass(frozen=True)
class VarimaxResult:
    """Varimax rotation of the first ``k`` eigenvector columns."""

    rotated: np.ndarray  # p x k, table 4.7
    rotation: np.ndarray  # k x k orthogonal, rotated = eigenvectors[:, :k] @ rotation
    score_correlation: np.ndarray  # corr(factor i, rotated score j), table 4.8
    scores: np.ndarray  # n x k


def varimax(loadings: np.ndarray, normalize: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Varimax rotation; with ``normalize`` the rows are Kaiser-normalised first.

    statsmodels' ``rotate_factors(A, "varimax")`` rotates ``A`` as given; R's
    ``varimax(normalize=TRUE)`` divides each row by its norm, rotates and scales back,
    which is what this does around the statsmodels call.
    """
    a = np.asarray(loadings, dtype=float)
    norms = np.sqrt((a**2).sum(axis=1)) if normalize else np.ones(len(a))
    norms = np.where(norms == 0.0, 1.0, norms)
    rotated, rotation = rotate_factors(a / norms[:, None], "varimax")
    return rotated * norms[:, None], rotation


def rotate_components(data: pd.DataFrame, result: PCAResult, k: int | None = None) -> VarimaxResult:
    """Varimax (Kaiser-normalised) rotation of PC1..PCk, columns ordered by rotated variance.

    Each column's sign is fixed so that its largest-magnitude coefficient is positive.
    """
    k = result.n_components if k is None else k
    if not 2 <= k <= len(result.eigenvalues):
        raise ValueError(
            f"number of rotated components must be in [2, {len(result.eigenvalues)}], not {k}"
        )
    x = data.to_numpy(float)
    rotated, rotation = varimax(result.eigenvectors[:, :k])
    corr = np.corrcoef(x, rowvar=False)
    variance = np.einsum("ij,ik,kj->j", rotated, corr, rotated)
    order = np.argsort(variance)[::-1]
    rotated, rotation = rotated[:, order], rotation[:, order]
    signs = np.sign(rotated[np.argmax(np.abs(rotated), axis=0), np.arange(k)])
    rotated, rotation = rotated * signs, rotation * signs
    scores = standardise(x) @ rotated
    return VarimaxResult(rotated, rotation, cross_correlation(x, scores), scores)


def align_columns(
    ours: np.ndarray, reference: np.ndarray, permute: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reorder and flip the columns of ``ours`` to best match ``reference``.

    Columns are matched by the largest total ``|cosine|`` (Hungarian assignment) when
    ``permute``, else kept in order; each matched column takes the sign of its reference.

    Returns
    -------
    aligned, order, signs
        ``aligned[:, j] = signs[j] * ours[:, order[j]]``.
    """
    k = reference.shape[1]
    if permute:
        cos = np.abs(reference.T @ ours)
        _, order = linear_sum_assignment(-cos)
    else:
        order = np.arange(k)
    picked = ours[:, order]
    signs = np.sign(np.sum(picked * reference, axis=0))
    signs = np.where(signs == 0, 1.0, signs)
    return picked * signs, order, signs
