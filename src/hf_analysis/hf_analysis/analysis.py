"""The whole chapter-4 analysis of one dataset, and its comparison with the thesis tables."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from hf_analysis import thesis_values as tv
from hf_analysis.correlation import (
    PairTest,
    covariance,
    pair_tests,
    pearson_matrix,
)
from hf_analysis.dataset import DataError, LoadedData
from hf_analysis.factors import FACTORS
from hf_analysis.groups import LARGE_R, IndependenceTest, find_groups, independence_test
from hf_analysis.joint import FactorisedJoint
from hf_analysis.pca import (
    DEFAULT_CUMULATIVE,
    PCAResult,
    VarimaxResult,
    align_columns,
    pca,
    rotate_components,
)

VISION_DEPTH = frozenset({"WV", "SV", "DP"})
"""Factors whose table-4.2 variances are printed with two decimals only (0.05, 0.04, 0.16)."""

TOLERANCES = {
    "pearson_r_core": 0.01,
    "pearson_r_vision_depth": 0.06,
    "eigenvalues": 0.03,
    "pc1": 0.02,
    "varimax": 0.03,
}
"""Agreement with the thesis expected of the shipped dataset (see the package README)."""


@dataclass
class Analysis:
    """Every result of chapter 4 for one dataset."""

    data: LoadedData
    covariance: pd.DataFrame
    pearson: pd.DataFrame
    pairs: list[PairTest]
    groups: list[tuple[str, ...]]
    group_threshold: float
    independence: IndependenceTest
    model: FactorisedJoint
    full_gaussian_log_likelihood: float
    pca: PCAResult
    varimax: VarimaxResult
    comparison: dict[str, Any] = field(default_factory=dict)

    @property
    def factors(self) -> list[str]:
        """Factor names in table order."""
        return list(self.covariance.columns)


def _full_gaussian_log_likelihood(x: np.ndarray) -> float:
    from scipy import stats

    return float(
        np.sum(stats.multivariate_normal(x.mean(axis=0), np.cov(x, rowvar=False)).logpdf(x))
    )


def run_analysis(
    data: LoadedData,
    group_threshold: float = LARGE_R,
    cumulative: float = DEFAULT_CUMULATIVE,
    kind: str = "gaussian",
    n_rotated: int | None = None,
) -> Analysis:
    """Run tables 4.2-4.8, the factor groups, the joint model and the thesis comparison.

    Parameters
    ----------
    data
        A validated dataset (:func:`hf_analysis.dataset.load_csv`).
    group_threshold
        ``|r|`` at or above which two factors are joined into one group.
    cumulative
        Share of variance the kept principal components must explain.
    kind
        ``"gaussian"`` or ``"kde"``: the distribution fitted per group.
    n_rotated
        Components rotated by varimax; ``None`` = the number kept by ``cumulative``.

    Raises
    ------
    DataError
        A numerical failure the input checks of :mod:`hf_analysis.dataset` did not foresee
        (a singular matrix, no convergence), in one line.
    """
    try:
        return _run_analysis(data, group_threshold, cumulative, kind, n_rotated)
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
        text = str(exc).strip().splitlines()
        raise DataError(
            f"{data.source}: the analysis failed numerically "
            f"({type(exc).__name__}: {text[0] if text else 'no detail'})"
        ) from None


def _run_analysis(
    data: LoadedData, group_threshold: float, cumulative: float, kind: str, n_rotated: int | None
) -> Analysis:
    frame = data.frame[list(FACTORS)]
    pearson = pearson_matrix(frame)
    groups = find_groups(pearson, group_threshold)
    result = pca(frame, cumulative)
    n_rot = result.n_components if n_rotated is None else n_rotated
    n_rot = max(n_rot, 2)
    analysis = Analysis(
        data=data,
        covariance=covariance(frame),
        pearson=pearson,
        pairs=pair_tests(frame),
        groups=groups,
        group_threshold=group_threshold,
        independence=independence_test(frame, groups),
        model=FactorisedJoint.fit(frame, groups, kind),
        full_gaussian_log_likelihood=_full_gaussian_log_likelihood(frame.to_numpy(float)),
        pca=result,
        varimax=rotate_components(frame, result, n_rot),
    )
    analysis.comparison = compare_with_thesis(analysis)
    return analysis


def _max_diff(ours: np.ndarray, theirs: np.ndarray, names: list[str]) -> dict[str, Any]:
    diff = np.abs(ours - theirs)
    i, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
    return {"max_abs_diff": float(diff[i, j]), "at": [names[i], f"PC{j + 1}"]}


def compare_with_thesis(analysis: Analysis) -> dict[str, Any]:
    """Largest differences between this analysis and tables 4.3-4.7, with the tolerances."""
    lookup = {frozenset((p.a, p.b)): p for p in analysis.pairs}
    core, vision = [], []
    strength_agree = 0
    for row in tv.TABLE_4_3:
        ours = lookup[frozenset(row[:2])]
        diff = abs(ours.pearson_r - row[2])
        (vision if VISION_DEPTH & set(row[:2]) else core).append((diff, row[0], row[1]))
        thesis_label = row[4].lower()
        strength_agree += ours.pearson_strength == thesis_label or (
            thesis_label == "small" and ours.pearson_strength == "negligible"
        )
    names = analysis.factors
    ev = analysis.pca.eigenvalues
    pc1_aligned, _, _ = align_columns(
        analysis.pca.eigenvectors[:, :1], tv.TABLE_4_5[:, :1], permute=False
    )
    out: dict[str, Any] = {"tolerances": dict(TOLERANCES)}
    for key, items in (("pearson_r_core", core), ("pearson_r_vision_depth", vision)):
        worst = max(items)
        out[key] = {"max_abs_diff": float(worst[0]), "at": [worst[1], worst[2]]}
    n_ev = min(len(ev), len(tv.TABLE_4_4))
    ev_diff = np.abs(ev[:n_ev] - tv.TABLE_4_4[:n_ev, 0])
    out["eigenvalues"] = {
        "max_abs_diff": float(ev_diff.max()),
        "at": [f"PC{int(np.argmax(ev_diff)) + 1}"],
    }
    out["pc1"] = _max_diff(pc1_aligned, tv.TABLE_4_5[:, :1], names)
    rotated = analysis.varimax.rotated
    if rotated.shape[1] == tv.TABLE_4_7.shape[1]:
        aligned, order, _ = align_columns(rotated, tv.TABLE_4_7)
        out["varimax"] = _max_diff(aligned, tv.TABLE_4_7, names)
        out["varimax"]["column_order"] = [int(o) + 1 for o in order]
        rows = [i for i, f in enumerate(names) if f not in VISION_DEPTH]
        out["varimax_rows_without_vision_depth"] = _max_diff(
            aligned[rows], tv.TABLE_4_7[rows], [names[i] for i in rows]
        )
    else:
        out["varimax"] = {"max_abs_diff": None, "at": None, "column_order": None}
        out["varimax_rows_without_vision_depth"] = {"max_abs_diff": None, "at": None}
    for key, tol in TOLERANCES.items():
        value = out[key]["max_abs_diff"]
        out[key]["within_tolerance"] = value is not None and value <= tol
    out["groups_match"] = {frozenset(g) for g in analysis.groups} == {
        frozenset(g) for g in tv.GROUPS
    }
    out["n_components_match"] = analysis.pca.n_components == tv.N_COMPONENTS_KEPT
    out["pearson_strength_agreement"] = {"agree": int(strength_agree), "of": len(tv.TABLE_4_3)}
    return out


def summary(analysis: Analysis) -> dict[str, Any]:
    """Return a short JSON-ready digest (what the node logs and publishes)."""
    ind = analysis.independence
    return {
        "source": analysis.data.source,
        "rows_used": len(analysis.data.frame),
        "rows_dropped_nan": analysis.data.rows_dropped_nan,
        "groups": [list(g) for g in analysis.groups],
        "independence_p_value": ind.p_value,
        "largest_cross_group_r": {
            "a": ind.largest_cross_group[0],
            "b": ind.largest_cross_group[1],
            "r": ind.largest_cross_group[2],
        },
        "eigenvalues": [round(float(v), 4) for v in analysis.pca.eigenvalues],
        "n_components": analysis.pca.n_components,
        "cumulative_kept": float(analysis.pca.cumulative[analysis.pca.n_components - 1]),
        "log_likelihood": analysis.model.log_likelihood(analysis.data.frame),
        "thesis_within_tolerance": all(
            analysis.comparison[k]["within_tolerance"] for k in TOLERANCES
        ),
        "groups_match_thesis": analysis.comparison["groups_match"],
    }
