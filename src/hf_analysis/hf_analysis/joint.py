"""The factorised joint distribution ``P(HF) = prod_g P(group g)`` and conditional inference.

Each group of jointly distributed factors (:func:`hf_analysis.groups.find_groups`) gets
either a multivariate normal (``kind="gaussian"``: sample mean and covariance, ddof=1) or
a Gaussian kernel density estimate (``kind="kde"``: :class:`scipy.stats.gaussian_kde`,
Scott's bandwidth). Groups are independent by assumption (thesis, section "Joint
Probability Distribution of Human Factors"); :func:`hf_analysis.groups.independence_test`
checks that assumption.

Conditioning a new participant's unmeasured factors on the measured ones is exact
Gaussian conditioning inside each group (for the KDE, conditioning of the kernel mixture);
factors whose group has nothing measured keep their marginal distribution.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import optimize, stats

KINDS = ("gaussian", "kde")


@dataclass(frozen=True)
class Prediction:
    """The predictive distribution of one factor: mean, SD and a central interval."""

    factor: str
    mean: float
    sd: float
    lower: float
    upper: float
    source: str  # "given", "conditional" or "marginal"


class GroupModel:
    """The fitted distribution of one group of factors."""

    def __init__(
        self,
        factors: tuple[str, ...],
        points: np.ndarray,
        kind: str = "gaussian",
        mean: np.ndarray | None = None,
        cov: np.ndarray | None = None,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, not {kind!r}")
        self.factors = tuple(factors)
        self.kind = kind
        self.points = np.asarray(points, dtype=float).reshape(-1, len(factors))
        self.mean = self.points.mean(axis=0) if mean is None else np.asarray(mean, float)
        self.cov = (
            np.atleast_2d(np.cov(self.points, rowvar=False, ddof=1))
            if cov is None
            else np.atleast_2d(np.asarray(cov, float))
        )
        self._kde = stats.gaussian_kde(self.points.T) if kind == "kde" else None

    @property
    def n_parameters(self) -> int:
        """Free parameters of the Gaussian (mean + covariance); bandwidth only for a KDE."""
        k = len(self.factors)
        return 1 if self.kind == "kde" else k + k * (k + 1) // 2

    def logpdf(self, x: np.ndarray) -> np.ndarray:
        """Log density at the rows of ``x`` (``m x k``)."""
        x = np.asarray(x, dtype=float).reshape(-1, len(self.factors))
        if self._kde is not None:
            return self._kde.logpdf(x.T)
        return np.atleast_1d(stats.multivariate_normal(self.mean, self.cov).logpdf(x))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n x k`` draws."""
        if self._kde is not None:
            return self._kde.resample(n, seed=rng).T
        return rng.multivariate_normal(self.mean, self.cov, size=n)

    def condition(self, given: dict[str, float], level: float) -> list[Prediction]:
        """Predictions of this group's factors given the measured ones among them."""
        idx_g = [i for i, f in enumerate(self.factors) if f in given]
        idx_u = [i for i, f in enumerate(self.factors) if f not in given]
        out = [
            Prediction(
                self.factors[i],
                given[self.factors[i]],
                0.0,
                given[self.factors[i]],
                given[self.factors[i]],
                "given",
            )
            for i in idx_g
        ]
        if not idx_u:
            return out
        source = "conditional" if idx_g else "marginal"
        x_g = np.array([given[self.factors[i]] for i in idx_g])
        if self._kde is None:
            centres, weights, cov = self.mean[None, :], np.ones(1), self.cov
        else:
            centres, weights, cov = self.points, np.ones(len(self.points)), self._kde.covariance
        means, cond_cov, weights = _condition_mixture(centres, weights, cov, idx_g, idx_u, x_g)
        for col, i in enumerate(idx_u):
            mean, sd, lo, hi = _mixture_summary(
                means[:, col], np.sqrt(cond_cov[col, col]), weights, level
            )
            out.append(Prediction(self.factors[i], mean, sd, lo, hi, source))
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable parameters (the KDE keeps its data points)."""
        d: dict[str, Any] = {
            "factors": list(self.factors),
            "kind": self.kind,
            "mean": self.mean.tolist(),
            "cov": self.cov.tolist(),
        }
        if self.kind == "kde":
            d["points"] = self.points.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GroupModel:
        """Inverse of :meth:`to_dict`."""
        kind = d["kind"]
        points = np.asarray(d["points"] if kind == "kde" else [d["mean"]], dtype=float)
        return cls(tuple(d["factors"]), points, kind, d["mean"], d["cov"])


def _condition_mixture(
    centres: np.ndarray,
    weights: np.ndarray,
    cov: np.ndarray,
    idx_g: list[int],
    idx_u: list[int],
    x_g: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Condition a mixture of Gaussians sharing ``cov`` on ``x[idx_g] = x_g``."""
    if not idx_g:
        return centres[:, idx_u], cov[np.ix_(idx_u, idx_u)], weights / weights.sum()
    s_gg = cov[np.ix_(idx_g, idx_g)]
    s_ug = cov[np.ix_(idx_u, idx_g)]
    gain = np.linalg.solve(s_gg, s_ug.T).T  # S_ug S_gg^-1
    resid = x_g[None, :] - centres[:, idx_g]
    means = centres[:, idx_u] + resid @ gain.T
    cond_cov = cov[np.ix_(idx_u, idx_u)] - gain @ s_ug.T
    logw = np.log(weights) + stats.multivariate_normal(np.zeros(len(idx_g)), s_gg).logpdf(
        resid
    ).reshape(-1)
    w = np.exp(logw - logw.max())
    return means, cond_cov, w / w.sum()


