"""Writing an :class:`~hf_analysis.analysis.Analysis` to a directory.

Outputs: ``report.md`` (every table in Markdown, thesis values beside ours), one CSV per
table, PNG figures, ``results.json`` (keys documented in the package README) and
``model.json`` (the fitted factorised joint distribution, read by ``hf_analysis infer``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hf_analysis import figures
from hf_analysis import thesis_values as tv
from hf_analysis.analysis import TOLERANCES, Analysis, summary
from hf_analysis.pca import align_columns

RESULTS_VERSION = 1
MODEL_FILE = "model.json"
RESULTS_FILE = "results.json"
REPORT_FILE = "report.md"
FIGURE_FILES = {
    "histograms": "fig_4_2_histograms.png",
    "correlation_heatmap": "correlation_heatmap.png",
    "scree": "scree.png",
    "loadings": "loadings.png",
}


def _matrix(values: np.ndarray, rows: list[str], cols: list[str]) -> dict[str, dict]:
    return {r: {c: float(values[i, j]) for j, c in enumerate(cols)} for i, r in enumerate(rows)}


def _pcs(k: int) -> list[str]:
    return [f"PC{j + 1}" for j in range(k)]


def results_dict(analysis: Analysis, elapsed_s: float | None = None) -> dict[str, Any]:
    """Return the ``results.json`` content (stable keys, see the README)."""
    names = analysis.factors
    p, v = analysis.pca, analysis.varimax
    k = v.rotated.shape[1]
    ind = analysis.independence
    lookup = tv.table_4_3_lookup()
    pairs = []
    for t in analysis.pairs:
        row = lookup.get(frozenset((t.a, t.b)))
        entry = dict(t.__dict__)
        entry["thesis_pearson_r"] = row[2] if row else None
        entry["thesis_spearman_rho"] = row[5] if row else None
        pairs.append(entry)
    model = analysis.model
    return {
        "version": RESULTS_VERSION,
        "factors": names,
        "input": {
            "source": analysis.data.source,
            "rows_read": analysis.data.rows_read,
            "rows_dropped_nan": analysis.data.rows_dropped_nan,
            "rows_used": len(analysis.data.frame),
        },
        "means": {f: float(analysis.data.frame[f].mean()) for f in names},
        "covariance": _matrix(analysis.covariance.to_numpy(), names, names),
        "pearson": _matrix(analysis.pearson.to_numpy(), names, names),
        "pairs": pairs,
        "groups": {
            "threshold_abs_r": analysis.group_threshold,
            "groups": [list(g) for g in analysis.groups],
        },
        "independence_test": {
            "method": "likelihood ratio, block-diagonal vs full covariance, Box correction",
            "statistic": ind.statistic,
            "df": ind.df,
            "p_value": ind.p_value,
            "largest_cross_group_r": {
                "a": ind.largest_cross_group[0],
                "b": ind.largest_cross_group[1],
                "r": ind.largest_cross_group[2],
            },
        },
        "joint_model": {
            "kind": model.kind,
            "file": MODEL_FILE,
            "log_likelihood": model.log_likelihood(analysis.data.frame),
            "n_parameters": model.n_parameters,
            "full_gaussian_log_likelihood": analysis.full_gaussian_log_likelihood,
            "full_gaussian_n_parameters": len(names) * (len(names) + 3) // 2,
        },
        "pca": {
            "eigenvalues": p.eigenvalues.tolist(),
            "proportion": p.proportion.tolist(),
            "cumulative": p.cumulative.tolist(),
            "cumulative_threshold": p.threshold,
            "n_components": p.n_components,
            "eigenvectors": _matrix(p.eigenvectors, names, _pcs(len(names))),
            "score_factor_correlation": _matrix(p.score_correlation, names, _pcs(len(names))),
        },
        "varimax": {
            "n_components": k,
            "kaiser_normalisation": True,
            "rotated": _matrix(v.rotated, names, _pcs(k)),
            "rotated_score_factor_correlation": _matrix(v.score_correlation, names, _pcs(k)),
        },
        "thesis_comparison": analysis.comparison,
        "figures": dict(FIGURE_FILES),
        "elapsed_s": elapsed_s,
    }


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    if isinstance(x, float | np.floating):
        if x != 0 and abs(x) < 1e-3:
            return f"{x:.2e}"
        return f"{x:.{digits}f}"
    return str(x)


def _md_table(header: list[str], rows: list[list[Any]], digits: int = 3) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c, digits) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _side_by_side(
    ours: np.ndarray, theirs: np.ndarray, names: list[str], cols: list[str], digits: int = 3
) -> str:
    header = ["factor"] + [f"{c} ours / thesis" for c in cols]
    rows = [
        [n] + [f"{ours[i, j]:.{digits}f} / {theirs[i, j]:.{digits}f}" for j in range(len(cols))]
        for i, n in enumerate(names)
    ]
    return _md_table(header, rows)


def render_report(analysis: Analysis, results: dict[str, Any]) -> str:
    """``report.md``: every table of chapter 4, computed and as published."""
    names = analysis.factors
    cmp = analysis.comparison
    d = analysis.data
    out = [
        "# Human-factors analysis (thesis chapter 4)\n",
        f"Input: `{Path(d.source).name}`: {d.rows_read} rows read, {d.rows_dropped_nan} "
        f"dropped for missing values, {len(d.frame)} used.\n",
    ]
    if Path(d.source).name == "human_factors.csv":
        out.append(
            "The shipped dataset is **synthetic**: its sample covariance equals "
            "table 4.2 (symmetrised); see `human_factors.meta.json`.\n"
        )
    out.append("## Agreement with the thesis\n")
    rows = []
    for key, tol in TOLERANCES.items():
        c = cmp[key]
        rows.append(
            [
                key,
                c["max_abs_diff"],
                " ".join(c["at"] or []),
                tol,
                "yes" if c["within_tolerance"] else "**no**",
            ]
        )
    c = cmp["varimax_rows_without_vision_depth"]
    rows.append(
        [
            "varimax_rows_without_vision_depth",
            c["max_abs_diff"],
            " ".join(c["at"] or []),
            TOLERANCES["varimax"],
            "yes" if (c["max_abs_diff"] or 1) <= TOLERANCES["varimax"] else "**no**",
        ]
    )
    out.append(_md_table(["quantity", "max abs diff", "at", "tolerance", "within"], rows))
    out.append(
        f"\nGroups match the thesis: {'yes' if cmp['groups_match'] else 'no'}; "
        f"components kept match (6): {'yes' if cmp['n_components_match'] else 'no'}; "
        f"Pearson strength labels agree for {cmp['pearson_strength_agreement']['agree']}"
        f" of {cmp['pearson_strength_agreement']['of']} pairs (thesis 'Small' "
        "counts as small or negligible).\n"
    )
    out.append("\n## Table 4.2: covariance matrix (ours / thesis)\n")
    out.append(_side_by_side(analysis.covariance.to_numpy(), tv.TABLE_4_2, names, names))
    out.append("\n## Table 4.3: Pearson and Spearman correlation tests\n")
    lookup = tv.table_4_3_lookup()
    rows = []
    for t in analysis.pairs:
        th = lookup[frozenset((t.a, t.b))]
        rows.append(
            [
                t.a,
                t.b,
                t.pearson_r,
                th[2],
                t.pearson_p,
                th[3],
                t.pearson_strength,
                th[4],
                t.spearman_rho,
                th[5],
                t.spearman_p,
                th[6],
                t.spearman_strength,
                th[7],
            ]
        )
    out.append(
        _md_table(
            [
                "a",
                "b",
                "r",
                "r thesis",
                "p",
                "p thesis",
                "strength",
                "thesis",
                "rho",
                "rho thesis",
                "p",
                "p thesis",
                "strength",
                "thesis",
            ],
            rows,
        )
    )
    ind = analysis.independence
    out.append("\n## Groups of jointly distributed factors\n")
    out.append(
        f"Connected components of the graph |r| >= {analysis.group_threshold}: "
        + ", ".join("{" + ", ".join(g) + "}" for g in analysis.groups)
        + ".\n\n"
    )
    out.append(
        "P(HF) = "
        + " ".join("P(" + ", ".join(g) + ")" for g in analysis.groups)
        + f", each a {analysis.model.kind} fit; log-likelihood "
        f"{results['joint_model']['log_likelihood']:.2f} "
        f"({analysis.model.n_parameters} parameters) vs full Gaussian "
        f"{analysis.full_gaussian_log_likelihood:.2f} "
        f"({results['joint_model']['full_gaussian_n_parameters']} parameters).\n\n"
    )
    verdict = "rejected" if ind.p_value < 0.05 else "not rejected"
    out.append(
        f"Independence of the groups (likelihood ratio vs full covariance, Box "
        f"correction): chi2 = {ind.statistic:.2f}, df = {ind.df}, "
        f"p = {_fmt(ind.p_value)}: {verdict} at 5 %. Largest cross-group |r|: "
        f"{ind.largest_cross_group[0]}-{ind.largest_cross_group[1]} "
        f"r = {ind.largest_cross_group[2]:.3f}.\n"
    )
    p = analysis.pca
    out.append("\n## Table 4.4: eigenvalues and proportion of variance\n")
    rows = [
        [
            f"PC{i + 1}",
            p.eigenvalues[i],
            tv.TABLE_4_4[i, 0],
            100 * p.proportion[i],
            tv.TABLE_4_4[i, 1],
            100 * p.cumulative[i],
            tv.TABLE_4_4[i, 2],
        ]
        for i in range(len(p.eigenvalues))
    ]
    out.append(
        _md_table(
            ["PC", "eigenvalue", "thesis", "proportion %", "thesis", "cumulative %", "thesis"], rows
        )
    )
    out.append(
        f"\nKept: {p.n_components} components (smallest k with cumulative >= "
        f"{100 * p.threshold:.0f} %; the thesis keeps 6).\n"
    )
    out.append("\n## Table 4.5: eigenvectors (sign aligned to the thesis)\n")
    vec, _, _ = align_columns(p.eigenvectors, tv.TABLE_4_5, permute=False)
    out.append(_side_by_side(vec, tv.TABLE_4_5, names, _pcs(len(names))))
    out.append("\n## Table 4.6: correlation of PC scores and factors (sign aligned)\n")
    cor, _, _ = align_columns(p.score_correlation, tv.TABLE_4_6, permute=False)
    out.append(_side_by_side(cor, tv.TABLE_4_6, names, _pcs(len(names)), 2))
    v = analysis.varimax
    k = v.rotated.shape[1]
    if k == tv.TABLE_4_7.shape[1]:
        rot, order, signs = align_columns(v.rotated, tv.TABLE_4_7)
        out.append(
            "\n## Table 4.7: varimax-rotated coefficients (Kaiser normalisation; "
            "columns ordered and signed as in the thesis)\n"
        )
        out.append(_side_by_side(rot, tv.TABLE_4_7, names, _pcs(k)))
        out.append(
            "\n## Table 4.8: correlation of factors and rotated scores (same order and signs)\n"
        )
        out.append(
            _side_by_side(v.score_correlation[:, order] * signs, tv.TABLE_4_8, names, _pcs(k), 2)
        )
    else:
        out.append(f"\n## Varimax rotation of {k} components (the thesis rotates 6)\n")
        out.append(
            _md_table(["factor", *_pcs(k)], [[n, *v.rotated[i]] for i, n in enumerate(names)])
        )
    out.append(
        "\n## Figures\n\n"
        + "\n".join(f"![{key}]({name})" for key, name in FIGURE_FILES.items())
        + "\n"
    )
    return "\n".join(part.strip("\n") + "\n" for part in out)


def write_tables(analysis: Analysis, out_dir: Path) -> None:
    """One CSV per table."""
    names = analysis.factors
    p, v = analysis.pca, analysis.varimax
    analysis.covariance.to_csv(out_dir / "table_4_2_covariance.csv")
    pd.DataFrame([t.__dict__ for t in analysis.pairs]).to_csv(
        out_dir / "table_4_3_correlation_tests.csv", index=False
    )
    pd.DataFrame(
        {
            "eigenvalue": p.eigenvalues,
            "proportion_pct": 100 * p.proportion,
            "cumulative_pct": 100 * p.cumulative,
        },
        index=pd.Index(_pcs(len(names)), name="PC"),
    ).to_csv(out_dir / "table_4_4_eigenvalues.csv")
    pd.DataFrame(p.eigenvectors, index=names, columns=_pcs(len(names))).to_csv(
        out_dir / "table_4_5_eigenvectors.csv"
    )
    pd.DataFrame(p.score_correlation, index=names, columns=_pcs(len(names))).to_csv(
        out_dir / "table_4_6_score_correlation.csv"
    )
    k = v.rotated.shape[1]
    pd.DataFrame(v.rotated, index=names, columns=_pcs(k)).to_csv(out_dir / "table_4_7_varimax.csv")
    pd.DataFrame(v.score_correlation, index=names, columns=_pcs(k)).to_csv(
        out_dir / "table_4_8_rotated_score_correlation.csv"
    )


def write_figures(analysis: Analysis, out_dir: Path) -> None:
    """Draw the four PNG figures."""
    figures.histograms(analysis.data.frame[analysis.factors], out_dir / FIGURE_FILES["histograms"])
    figures.correlation_heatmap(analysis.pearson, out_dir / FIGURE_FILES["correlation_heatmap"])
    figures.scree_plot(analysis.pca, out_dir / FIGURE_FILES["scree"])
    figures.loading_plot(
        analysis.factors, analysis.pca, analysis.varimax, out_dir / FIGURE_FILES["loadings"]
    )


def write_outputs(
    analysis: Analysis,
    out_dir: str | Path,
    with_figures: bool = True,
    elapsed_s: float | None = None,
) -> dict[str, Any]:
    """Write report, tables, figures, results and model to ``out_dir``; return the results."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_tables(analysis, out)
    if with_figures:
        write_figures(analysis, out)
    results = results_dict(analysis, elapsed_s)
    (out / RESULTS_FILE).write_text(json.dumps(results, indent=2) + "\n")
    (out / MODEL_FILE).write_text(json.dumps(analysis.model.to_dict(), indent=1) + "\n")
    (out / REPORT_FILE).write_text(render_report(analysis, results))
    return results


def summary_json(analysis: Analysis) -> str:
    """Return the one-line JSON digest of :func:`hf_analysis.analysis.summary`."""
    return json.dumps(summary(analysis))
