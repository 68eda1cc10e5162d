"""The shipped synthetic dataset and the input policy for bad CSVs."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hf_analysis import thesis_values as tv
from hf_analysis.dataset import SHIPPED_META, DataError, load_csv
from hf_analysis.factors import FACTORS
from hf_analysis.make_dataset import MEANS, SEED, make_dataset, nearest_positive_definite


def test_shipped_covariance_equals_symmetrised_table_4_2(shipped):
    assert len(shipped.frame) == tv.N_PARTICIPANTS
    assert list(shipped.frame.columns) == list(FACTORS)
    cov = np.cov(shipped.values, rowvar=False, ddof=1)
    np.testing.assert_allclose(cov, tv.symmetrised_table_4_2(), rtol=0, atol=1e-9)


def test_symmetrised_table_is_positive_definite_without_projection():
    target = tv.symmetrised_table_4_2()
    assert np.linalg.eigvalsh(target).min() > 0
    projected, changed = nearest_positive_definite(target)
    assert not changed and projected is target


def test_projection_fixes_an_indefinite_matrix():
    bad = np.array([[1.0, 1.2], [1.2, 1.0]])
    fixed, changed = nearest_positive_definite(bad)
    assert changed and np.linalg.eigvalsh(fixed).min() > 0


def test_regeneration_reproduces_the_shipped_csv(shipped):
    fresh = make_dataset(SEED)
    np.testing.assert_allclose(fresh.to_numpy(), shipped.values, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(fresh.mean().to_numpy(), [MEANS[f] for f in FACTORS], atol=1e-9)


def test_metadata_labels_the_data_synthetic():
    meta = json.loads(SHIPPED_META.read_text())
    assert meta["synthetic"] is True and meta["seed"] == SEED and meta["rows"] == 93
    assert set(meta["columns"]) == set(FACTORS)
    assert all(meta["columns"][f]["unit"] for f in FACTORS)


def _write(tmp_path, frame: pd.DataFrame, name: str = "in.csv"):
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


@pytest.fixture
def good(shipped) -> pd.DataFrame:
    return shipped.frame.copy()


def test_extra_columns_are_ignored(tmp_path, good):
    good.insert(0, "participant", range(len(good)))
    loaded = load_csv(_write(tmp_path, good))
    assert list(loaded.frame.columns) == list(FACTORS)


def test_rows_with_nan_are_dropped_and_counted(tmp_path, good):
    good.loc[[3, 10], "WM"] = np.nan
    good.loc[10, "RT"] = np.nan
    loaded = load_csv(_write(tmp_path, good))
    assert loaded.rows_read == 93 and loaded.rows_dropped_nan == 2
    assert len(loaded.frame) == 91


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda f: f.drop(columns=["SpV"]), "missing column(s) SpV"),
        (
            lambda f: f.astype(object).assign(GD=lambda g: g.GD.where(g.index != 4, "abc")),
            "non-numeric value 'abc' in data row 5",
        ),
        (lambda f: f.assign(FD=7.0), "FD are constant"),
        (lambda f: f.head(10), "10 complete rows; at least 11"),
        (lambda f: f.assign(DP=np.nan), "DP have no values"),
        (lambda f: f.assign(RT=lambda g: g.RT.where(g.index != 0, np.inf)), "infinite"),
        (lambda f: f.head(0), "no data rows"),
    ],
)
def test_bad_input_is_a_clear_error(tmp_path, good, mutate, message):
    with pytest.raises(DataError) as info:
        load_csv(_write(tmp_path, mutate(good)))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_empty_and_missing_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(DataError, match="empty file"):
        load_csv(empty)
    with pytest.raises(DataError, match="no such file"):
        load_csv(tmp_path / "absent.csv")


def _cell(column: str, row: int, value):
    """Replace one cell (0-based ``row``, i.e. data row ``row + 1``)."""
    return lambda f: f.astype(object).assign(
        **{column: lambda g: g[column].where(g.index != row, value)}
    )


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (_cell("SpV", 4, "1e308"), "column SpV: value '1e308' in data row 5 is too large"),
        (_cell("SpV", 4, "-1e200"), "column SpV: value '-1e200' in data row 5 is too large"),
        (_cell("WM", 7, "1e309"), "column WM: infinite value '1e309' in data row 8"),
        (_cell("WM", 7, "-inf"), "column WM: infinite value '-inf' in data row 8"),
        (
            lambda f: f.assign(VP=lambda g: 5.0 + 1e-14 * (g.index % 2)),
            "column VP is nearly constant",
        ),
        (lambda f: f.assign(VP=lambda g: g.VP * 1e-300), "column VP: its variance underflows"),
        (lambda f: f.assign(WM=lambda g: g.VP), "columns VP and WM are perfectly correlated"),
        (
            lambda f: f.assign(GD=lambda g: g.VP + 2 * g.WM),
            "columns VP, WM, GD are linearly dependent",
        ),
        (
            lambda f: f.assign(VP=lambda g: g.VP * 1e140, WM=lambda g: g.WM * 1e-140),
            "columns VP (standard deviation",
        ),
    ],
)
def test_data_the_statistics_cannot_handle_is_a_clear_error(tmp_path, good, mutate, message):
    with pytest.raises(DataError) as info:
        load_csv(_write(tmp_path, mutate(good)))
    assert message in str(info.value)
    assert "\n" not in str(info.value)
