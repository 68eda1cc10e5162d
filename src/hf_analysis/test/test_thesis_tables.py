"""The shipped dataset reproduces the published tables of chapter 4.

Reference numbers come from :mod:`hf_analysis.thesis_values` (typed in from the thesis).
Tolerances: table 4.3 r within 0.01, but 0.06 for pairs with WV, SV or DP (table 4.2
prints their variances 0.05, 0.04, 0.16 with two decimals, so a dataset with exactly that
covariance has correlations off by up to ~0.05, e.g. SV-DP 0.125 vs 0.07); eigenvalues
(table 4.4) within 0.03; PC1 (table 4.5) within 0.02 up to sign; table 4.7 within 0.03
up to column order and sign.
"""

from __future__ import annotations

import numpy as np
import pytest

from hf_analysis import thesis_values as tv
from hf_analysis.analysis import VISION_DEPTH
from hf_analysis.factors import FACTORS
from hf_analysis.pca import align_columns, principal_components, varimax


def _pearson_diffs(analysis, vision: bool) -> list[tuple[float, str, str]]:
    r = analysis.pearson
    out = []
    for a, b, r_thesis, *_ in tv.TABLE_4_3:
        if bool(VISION_DEPTH & {a, b}) == vision:
            out.append((abs(r.loc[a, b] - r_thesis), a, b))
    return out


def test_table_4_3_has_all_45_pairs():
    assert len({frozenset(row[:2]) for row in tv.TABLE_4_3}) == 45


def test_pearson_r_without_vision_and_depth_within_0_01(analysis):
    diffs = _pearson_diffs(analysis, vision=False)
    assert len(diffs) == 21
    assert max(diffs)[0] <= 0.01, max(diffs)


def test_pearson_r_with_vision_or_depth_within_0_06(analysis):
    diffs = _pearson_diffs(analysis, vision=True)
    assert len(diffs) == 24
    assert max(diffs)[0] <= 0.06, max(diffs)


def test_pearson_p_values_and_strengths_of_large_pairs(analysis):
    lookup = {frozenset((p.a, p.b)): p for p in analysis.pairs}
    for a, b, _, p_thesis, strength, *_ in tv.TABLE_4_3[:5]:
        ours = lookup[frozenset((a, b))]
        assert ours.pearson_strength == strength == "large"
        assert ours.pearson_p < 1e-8 and p_thesis < 1e-8


def test_eigenvalues_table_4_4_within_0_03(analysis):
    np.testing.assert_allclose(analysis.pca.eigenvalues, tv.TABLE_4_4[:, 0], atol=0.03)


def test_six_components_kept_for_85_percent(analysis):
    assert analysis.pca.n_components == tv.N_COMPONENTS_KEPT
    # the thesis: "the first six principal components explain 87.9 %"
    assert abs(100 * analysis.pca.cumulative[5] - tv.TABLE_4_4[5, 2]) < 0.5


def test_pc1_table_4_5_within_0_02_up_to_sign(analysis):
    pc1 = analysis.pca.eigenvectors[:, 0]
    sign = np.sign(pc1 @ tv.TABLE_4_5[:, 0])
    np.testing.assert_allclose(sign * pc1, tv.TABLE_4_5[:, 0], atol=0.02)


def _varimax_diff(rotated: np.ndarray) -> np.ndarray:
    aligned, order, _ = align_columns(rotated, tv.TABLE_4_7)
    assert sorted(order) == list(range(6))
    return np.abs(aligned - tv.TABLE_4_7)


def test_varimax_table_4_7_rows_without_vision_and_depth_within_0_03(analysis):
    rows = [i for i, f in enumerate(FACTORS) if f not in VISION_DEPTH]
    assert _varimax_diff(analysis.varimax.rotated)[rows].max() <= 0.03


@pytest.mark.xfail(
    strict=True,
    reason=(
        "known gap: WV on rotated PC6 is -0.288 vs the thesis' -0.243 (0.045); the table-4.2 "
        "rounding of the WV/SV/DP variances moves it, see the next test and the README"
    ),
)
def test_varimax_table_4_7_within_0_03(analysis):
    assert _varimax_diff(analysis.varimax.rotated).max() <= 0.03


def test_varimax_of_thesis_correlations_reproduces_table_4_7_within_0_03():
    """Fed the thesis' own table 4.3 correlations, the rotation matches all of table 4.7.

    This separates the method (eigenvectors + Kaiser-normalised varimax) from the dataset:
    the remaining gap above comes from the correlations implied by the rounded table 4.2.
    """
    corr = np.eye(len(FACTORS))
    for a, b, r, *_ in tv.TABLE_4_3:
        i, j = FACTORS.index(a), FACTORS.index(b)
        corr[i, j] = corr[j, i] = r
    eigval, eigvec = principal_components(corr)
    np.testing.assert_allclose(eigval, tv.TABLE_4_4[:, 0], atol=0.03)
    rotated, _ = varimax(eigvec[:, :6])
    assert _varimax_diff(rotated).max() <= 0.03


def test_groups_equal_thesis(analysis):
    assert {frozenset(g) for g in analysis.groups} == {frozenset(g) for g in tv.GROUPS}
    assert {frozenset(g) for g in analysis.groups} == {
        frozenset({"SpO", "SpV", "VP"}),
        frozenset({"GD", "FD"}),
        frozenset({"WV", "SV"}),
        frozenset({"RT"}),
        frozenset({"WM"}),
        frozenset({"DP"}),
    }


def test_comparison_in_results_agrees_with_tests(analysis):
    cmp = analysis.comparison
    assert cmp["groups_match"] and cmp["n_components_match"]
    for key in ("pearson_r_core", "pearson_r_vision_depth", "eigenvalues", "pc1"):
        assert cmp[key]["within_tolerance"], key
    assert cmp["varimax"]["at"] == ["WV", "PC6"]