def _mixture_summary(
    means: np.ndarray, sd: float, weights: np.ndarray, level: float
) -> tuple[float, float, float, float]:
    """Mean, SD and central ``level`` interval of a 1-D Gaussian mixture with common ``sd``."""
    mean = float(weights @ means)
    var = float(weights @ (means - mean) ** 2) + sd**2
    alpha = (1.0 - level) / 2.0
    if len(means) == 1:
        lo, hi = stats.norm.ppf([alpha, 1.0 - alpha], loc=means[0], scale=sd)
        return mean, float(np.sqrt(var)), float(lo), float(hi)

    def cdf(x: float) -> float:
        return float(weights @ stats.norm.cdf(x, loc=means, scale=sd))

    span = (means.min() - 10 * sd, means.max() + 10 * sd)
    lo = optimize.brentq(lambda x: cdf(x) - alpha, *span)
    hi = optimize.brentq(lambda x: cdf(x) - (1.0 - alpha), *span)
    return mean, float(np.sqrt(var)), float(lo), float(hi)


class FactorisedJoint:
    """``P(HF) = prod_g P(group g)`` over independent groups of factors."""

    def __init__(self, groups: list[GroupModel]) -> None:
        self.groups = list(groups)
        self.factors = tuple(f for g in self.groups for f in g.factors)
        if len(set(self.factors)) != len(self.factors):
            raise ValueError("a factor belongs to more than one group")

    @classmethod
    def fit(
        cls, data: pd.DataFrame, groups: list[tuple[str, ...]], kind: str = "gaussian"
    ) -> FactorisedJoint:
        """Fit one distribution of ``kind`` per group to the columns of ``data``."""
        return cls([GroupModel(tuple(g), data[list(g)].to_numpy(float), kind) for g in groups])

    @property
    def kind(self) -> str:
        """The kind of the group models (``"gaussian"`` or ``"kde"``)."""
        kinds = {g.kind for g in self.groups}
        return kinds.pop() if len(kinds) == 1 else "mixed"

    @property
    def n_parameters(self) -> int:
        """Total free parameters over the groups."""
        return sum(g.n_parameters for g in self.groups)

    def logpdf(self, data: pd.DataFrame) -> np.ndarray:
        """Log density of each row of ``data`` (columns by name)."""
        return sum(g.logpdf(data[list(g.factors)].to_numpy(float)) for g in self.groups)

    def log_likelihood(self, data: pd.DataFrame) -> float:
        """Sum of :meth:`logpdf` over the rows."""
        return float(np.sum(self.logpdf(data)))

    def sample(self, n: int, seed: int | np.random.Generator | None = None) -> pd.DataFrame:
        """``n`` draws of all factors, groups drawn independently."""
        rng = np.random.default_rng(seed)
        parts = [pd.DataFrame(g.sample(n, rng), columns=list(g.factors)) for g in self.groups]
        return pd.concat(parts, axis=1)[list(self.factors)]

    def condition(self, given: dict[str, float], level: float = 0.95) -> list[Prediction]:
        """Predict every factor of a new participant from the measured ones in ``given``.

        Raises
        ------
        ValueError
            For an unknown factor name, a non-finite value or a level outside (0, 1).
        """
        if not 0.0 < level < 1.0:
            raise ValueError(f"level must be in (0, 1), not {level}")
        unknown = sorted(set(given) - set(self.factors))
        if unknown:
            raise ValueError(
                f"unknown factor(s) {', '.join(unknown)}; known: {', '.join(self.factors)}"
            )
        bad = [k for k, v in given.items() if not np.isfinite(v)]
        if bad:
            raise ValueError(f"non-finite value for {', '.join(bad)}")
        predictions = {p.factor: p for g in self.groups for p in g.condition(given, level)}
        return [predictions[f] for f in self.factors]

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable model."""
        return {
            "model": "factorised_joint",
            "version": 1,
            "groups": [g.to_dict() for g in self.groups],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FactorisedJoint:
        """Inverse of :meth:`to_dict`."""
        if d.get("model") != "factorised_joint":
            raise ValueError("not a factorised-joint model file")
        return cls([GroupModel.from_dict(g) for g in d["groups"]])
