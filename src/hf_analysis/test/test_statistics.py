"""Units of the analysis: Cohen labels, groups from a correlation graph, PCA, varimax, the
independence test."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hf_analysis.correlation import cohen_strength, pair_tests
from hf_analysis.groups import find_groups, independence_test
from hf_analysis.pca import align_columns, n_components_for, varimax


@pytest.mark.parametrize(
    ("r", "label"),
    [
        (0.05, "negligible"),
        (-0.0009, "negligible"),
        (0.10, "small"),
        (-0.29, "small"),
        (0.30, "medium"),
        (-0.49, "medium"),
        (0.50, "large"),
        (-0.97, "large"),
    ],
)
def test_cohen_strength(r, label):
    assert cohen_strength(r) == label


def test_pair_tests_match_scipy(shipped):
    tests = pair_tests(shipped.frame)
    assert len(tests) == 45
    t = next(t for t in tests if (t.a, t.b) == ("RT", "SpO"))
    x, y = shipped.frame["RT"], shipped.frame["SpO"]
    assert t.pearson_p == pytest.approx(stats.pearsonr(x, y).pvalue)
    assert t.spearman_rho == pytest.approx(stats.spearmanr(x, y).statistic)


def test_groups_are_connected_components_not_cliques():
    names = ["a", "b", "c", "d"]
    corr = pd.DataFrame(np.eye(4), index=names, columns=names)
    corr.loc["a", "b"] = corr.loc["b", "a"] = 0.6  # a-b and b-c large, a-c small
    corr.loc["b", "c"] = corr.loc["c", "b"] = -0.7
    corr.loc["a", "c"] = corr.loc["c", "a"] = 0.2
    assert find_groups(corr) == [("a", "b", "c"), ("d",)]
    assert find_groups(corr, threshold=0.65) == [("b", "c"), ("a",), ("d",)]


def test_independence_test_accepts_independent_and_rejects_dependent_groups():
    rng = np.random.default_rng(1)
    x = pd.DataFrame(rng.standard_normal((400, 4)), columns=list("abcd"))
    assert independence_test(x, [("a", "b"), ("c", "d")]).p_value > 0.01
    x["c"] = x["a"] + 0.5 * x["c"]
    result = independence_test(x, [("a", "b"), ("c", "d")])
    assert result.p_value < 1e-6 and result.df == 4
    assert {result.largest_cross_group[0], result.largest_cross_group[1]} == {"a", "c"}


def test_independence_of_single_factors_is_bartletts_sphericity_test():
    # The closed form of Bartlett's test of sphericity (Bartlett 1951), as in
    # factor_analyzer's calculate_bartlett_sphericity: -(n - 1 - (2p + 5)/6) ln|R|.
    rng = np.random.default_rng(7)
    x = pd.DataFrame(rng.standard_normal((93, 10)), columns=[f"f{i}" for i in range(10)])
    x["f1"] += 0.3 * x["f0"]
    n, p = x.shape
    bartlett = -(n - 1 - (2 * p + 5) / 6) * np.linalg.slogdet(x.corr().to_numpy())[1]
    result = independence_test(x, [(c,) for c in x.columns])
    assert result.statistic == pytest.approx(bartlett, rel=1e-12)
    assert result.df == p * (p - 1) // 2
    assert result.p_value == pytest.approx(stats.chi2.sf(bartlett, p * (p - 1) // 2))


def test_independence_test_of_shipped_groups(analysis):
    # RT correlates with SpO/SpV/VP/WV at |r| ~ 0.4: the factorisation is rejected
    ind = analysis.independence
    assert ind.df == (100 - (9 + 4 + 4 + 1 + 1 + 1)) // 2
    assert ind.p_value < 1e-3
    assert abs(ind.largest_cross_group[2]) < 0.5


def test_n_components_rule():
    cum = np.array([0.34, 0.52, 0.64, 0.74, 0.82, 0.88, 0.92, 1.0])
    assert n_components_for(cum, 0.85) == 6
    assert n_components_for(cum, 0.80) == 5
    assert n_components_for(cum, 1.0) == 8


def test_varimax_is_an_orthogonal_rotation_with_kaiser_normalisation(analysis):
    a = analysis.pca.eigenvectors[:, :6]
    rotated, rotation = varimax(a)
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(6), atol=1e-8)
    np.testing.assert_allclose(a @ rotation, rotated, atol=1e-8)
    # row communalities are invariant under the rotation
    np.testing.assert_allclose((rotated**2).sum(1), (a**2).sum(1), atol=1e-10)
    # normalised and raw varimax reach different optima on these rows
    raw, _ = varimax(a, normalize=False)
    assert np.abs(np.abs(raw).max(0) - np.abs(rotated).max(0)).max() > 1e-4


def test_align_columns_undoes_permutation_and_sign():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.standard_normal((6, 3)))
    shuffled = q[:, [2, 0, 1]] * np.array([-1, 1, -1])
    aligned, order, signs = align_columns(shuffled, q)
    np.testing.assert_allclose(aligned, q)
    assert list(order) == [1, 2, 0] and list(signs) == [1, -1, -1]
