"""Wall time of the whole human-factors analysis with figures (target: under 10 s).

Usage: ``python benchmarks/hf_analysis_speed.py [CSV] [--repeat N]``; the shipped
synthetic dataset by default. Loads, analyses and writes every output (report, tables,
four PNG figures, results.json, model.json) into a temporary directory.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from hf_analysis.analysis import run_analysis
from hf_analysis.dataset import load_csv
from hf_analysis.report import write_outputs


def run_once(csv: str | None) -> float:
    """Seconds for load + analysis + all outputs."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        write_outputs(run_analysis(load_csv(csv)), out)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="?", default=None)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    times = [run_once(args.csv) for _ in range(max(args.repeat, 1))]
    print(
        f"hf_analysis full analysis with figures: first {times[0]:.2f} s, "
        f"best {min(times):.2f} s over {len(times)} runs (target < 10 s)"
    )


if __name__ == "__main__":
    main()
