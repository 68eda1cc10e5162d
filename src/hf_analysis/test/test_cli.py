"""The ``hf_analysis`` command line end to end, in subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "hf_analysis.cli"]


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("hf_out")
    result = _run("analyze", "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def test_analyze_writes_report_tables_figures_and_results(out_dir):
    for name in (
        "report.md",
        "results.json",
        "model.json",
        "fig_4_2_histograms.png",
        "correlation_heatmap.png",
        "scree.png",
        "loadings.png",
        "table_4_3_correlation_tests.csv",
        "table_4_7_varimax.csv",
    ):
        assert (out_dir / name).stat().st_size > 0, name
    results = json.loads((out_dir / "results.json").read_text())
    assert results["input"]["rows_used"] == 93
    assert results["pca"]["n_components"] == 6
    assert len(results["pairs"]) == 45
    assert results["groups"]["groups"][0] == ["SpO", "SpV", "VP"]
    assert "Table 4.7" in (out_dir / "report.md").read_text()


def test_infer_prints_conditional_prediction(out_dir):
    result = _run("infer", "--model", str(out_dir), "--given", "RT=310,SpO=22", "--json")
    assert result.returncode == 0, result.stderr
    pred = {p["factor"]: p for p in json.loads(result.stdout)}
    assert pred["SpV"]["source"] == "conditional" and pred["GD"]["source"] == "marginal"
    assert pred["SpV"]["lower"] < pred["SpV"]["mean"] < pred["SpV"]["upper"]
    table = _run("infer", "--model", str(out_dir), "--given", "RT=310,SpO=22")
    assert table.returncode == 0 and "95 % interval" in table.stdout
    assert "SpV" in table.stdout and "conditional" in table.stdout


def _assert_clean_error(result: subprocess.CompletedProcess, text: str) -> None:
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], result.stderr


@pytest.mark.parametrize(
    ("content", "text"),
    [
        ("", "empty file"),
        ("RT,SpO\n1,2\n", "missing column"),
        ("RT,SpO,SpV,VP,WM,GD,FD,WV,SV,DP\n" + "1,2,3,4,x,6,7,8,9,10\n" * 12, "non-numeric"),
        ("RT,SpO,SpV,VP,WM,GD,FD,WV,SV,DP\n" + "1,2,3,4,5,6,7,8,9,10\n" * 3, "complete rows"),
    ],
)
def test_bad_csv_exits_2_with_one_line(tmp_path, content, text):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    _assert_clean_error(_run("analyze", str(path), "--out", str(tmp_path / "o")), text)


def test_bad_given_and_missing_model_exit_2(tmp_path, out_dir):
    _assert_clean_error(
        _run("infer", "--model", str(out_dir), "--given", "RT=fast"), "not a number"
    )
    _assert_clean_error(
        _run("infer", "--model", str(out_dir), "--given", "Foo=1"), "unknown factor"
    )
    _assert_clean_error(_run("infer", "--model", str(tmp_path)), "no such file")


@pytest.mark.parametrize(
    ("cell", "text"),
    [
        ("1e308", "column SpV: value '1e308' in data row 5 is too large"),
        ("inf", "column SpV: infinite value 'inf' in data row 5"),
    ],
)
def test_out_of_range_cell_exits_2_naming_column_and_row(tmp_path, cell, text):
    from hf_analysis.dataset import shipped_dataset_path

    lines = shipped_dataset_path().read_text().splitlines()
    header = lines[0].split(",")
    row = lines[5].split(",")  # data row 5
    row[header.index("SpV")] = cell
    lines[5] = ",".join(row)
    path = tmp_path / "big.csv"
    path.write_text("\n".join(lines) + "\n")
    _assert_clean_error(_run("analyze", str(path), "--out", str(tmp_path / "o")), text)
