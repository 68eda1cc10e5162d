"""Figures of chapter 4 (matplotlib, Agg backend).

Histograms with fitted PDFs (figure 4.2), correlation heatmap, scree plot and loading plot.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import stats

from hf_analysis.factors import INFO_BY_NAME
from hf_analysis.pca import PCAResult, VarimaxResult

DPI = 110


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def histograms(data: pd.DataFrame, path: Path, bins: int = 12) -> Path:
    """Histogram and fitted normal PDF of each factor in a 2 x 5 grid (figure 4.2)."""
    fig, axes = plt.subplots(2, 5, figsize=(15, 6), constrained_layout=True)
    for ax, name in zip(axes.ravel(), data.columns, strict=False):
        x = data[name].to_numpy(float)
        ax.hist(x, bins=bins, density=True, color="#9ecae1", edgecolor="#3182bd")
        grid = np.linspace(x.min() - 0.1 * np.ptp(x), x.max() + 0.1 * np.ptp(x), 200)
        ax.plot(grid, stats.norm.pdf(grid, x.mean(), x.std(ddof=1)), color="#de2d26", lw=2)
        ax.set_title(name)
        unit = INFO_BY_NAME[name].unit if name in INFO_BY_NAME else ""
        ax.set_xlabel(unit, fontsize=8)
        ax.set_ylabel("density", fontsize=8)
    fig.suptitle("Histogram and fitted normal PDF of the human factors")
    return _save(fig, path)


def correlation_heatmap(corr: pd.DataFrame, path: Path) -> Path:
    """Pearson correlation matrix as an annotated heatmap (table 4.3)."""
    fig, ax = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    image = ax.imshow(corr.to_numpy(), cmap="RdBu_r", vmin=-1, vmax=1)
    names = list(corr.columns)
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(names)), names)
    for i in range(len(names)):
        for j in range(len(names)):
            value = corr.iat[i, j]
            ax.text(
                j,
                i,
                f"{value:.2f}",
                ha="center",
                va="center",
                fontsize=7,
                color="white" if abs(value) > 0.6 else "black",
            )
    fig.colorbar(image, ax=ax, label="Pearson r")
    ax.set_title("Pearson correlation of the human factors")
    return _save(fig, path)


def scree_plot(result: PCAResult, path: Path) -> Path:
    """Eigenvalues and cumulative proportion of variance (table 4.4)."""
    k = np.arange(1, len(result.eigenvalues) + 1)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.bar(k, result.eigenvalues, color="#9ecae1", edgecolor="#3182bd", label="eigenvalue")
    ax.axhline(1.0, color="grey", ls=":", lw=1)
    ax.set_xlabel("principal component")
    ax.set_ylabel("eigenvalue")
    ax.set_xticks(k)
    twin = ax.twinx()
    twin.plot(k, 100 * result.cumulative, "o-", color="#de2d26", label="cumulative %")
    twin.axhline(100 * result.threshold, color="#de2d26", ls="--", lw=1)
    twin.axvline(result.n_components, color="#de2d26", ls="--", lw=1)
    twin.set_ylabel("cumulative variance, %")
    twin.set_ylim(0, 105)
    ax.set_title(
        f"Scree plot: {result.n_components} components kept "
        f"(cumulative >= {100 * result.threshold:.0f} %)"
    )
    return _save(fig, path)


def loading_plot(names: list[str], result: PCAResult, rotated: VarimaxResult, path: Path) -> Path:
    """Factor correlations with PC1/PC2 (table 4.6) and the rotated coefficients (table 4.7)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
    theta = np.linspace(0, 2 * np.pi, 200)
    left.plot(np.cos(theta), np.sin(theta), color="grey", lw=0.8)
    c = result.score_correlation
    for i, name in enumerate(names):
        left.arrow(
            0, 0, c[i, 0], c[i, 1], color="#3182bd", head_width=0.02, length_includes_head=True
        )
        left.annotate(
            name, (c[i, 0], c[i, 1]), fontsize=9, xytext=(3, 3), textcoords="offset points"
        )
    left.set_aspect("equal")
    left.set_xlim(-1.1, 1.1)
    left.set_ylim(-1.1, 1.1)
    left.axhline(0, color="grey", lw=0.5)
    left.axvline(0, color="grey", lw=0.5)
    left.set_xlabel(f"corr with PC1 ({100 * result.proportion[0]:.1f} %)")
    left.set_ylabel(f"corr with PC2 ({100 * result.proportion[1]:.1f} %)")
    left.set_title("Loading plot")
    k = rotated.rotated.shape[1]
    image = right.imshow(rotated.rotated, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    right.set_xticks(range(k), [f"RC{j + 1}" for j in range(k)])
    right.set_yticks(range(len(names)), names)
    for i in range(len(names)):
        for j in range(k):
            right.text(j, i, f"{rotated.rotated[i, j]:.2f}", ha="center", va="center", fontsize=8)
    fig.colorbar(image, ax=right, label="coefficient")
    right.set_title("Varimax-rotated coefficients")
    return _save(fig, path)
