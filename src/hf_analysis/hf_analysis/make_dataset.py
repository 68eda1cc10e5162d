"""Generate the shipped synthetic dataset whose sample covariance equals table 4.2.

The 93-participant raw data of chapter 4 is not public. This module builds a stand-in:
draw ``z ~ N(0, I)`` of shape 93 x 10 with a fixed seed, centre it, whiten it so its
sample covariance (ddof=1) is exactly the identity, multiply by the Cholesky factor of the
symmetrised table 4.2 and add plausible means. The sample covariance of the result equals
the target to floating-point precision. Run ``python -m hf_analysis.make_dataset`` to
rewrite ``data/human_factors.csv`` and ``data/human_factors.meta.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from hf_analysis.factors import FACTORS, INFO_BY_NAME
from hf_analysis.thesis_values import N_PARTICIPANTS, symmetrised_table_4_2

SEED = 20_240_406

MEANS: dict[str, float] = {
    "RT": 330.0,  # ms, simple visual reaction time of adults
    "SpO": 19.0,  # Cube Comparison, 42 items, right minus wrong
    "SpV": 12.0,  # Paper Folding, 20 items, right minus wrong/4
    "VP": 100.0,  # MVPT standard score
    "WM": 5.5,  # longest backward digit span
    "GD": 44.0,  # Purdue pins, right + left + both hands
    "FD": 36.0,  # Purdue assembly pieces
    "WV": 0.85,  # decimal acuity, worse eye
    "SV": 1.15,  # decimal acuity, better eye
    "DP": 1.6,  # log10 stereo threshold, 40 arcsec
}
"""Plausible means (the thesis publishes none); the covariance alone comes from table 4.2."""

DATA_DIR = Path(__file__).resolve().parent / "data"
CSV_PATH = DATA_DIR / "human_factors.csv"
META_PATH = DATA_DIR / "human_factors.meta.json"


def nearest_positive_definite(cov: np.ndarray, floor: float = 1e-10) -> tuple[np.ndarray, bool]:
    """``cov`` if positive definite, else its minimal eigenvalue-clipped projection.

    Returns
    -------
    matrix, projected
        The (possibly projected) matrix and whether a projection was needed.
    """
    eigval, eigvec = np.linalg.eigh(cov)
    if eigval.min() > floor * max(eigval.max(), 1.0):
        return cov, False
    clipped = np.maximum(eigval, floor * eigval.max())
    return (eigvec * clipped) @ eigvec.T, True


def whitened_normal(n: int, p: int, rng: np.random.Generator) -> np.ndarray:
    """Return an ``n x p`` sample with zero mean and sample covariance (ddof=1) exactly ``I``."""
    z = rng.standard_normal((n, p))
    z -= z.mean(axis=0)
    chol = np.linalg.cholesky(np.cov(z, rowvar=False, ddof=1))
    # z @ inv(chol).T has covariance inv(chol) S inv(chol).T = I
    return np.linalg.solve(chol, z.T).T


def make_dataset(seed: int = SEED, n: int = N_PARTICIPANTS) -> pd.DataFrame:
    """Build the synthetic dataset: covariance = symmetrised table 4.2, means :data:`MEANS`.

    The covariance is the sample covariance.
    """
    target, _ = nearest_positive_definite(symmetrised_table_4_2())
    z = whitened_normal(n, len(FACTORS), np.random.default_rng(seed))
    x = z @ np.linalg.cholesky(target).T + np.array([MEANS[f] for f in FACTORS])
    return pd.DataFrame(x, columns=list(FACTORS))


def metadata(seed: int = SEED, n: int = N_PARTICIPANTS) -> dict:
    """Return the companion metadata of the shipped CSV."""
    _, projected = nearest_positive_definite(symmetrised_table_4_2())
    return {
        "synthetic": True,
        "description": (
            "Synthetic stand-in for the 93-participant human-factors data of thesis "
            "chapter 4 (the raw data is not public). Its sample covariance (ddof=1) equals "
            "table 4.2 symmetrised ((T + T^T)/2) to floating-point precision; the means are "
            "invented but plausible. Values are neither rounded nor clipped, so they can fall "
            "outside a test's range and SV >= WV is not enforced."
        ),
        "rows": n,
        "seed": seed,
        "generator": "numpy.random.default_rng(seed).standard_normal((rows, 10))",
        "method": [
            "draw z ~ N(0, I), shape rows x 10",
            "centre the columns of z",
            "whiten: z <- z inv(L_z)^T with L_z the Cholesky factor of cov(z, ddof=1)",
            "colour: x = z L^T + mean with L the Cholesky factor of (T + T^T)/2, T = table 4.2",
        ],
        "target_positive_definite": not projected,
        "projected_to_positive_definite": projected,
        "script": "python -m hf_analysis.make_dataset",
        "columns": {
            f: {
                "label": INFO_BY_NAME[f].label,
                "test": INFO_BY_NAME[f].test,
                "unit": INFO_BY_NAME[f].unit,
                "mean": MEANS[f],
            }
            for f in FACTORS
        },
    }


def write_dataset(
    csv_path: Path = CSV_PATH, meta_path: Path = META_PATH, seed: int = SEED
) -> pd.DataFrame:
    """Write the CSV (full float precision) and its metadata JSON; return the data."""
    data = make_dataset(seed)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    data.to_csv(csv_path, index=False, float_format="%.17g")
    meta_path.write_text(json.dumps(metadata(seed), indent=2) + "\n")
    return data


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m hf_analysis.make_dataset [--out CSV] [--seed N]``."""
    parser = argparse.ArgumentParser(
        prog="python -m hf_analysis.make_dataset",
        description="Write the synthetic human-factors dataset (covariance = table 4.2).",
    )
    parser.add_argument("--out", type=Path, default=CSV_PATH, help="CSV path to write")
    parser.add_argument("--seed", type=int, default=SEED, help="random seed")
    args = parser.parse_args(argv)
    meta_path = args.out.with_name(args.out.stem + ".meta.json")
    data = write_dataset(args.out, meta_path, args.seed)
    print(f"wrote {args.out} ({len(data)} rows) and {meta_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
