"""Command line: ``hf_analysis analyze [CSV] --out DIR`` and ``hf_analysis infer``.

Exit codes: 0 success, 2 bad input or usage (one-line message on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from hf_analysis.analysis import run_analysis
from hf_analysis.dataset import DataError, load_csv
from hf_analysis.factors import FACTORS
from hf_analysis.groups import LARGE_R
from hf_analysis.joint import KINDS, FactorisedJoint
from hf_analysis.pca import DEFAULT_CUMULATIVE
from hf_analysis.report import MODEL_FILE, REPORT_FILE, write_outputs


class UsageError(Exception):
    """Bad command-line input; reported in one line, exit code 2."""


def parse_given(text: str) -> dict[str, float]:
    """``"RT=310,SpO=22"`` -> ``{"RT": 310.0, "SpO": 22.0}``."""
    given: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"--given: expected NAME=VALUE, got {item!r}")
        try:
            given[name.strip()] = float(value)
        except ValueError:
            raise UsageError(f"--given: {name.strip()}: not a number: {value!r}") from None
    return given


def _fraction(text: str) -> float:
    value = float(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Build the argparse parser of both sub-commands."""
    parser = argparse.ArgumentParser(
        prog="hf_analysis",
        description="Human-factors statistics of thesis chapter 4 (tables 4.2-4.8, factor "
        "groups, factorised joint distribution, conditional prediction).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    analyze = sub.add_parser(
        "analyze",
        help="run the analysis on a CSV and write a report",
        description="Write report.md, table CSVs, PNG figures, "
        "results.json and model.json to --out.",
    )
    analyze.add_argument(
        "csv",
        nargs="?",
        default=None,
        help="input CSV with columns RT,SpO,SpV,VP,WM,GD,FD,WV,SV,DP "
        "(default: the shipped synthetic dataset)",
    )
    analyze.add_argument("--out", required=True, type=Path, help="output directory")
    analyze.add_argument(
        "--group-threshold",
        type=_fraction,
        default=LARGE_R,
        help="|r| joining two factors into a group (default %(default)s)",
    )
    analyze.add_argument(
        "--cumulative",
        type=_fraction,
        default=DEFAULT_CUMULATIVE,
        help="variance share the kept PCs explain (default %(default)s)",
    )
    analyze.add_argument(
        "--kind",
        choices=KINDS,
        default="gaussian",
        help="distribution fitted per group (default %(default)s)",
    )
    analyze.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    infer = sub.add_parser(
        "infer",
        help="predict unmeasured factors of a new participant",
        description="Conditional mean and interval of every unmeasured "
        "factor under the fitted model.",
    )
    infer.add_argument(
        "--model",
        required=True,
        type=Path,
        help="output directory of 'analyze' (or its model.json)",
    )
    infer.add_argument("--given", default="", help="measured factors, e.g. RT=310,SpO=22")
    infer.add_argument(
        "--level", type=float, default=0.95, help="interval probability (default %(default)s)"
    )
    infer.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return parser


def cmd_analyze(args: argparse.Namespace) -> int:
    """Run the analysis and write its outputs."""
    start = time.perf_counter()
    data = load_csv(args.csv)
    analysis = run_analysis(data, args.group_threshold, args.cumulative, args.kind)
    try:
        write_outputs(
            analysis,
            args.out,
            with_figures=not args.no_figures,
            elapsed_s=time.perf_counter() - start,
        )
    except OSError as exc:
        raise UsageError(f"cannot write to {args.out}: {exc.strerror or exc}") from None
    cmp = analysis.comparison
    print(
        f"{len(data.frame)} rows used ({data.rows_dropped_nan} dropped for missing values); "
        f"groups: " + " ".join("{" + ",".join(g) + "}" for g in analysis.groups)
    )
    print(
        f"PCA keeps {analysis.pca.n_components} components "
        f"({100 * analysis.pca.cumulative[analysis.pca.n_components - 1]:.1f} %); "
        f"independence of groups p = {analysis.independence.p_value:.3g}; "
        f"groups match thesis: {cmp['groups_match']}"
    )
    print(f"wrote {Path(args.out) / REPORT_FILE}")
    return 0


def load_model(path: Path) -> FactorisedJoint:
    """Read ``model.json`` from a directory (or the file itself)."""
    file = path / MODEL_FILE if path.is_dir() else path
    try:
        return FactorisedJoint.from_dict(json.loads(file.read_text()))
    except FileNotFoundError:
        raise UsageError(f"{file}: no such file (run 'hf_analysis analyze' first)") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise UsageError(f"{file}: not a valid model file ({exc})") from None


def cmd_infer(args: argparse.Namespace) -> int:
    """Print the conditional prediction of every unmeasured factor."""
    model = load_model(args.model)
    try:
        predictions = model.condition(parse_given(args.given), args.level)
        rank = {f: i for i, f in enumerate(FACTORS)}
        predictions.sort(key=lambda p: rank.get(p.factor, len(rank)))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps([p.__dict__ for p in predictions], indent=1))
        return 0
    pct = f"{100 * args.level:g} %"
    print(f"{'factor':<7}{'source':<13}{'mean':>12}{'sd':>11}   {pct} interval")
    for p in predictions:
        if p.source == "given":
            print(f"{p.factor:<7}{'given':<13}{p.mean:>12.4g}")
        else:
            print(
                f"{p.factor:<7}{p.source:<13}{p.mean:>12.4g}{p.sd:>11.4g}   "
                f"[{p.lower:.4g}, {p.upper:.4g}]"
            )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hf_analysis`` console script."""
    args = build_parser().parse_args(argv)
    try:
        code = cmd_analyze(args) if args.command == "analyze" else cmd_infer(args)
    except (DataError, UsageError) as exc:
        print(f"hf_analysis: error: {exc}", file=sys.stderr)
        code = 2
    return code


if __name__ == "__main__":
    sys.exit(main())
