"""``fsr_calibrate``: fit the FSR calibration from known masses; write YAML and a plot.

Two inputs:

* a CSV of applied masses and readings, columns ``mass_g`` and ``voltage`` (V) or
  ``ratio`` (V / supply); ``#`` lines are comments, other columns are ignored::

      fsr_calibrate data.csv -o fsr_calibration.yaml --plot fsr_calibration.png

* a bag recorded during calibration plus a CSV of the mass steps. ``--topic`` names the
  reading topic: ``std_msgs/msg/Float64`` (``data`` = voltage or ratio, per ``--kind``) or
  ``geometry_msgs/msg/WrenchStamped`` (e.g. ``fsr/force`` published with the nominal
  calibration; ``wrench.force.z`` is turned back into a voltage with
  :func:`fsr_driver.fsr_model.force_to_voltage`). The steps CSV has columns
  ``start_s,end_s,mass_g``: seconds from the bag's first message during which a mass lay
  still on the sensor; each step gives one point, the mean reading in its window::

      fsr_calibrate --bag calib_bag --topic fsr/raw --steps steps.csv

Every candidate model is fitted, cross-validated and reported with its residuals and
maximum error in N (:func:`fsr_driver.calibration.fit`). Bad input exits with status 2 and
one line on stderr.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
from collections.abc import Sequence

import numpy as np

from fsr_driver.calibration import (
    INPUT_KINDS,
    MODELS,
    CalibrationError,
    CalibrationResult,
    G,
    describe_model,
    fit,
)
from fsr_driver.fsr_model import FsrParams, force_to_voltage

PROG = "fsr_calibrate"


def read_table(
    path: str, required: Sequence[str], any_of: Sequence[str] = ()
) -> tuple[dict[str, np.ndarray], str | None]:
    """Numeric columns of a CSV (``#`` comment lines skipped).

    Returns the ``required`` columns and, of ``any_of``, the first present one (its name
    is returned too). CalibrationError names the file, line and column of a problem.
    """
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = [
                (i + 1, line)
                for i, line in enumerate(f)
                if line.strip() and not line.lstrip().startswith("#")
            ]
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise CalibrationError(f"{path}: not a text CSV file") from None
    if not lines:
        raise CalibrationError(f"{path}: no header line")
    rows = list(csv.reader(line for _, line in lines))
    header = [h.strip() for h in rows[0]]
    chosen = next((c for c in any_of if c in header), None)
    if any_of and chosen is None:
        raise CalibrationError(
            f"{path}: needs a {' or '.join(repr(c) for c in any_of)} "
            f"column (columns: {', '.join(header)})"
        )
    wanted = [*required, *([chosen] if chosen else [])]
    missing = [c for c in wanted if c not in header]
    if missing:
        raise CalibrationError(f"{path}: no {missing[0]!r} column (columns: {', '.join(header)})")
    index = {c: header.index(c) for c in wanted}
    columns: dict[str, list[float]] = {c: [] for c in wanted}
    for (lineno, _), row in zip(lines[1:], rows[1:], strict=True):
        for c, i in index.items():
            cell = row[i].strip() if i < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                raise CalibrationError(
                    f"{path} line {lineno}: {cell!r} in column {c} is not a number"
                ) from None
            if not math.isfinite(value):
                raise CalibrationError(
                    f"{path} line {lineno}: {cell!r} in column {c} is not finite"
                )
            columns[c].append(value)
    if not columns[wanted[0]]:
        raise CalibrationError(f"{path}: no data rows")
    return {c: np.asarray(v) for c, v in columns.items()}, chosen


def readings_from_bag(
    bag: str, topic: str, steps_csv: str, kind: str, supply_v: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(masses_g, mean readings)`` of each mass step of ``steps_csv`` in a bag."""
    from grasp_bag.reader import BagError, open_bag

    steps, _ = read_table(steps_csv, ("start_s", "end_s", "mass_g"))
    try:
        reader = open_bag(bag)
        msgtype = reader.topic_info(topic).type
        if msgtype not in ("std_msgs/msg/Float64", "geometry_msgs/msg/WrenchStamped"):
            raise CalibrationError(
                f"{bag}: topic {topic} is {msgtype}; use a "
                f"std_msgs/msg/Float64 reading or a WrenchStamped force"
            )
        t0 = reader.start_ns
        times, values = [], []
        for _, t_ns, msg in reader.messages([topic]):
            times.append((t_ns - t0) * 1e-9)
            values.append(msg.data if msgtype.startswith("std_msgs") else msg.wrench.force.z)
    except BagError as exc:
        raise CalibrationError(str(exc)) from None
    t = np.asarray(times)
    x = np.asarray(values, dtype=float)
    if msgtype.startswith("geometry_msgs"):
        x = force_to_voltage(x, FsrParams(supply_v=supply_v))
        if kind == "ratio":
            x = x / supply_v
    means = []
    for i, (lo, hi) in enumerate(zip(steps["start_s"], steps["end_s"], strict=True)):
        if not hi > lo:
            raise CalibrationError(
                f"{steps_csv}: step {i + 1} ends ({hi:g} s) before it starts ({lo:g} s)"
            )
        sel = (t >= lo) & (t <= hi) & np.isfinite(x)
        if not np.any(sel):
            raise CalibrationError(
                f"{steps_csv}: step {i + 1} ({lo:g}-{hi:g} s) holds no "
                f"{topic} message (the bag spans 0-{reader.duration_s:.3g} s)"
            )
        means.append(float(np.mean(x[sel])))
    return steps["mass_g"], np.asarray(means)


def report(result: CalibrationResult) -> str:
    """Return the text report: candidates, chosen model, residuals, maximum error."""
    cal, best = result.calibration, result.best
    unit = "V" if cal.input_kind == "voltage" else ""
    lines = [
        f"{result.masses_g.size} points, {result.masses_g.min():g}-{result.masses_g.max():g} g "
        f"({result.forces_n.min():.3g}-{result.forces_n.max():.3g} N), {cal.input_kind} "
        f"readings {cal.valid_range[0]:.4g}-{cal.valid_range[1]:.4g}{unit}; "
        f"{result.cv_method} cross-validation",
        f"{'model':8s}{'rmse N':>10s}{'cv rmse N':>11s}{'cv max N':>10s}  monotonic",
    ]
    for c in result.candidates.values():
        mark = "  <- chosen" if c.model == cal.model else ""
        lines.append(
            f"{c.model:8s}{c.rmse_n:10.4f}{c.cv_rmse_n:11.4f}"
            f"{c.cv_max_abs_error_n:10.4f}  {'yes' if c.monotonic else 'no'}{mark}"
        )
    for name, why in result.skipped.items():
        if name not in result.candidates:
            lines.append(f"{name:8s}skipped: {why}")
    params = ", ".join(f"{p:.6g}" for p in cal.parameters)
    lines.append(f"F = {describe_model(cal.model)} with [{params}]")
    lines.append(f"residuals of {cal.model} (fitted - applied):")
    lines.append(f"{'mass g':>9s}{'reading':>10s}{'force N':>10s}{'resid N':>10s}")
    for m, x, f, r in zip(
        result.masses_g, result.readings, result.forces_n, best.residuals_n, strict=True
    ):
        lines.append(f"{m:9g}{x:10.4f}{f:10.4f}{r:+10.4f}")
    lines.append(
        f"max error {best.max_abs_error_n:.4f} N (cross-validated "
        f"{best.cv_max_abs_error_n:.4f} N), rmse {best.rmse_n:.4f} N"
    )
    return "\n".join(lines)


def plot(result: CalibrationResult, path: str) -> None:
    """PNG of readings vs force with every candidate curve, and the residuals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fsr_driver.calibration import Calibration

    cal = result.calibration
    fig, (ax, axr) = plt.subplots(
        2, 1, figsize=(6.4, 6.4), sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    x = np.linspace(0.0, cal.valid_range[1], 300)
    ax.plot(result.readings, result.forces_n, "o", ms=4, color="k", label="applied")
    for c in result.candidates.values():
        curve = Calibration(
            c.model, c.parameters, cal.input_kind, cal.supply_v, cal.valid_range, cal.full_scale_n
        )
        style = "-" if c.model == cal.model else "--"
        ax.plot(
            x,
            curve.to_force(x),
            style,
            lw=1.5 if style == "-" else 1.0,
            label=f"{c.model} (cv rmse {c.cv_rmse_n:.3f} N)",
        )
    ax.set_ylabel("force F, N")
    ax.set_title(f"FSR calibration: {cal.model} chosen")
    ax.legend()
    ax.grid(alpha=0.3)
    axr.axhline(0.0, color="0.5", lw=0.8)
    axr.plot(result.readings, result.best.residuals_n, "o", ms=4, label="fit")
    axr.plot(result.readings, result.best.cv_errors_n, "x", ms=4, label="cross-validated")
    axr.set_ylabel("error, N")
    axr.set_xlabel("voltage, V" if cal.input_kind == "voltage" else "voltage ratio")
    axr.legend(fontsize="small")
    axr.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    """Build the command-line parser of the calibration tool."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("csv", nargs="?", help="CSV with mass_g and voltage or ratio columns")
    p.add_argument("--bag", help="bag directory (or .mcap) recorded during calibration")
    p.add_argument(
        "--topic",
        default="fsr/raw",
        help="reading topic in the bag (Float64 or WrenchStamped; default fsr/raw)",
    )
    p.add_argument("--steps", help="CSV of mass steps: start_s,end_s,mass_g (with --bag)")
    p.add_argument(
        "--kind",
        choices=INPUT_KINDS,
        help="reading kind (default: from the CSV column; voltage for bags)",
    )
    p.add_argument("--supply-v", type=float, default=5.0, help="supply voltage, V (5)")
    p.add_argument(
        "--model",
        choices=("auto", *MODELS),
        default="auto",
        help="model to fit (default auto: lowest cross-validated error)",
    )
    p.add_argument("--g", type=float, default=G, help=f"gravity, m/s^2 ({G})")
    p.add_argument(
        "-o",
        "--output",
        default="fsr_calibration.yaml",
        help="calibration YAML to write (default fsr_calibration.yaml)",
    )
    p.add_argument("--plot", help="PNG of the fit (default: the output name with .png)")
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    return p


def run(args: argparse.Namespace) -> int:
    """Fit and save the calibration the parsed arguments ask for, print its report, plot it; 0."""
    models = MODELS if args.model == "auto" else (args.model,)
    if not (math.isfinite(args.supply_v) and args.supply_v > 0):
        raise CalibrationError(f"--supply-v must be > 0, got {args.supply_v}")
    if args.bag:
        if args.csv or not args.steps:
            raise CalibrationError("with --bag give --steps STEPS.csv and no data CSV")
        kind = args.kind or "voltage"
        masses, readings = readings_from_bag(args.bag, args.topic, args.steps, kind, args.supply_v)
        source = os.path.basename(os.path.normpath(args.bag)) + f" ({args.topic})"
    elif args.csv:
        order = (args.kind,) if args.kind else INPUT_KINDS
        cols, kind = read_table(args.csv, ("mass_g",), order)
        masses, readings = cols["mass_g"], cols[kind]
        source = os.path.basename(args.csv)
    else:
        raise CalibrationError("give a data CSV, or --bag BAG --steps STEPS.csv")
    result = fit(masses, readings, kind, args.supply_v, models, g=args.g, source=source)
    print(report(result))
    result.calibration.save(args.output)
    written = [args.output]
    if not args.no_plot:
        png = args.plot or os.path.splitext(args.output)[0] + ".png"
        plot(result, png)
        written.append(png)
    print(f"wrote {', '.join(written)}")
    return 0


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point: exits with the run's code, 2 on a calibration or file error."""
    args = build_parser().parse_args(argv)
    try:
        code = run(args)
    except CalibrationError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        code = 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{PROG}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    main()
