"""``grasp_eval``: evaluate the controllers faster than real time.

Scenarios: ``--scenario thesis-ch2`` (chapter-2 simulation), ``--scenario thesis-ch3``
(every chapter-3 experiment and the chapter-2 bottles with realistic sensors, plus a lift
speed sweep) and ``--monte-carlo N --seed S`` (random novel objects, every controller).
Writes ``table.md``, ``results.csv``, ``results.json`` (or ``--json PATH``) and PNG figures
into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from grasp_eval import report, scenarios


def _progress(enabled: bool, desc: str):
    if not enabled:
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=1000, desc=desc, unit="‰", leave=False, file=sys.stderr)

    def update(frac: float) -> None:
        bar.n = int(frac * 1000)
        bar.refresh()

    return update, bar.close


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be >= 1")
    return value


def _speed(text: str) -> float:
    value = float(text)
    if not 0 < value <= 200:
        raise argparse.ArgumentTypeError("lift speed must be in (0, 200] mm/s")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Build the command-line parser of ``grasp_eval``."""
    p = argparse.ArgumentParser(
        prog="grasp_eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--scenario", choices=("thesis-ch2", "thesis-ch3"))
    what.add_argument(
        "--monte-carlo", type=_positive_int, metavar="N", help="number of random novel objects"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (objects and sensor noise)")
    p.add_argument(
        "--lift-speed",
        type=_speed,
        default=scenarios.DEFAULT_LIFT_SPEED * 1e3,
        metavar="MM_S",
        help="arm lift speed, mm/s (default %(default)g)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=10.0,
        help="simulated seconds per object for --monte-carlo (default 10)",
    )
    p.add_argument(
        "--laws",
        default=",".join(scenarios.MC_LAWS),
        help="controllers for --monte-carlo, comma separated",
    )
    p.add_argument(
        "--transport",
        action="store_true",
        help="Monte Carlo: after the hold the arm moves each object up 0.1 m and "
        "back (peak 0.5 g); reports transport_slip_mm, dropped_in_transport",
    )
    p.add_argument("--out", type=Path, default=Path("out/eval"), help="output directory")
    p.add_argument("--json", type=Path, default=None, help="JSON path (default OUT/results.json)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: run the chosen scenario and write its reports; the exit code."""
    args = build_parser().parse_args(argv)
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"grasp_eval: cannot create {out}: {exc.strerror}", file=sys.stderr)
        return 2
    json_path = args.json or out / "results.json"
    t0 = time.perf_counter()
    if args.scenario == "thesis-ch2":
        res = scenarios.thesis_ch2()
        table = report.ch2_markdown(res)
        rows = res["rows"]
        data = {"scenario": res["scenario"], "rows": rows, "thesis": res["thesis"]}
        if not args.no_plots:
            report.plot_ch2(res, out / "ch2_simulation.png")
    elif args.scenario == "thesis-ch3":
        update, close = _progress(not args.quiet, "thesis-ch3")
        res = scenarios.thesis_ch3(args.lift_speed * 1e-3, seed=args.seed, progress=update)
        close()
        table = report.ch3_markdown(res)
        rows = res["rows"]
        data = {
            "scenario": res["scenario"],
            "lift_mode": res["lift_mode"],
            "lift_speed_m_s": res["lift_speed_m_s"],
            "rows": rows,
            "sweep": res["sweep"],
            "transitions": {
                r["object"]: run.transitions[i]
                for r, (run, i) in zip(rows, res["sources"], strict=True)
            },
        }
        if not args.no_plots:
            for r, (run, i) in zip(rows, res["sources"], strict=True):
                report.plot_run(
                    run,
                    i,
                    out / f"{r['object']}.png",
                    f"{r['object']}: F_gt {r['f_gt']:.2f} N, final "
                    f"{r['f_a']:.2f} N ({r['pct_f_dev']:+.1f} %)",
                )
            report.plot_sweep(res["sweep"], out / "lift_speed_sweep.png")
        report.write_csv(out / "sweep.csv", res["sweep"])
    else:
        laws = [s.strip() for s in args.laws.split(",") if s.strip()]
        unknown = [law for law in laws if law not in scenarios.MC_LAWS]
        if unknown or not laws:
            print(
                f"grasp_eval: unknown law(s) {unknown}; choose from {', '.join(scenarios.MC_LAWS)}",
                file=sys.stderr,
            )
            return 2
        if not 0 < args.duration <= 600:
            print("grasp_eval: --duration must be in (0, 600] s", file=sys.stderr)
            return 2
        update, close = _progress(not args.quiet, "monte-carlo")
        res = scenarios.monte_carlo(
            args.monte_carlo,
            args.seed,
            laws,
            args.duration,
            args.lift_speed * 1e-3,
            progress=update,
            transport=args.transport,
        )
        close()
        table = report.mc_markdown(res)
        rows = [dict(m, law=law) for law, run in res["runs"].items() for m in run.metrics]
        data = {
            k: res[k]
            for k in (
                "scenario",
                "n",
                "seed",
                "duration_s",
                "lift_speed_m_s",
                "transport",
                "summaries",
            )
        }
    data["recommended"] = scenarios.RECOMMENDED_LAW
    data["wall_time_s"] = time.perf_counter() - t0
    (out / "table.md").write_text(table)
    report.write_csv(out / "results.csv", rows)
    report.write_json(json_path, data)
    print(table)
    print(f"wrote {out}/table.md, results.csv, {json_path} ({data['wall_time_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
