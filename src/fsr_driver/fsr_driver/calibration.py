"""FSR calibration: reading (voltage or ratio) -> force; fitting from known masses; YAML.

The thesis calibrated its FlexiForce A201 by applying known weights (0-1000 g) and fitting a
curve to the measured voltages (ch. 3, "Force Sensor"). This module does the same, without
ROS:

* **Models** of force versus reading ``x`` (volts, or the ratio ``V / supply_v`` that a
  Phidget VoltageRatioInput reports):

  - ``power``:  ``F = a * x ** b``, the inverse of :func:`fsr_driver.fsr_model.
    force_to_voltage` (``a = F_fs / V_fs ** (1/n)``, ``b = 1/n``), so the nominal curve is
    one of its members;
  - ``poly2``, ``poly3``: ``F = c0 + c1 x + ... + ck x**k``.

* **Fitting** (:func:`fit`): masses in grams become forces ``m * g``; each model is
  fitted by least squares in force, scored by cross-validated RMSE (leave-one-out up to
  :data:`LOO_MAX_POINTS` points, 10-fold beyond) and the best model that increases
  monotonically over the calibrated span wins.
* **Applying** (:meth:`Calibration.to_force`): readings are clipped to the input's span
  (``0..supply_v`` V or ``0..1``), converted, and forces clipped to ``0..full_scale_n``.
  Beyond the readings used in the fit (``valid_range``) the power law follows its own
  curve and a polynomial continues along its tangent at the range end, so the curve stays
  monotonic; :meth:`Calibration.out_of_range` flags such readings and
  :meth:`Calibration.saturated` those at the input's top rail or at full-scale force.

YAML schema (``format: fsr_calibration/1``)::

    format: fsr_calibration/1
    model: power                 # power | poly2 | poly3
    parameters: [a, b]           # power: F = a*x**b; polyK: [c0, ..., cK]
    input:
      kind: voltage              # voltage (V) | ratio (V / supply_v)
      supply_v: 5.0              # V; converts between the two kinds
      valid_range: [x_min, x_max]  # readings covered by the calibration data
    full_scale_n: 111.0          # forces are clipped to 0..full_scale_n
    created: 2026-01-01T12:00:00+00:00
    source: example_calibration.csv
    fit:                         # optional statistics of the fit
      n_points: 33
      g: 9.80665
      mass_range_g: [0, 1000]
      rmse_n: 0.02
      max_abs_error_n: 0.05
      cv: {method: leave-one-out, rmse_n: 0.03, max_abs_error_n: 0.06}
      candidates: {power: {cv_rmse_n: 0.03, ...}, poly2: {...}, poly3: {...}}
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from fsr_driver.fsr_model import FULL_SCALE_N, FsrModel, FsrParams
from grasp_common.constants import G

FORMAT = "fsr_calibration/1"

NOMINAL_PARAMS = FsrParams()
"""The FSR chain of :mod:`fsr_driver.fsr_model` with its defaults."""

INPUT_KINDS = ("voltage", "ratio")
MODELS = ("power", "poly2", "poly3")
N_PARAMS = {"power": 2, "poly2": 3, "poly3": 4}
LOO_MAX_POINTS = 60
"""Up to this many points the cross-validation is leave-one-out, above it 10-fold."""

MONOTONIC_TOLERANCE = 0.02
"""A mean reading may fall below the previous (lighter) mass's by this fraction of the
reading span before the data counts as non-monotonic (noise on repeated steps)."""


class CalibrationError(ValueError):
    """Bad calibration input or file; the message says what and where."""


def _rail(kind: str, supply_v: float) -> float:
    return supply_v if kind == "voltage" else 1.0


def _unit(kind: str) -> str:
    return "V" if kind == "voltage" else ""


def _check_kind(kind: str) -> str:
    if kind not in INPUT_KINDS:
        raise CalibrationError(f"input kind must be one of {', '.join(INPUT_KINDS)}, got {kind!r}")
    return kind


def _eval_model(model: str, params: Sequence[float], x: np.ndarray) -> np.ndarray:
    if model == "power":
        a, b = params
        return a * np.power(np.maximum(x, 0.0), b)
    return np.polynomial.polynomial.polyval(x, np.asarray(params, dtype=float))


def _slope(model: str, params: Sequence[float], x: float) -> float:
    if model == "power":
        a, b = params
        return a * b * x ** (b - 1.0) if x > 0 else math.inf
    der = np.polynomial.polynomial.polyder(np.asarray(params, dtype=float))
    return float(np.polynomial.polynomial.polyval(x, der))


@dataclass(frozen=True)
class Calibration:
    """A calibration curve ``F(x)`` for readings of one input kind.

    Attributes
    ----------
    model : str
        ``power``, ``poly2`` or ``poly3``.
    parameters : tuple of float
        ``(a, b)`` for ``power``; ``(c0, ..., ck)`` for ``polyK``.
    input_kind : str
        ``voltage`` (V) or ``ratio`` (V / supply_v).
    supply_v : float
        Supply / ADC reference voltage, V.
    valid_range : (float, float)
        Readings covered by the calibration data, in ``input_kind`` units.
    full_scale_n : float
        Forces are clipped to ``[0, full_scale_n]``; at or above it a reading is saturated.
    created, source : str
        ISO time of the fit and the data it came from.
    fit_stats : dict
        Statistics of the fit (see the module's YAML schema); empty for :func:`nominal`.
    """

    model: str
    parameters: tuple[float, ...]
    input_kind: str = "voltage"
    supply_v: float = 5.0
    valid_range: tuple[float, float] = (0.0, 5.0)
    full_scale_n: float = FULL_SCALE_N
    created: str = ""
    source: str = ""
    fit_stats: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise CalibrationError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")
        _check_kind(self.input_kind)
        params = tuple(float(p) for p in self.parameters)
        if len(params) != N_PARAMS[self.model]:
            raise CalibrationError(
                f"model {self.model} needs {N_PARAMS[self.model]} parameters, got {len(params)}"
            )
        if not all(math.isfinite(p) for p in params):
            raise CalibrationError(f"calibration parameters must be finite, got {params}")
        if self.model == "power" and not (params[0] > 0 and params[1] > 0):
            raise CalibrationError(f"power model needs a > 0 and b > 0, got {params}")
        for name in ("supply_v", "full_scale_n"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise CalibrationError(f"{name} must be finite and > 0, got {value!r}")
        lo, hi = (float(v) for v in self.valid_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise CalibrationError(
                f"valid_range must be two finite increasing readings, got {self.valid_range!r}"
            )
        object.__setattr__(self, "parameters", params)
        object.__setattr__(self, "valid_range", (lo, hi))

    # --- applying ------------------------------------------------------------------------
    @property
    def rail(self) -> float:
        """Top of the input span: ``supply_v`` for voltage, 1 for ratio."""
        return _rail(self.input_kind, self.supply_v)

    def convert(self, reading: ArrayLike, kind: str | None = None) -> np.ndarray:
        """Convert ``reading`` of ``kind`` (default: this calibration's) to its own kind."""
        x = np.asarray(reading, dtype=float)
        kind = self.input_kind if kind is None else _check_kind(kind)
        if kind == self.input_kind:
            return x
        return x * self.supply_v if kind == "ratio" else x / self.supply_v

    def to_force(self, reading: ArrayLike, kind: str | None = None) -> np.ndarray:
        """Force, N, of readings (array or scalar) of ``kind``.

        Non-finite readings give NaN (the caller drops them); see the module docstring for
        clipping and extrapolation.
        """
        x = np.clip(self.convert(reading, kind), 0.0, self.rail)
        lo, hi = self.valid_range
        if self.model == "power":
            force = _eval_model(self.model, self.parameters, x)
        else:
            inside = np.clip(x, lo, hi)
            force = _eval_model(self.model, self.parameters, inside)
            f_lo, f_hi = _eval_model(self.model, self.parameters, np.array([lo, hi]))
            s_lo, s_hi = (
                _slope(self.model, self.parameters, lo),
                _slope(self.model, self.parameters, hi),
            )
            force = np.where(x > hi, f_hi + s_hi * (x - hi), force)
            force = np.where(x < lo, f_lo + s_lo * (x - lo), force)
        return np.clip(force, 0.0, self.full_scale_n)

    def saturated(self, reading: ArrayLike, kind: str | None = None) -> np.ndarray:
        """Return True where the reading is at the input's top rail or the force at full scale."""
        x = self.convert(reading, kind)
        at_rail = x >= self.rail * (1.0 - 1e-9)
        return at_rail | (self.to_force(x) >= self.full_scale_n)

    def out_of_range(self, reading: ArrayLike, kind: str | None = None) -> np.ndarray:
        """Return True where the reading lies outside ``valid_range`` (extrapolated)."""
        x = self.convert(reading, kind)
        lo, hi = self.valid_range
        return (x < lo) | (x > hi)

    # --- files ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Return the YAML document (module docstring)."""
        doc: dict[str, Any] = {
            "format": FORMAT,
            "model": self.model,
            "parameters": [float(p) for p in self.parameters],
            "input": {
                "kind": self.input_kind,
                "supply_v": float(self.supply_v),
                "valid_range": [float(v) for v in self.valid_range],
            },
            "full_scale_n": float(self.full_scale_n),
            "created": self.created,
            "source": self.source,
        }
        if self.fit_stats:
            doc["fit"] = self.fit_stats
        return doc

    @classmethod
    def from_dict(cls, doc: Any, where: str = "calibration") -> Calibration:
        """Build from a parsed YAML document; CalibrationError names the bad key."""
        if not isinstance(doc, dict):
            raise CalibrationError(f"{where}: not a calibration (expected a mapping)")
        if doc.get("format") != FORMAT:
            raise CalibrationError(f"{where}: format must be {FORMAT!r}, got {doc.get('format')!r}")
        try:
            inp = doc["input"]
            params = doc["parameters"]
            if not isinstance(inp, dict) or not isinstance(params, list):
                raise TypeError("'input' must be a mapping and 'parameters' a list")
            return cls(
                model=doc["model"],
                parameters=tuple(float(p) for p in params),
                input_kind=inp["kind"],
                supply_v=float(inp.get("supply_v", 5.0)),
                valid_range=tuple(float(v) for v in inp["valid_range"]),
                full_scale_n=float(doc.get("full_scale_n", FULL_SCALE_N)),
                created=str(doc.get("created", "")),
                source=str(doc.get("source", "")),
                fit_stats=dict(doc.get("fit") or {}),
            )
        except CalibrationError as exc:
            raise CalibrationError(f"{where}: {exc}") from None
        except KeyError as exc:
            raise CalibrationError(f"{where}: missing key {exc}") from None
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"{where}: {exc}") from None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the YAML file."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(f"# FSR calibration: F = {describe_model(self.model)}, x = {self.input_kind}\n")
            yaml.safe_dump(self.to_dict(), f, sort_keys=False, default_flow_style=None)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Calibration:
        """Read a YAML file written by :meth:`save` (or by hand to the same schema)."""
        try:
            with open(path, encoding="utf-8") as f:
                doc = yaml.safe_load(f)
        except OSError as exc:
            raise CalibrationError(f"{path}: cannot read ({exc.strerror})") from None
        except yaml.YAMLError as exc:
            raise CalibrationError(f"{path}: not valid YAML ({exc})") from None
        return cls.from_dict(doc, str(path))


def describe_model(model: str) -> str:
    """Return the model's formula as text."""
    return {
        "power": "a * x**b",
        "poly2": "c0 + c1*x + c2*x**2",
        "poly3": "c0 + c1*x + c2*x**2 + c3*x**3",
    }[model]


def nominal(params: FsrParams = NOMINAL_PARAMS, kind: str = "voltage") -> Calibration:
    """Return the nominal curve of :func:`fsr_driver.fsr_model.voltage_to_force` as a Calibration.

    ``F = F_fs * (V / V_fs) ** (1/n)``: ``a = F_fs / V_fs ** (1/n)`` for voltages,
    ``a = F_fs`` for ratios, ``b = 1/n``.
    """
    _check_kind(kind)
    b = 1.0 / params.exponent
    a = params.full_scale_n / params.supply_v**b if kind == "voltage" else params.full_scale_n
    return Calibration(
        "power",
        (a, b),
        kind,
        params.supply_v,
        (0.0, _rail(kind, params.supply_v)),
        params.full_scale_n,
        source="nominal (fsr_model)",
    )


# --- fitting -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelFit:
    """One model fitted to all points, with its cross-validated error.

    ``residuals_n`` are fitted minus applied forces, N; ``cv_errors_n`` the same for each
    point predicted by the fit without it (or without its fold).
    """

    model: str
    parameters: tuple[float, ...]
    residuals_n: np.ndarray
    cv_errors_n: np.ndarray
    monotonic: bool

    @property
    def rmse_n(self) -> float:
        """Root-mean-square residual of the fit, N."""
        return float(np.sqrt(np.mean(self.residuals_n**2)))

    @property
    def max_abs_error_n(self) -> float:
        """Largest absolute residual of the fit, N."""
        return float(np.max(np.abs(self.residuals_n)))

    @property
    def cv_rmse_n(self) -> float:
        """Root-mean-square cross-validated error, N."""
        return float(np.sqrt(np.mean(self.cv_errors_n**2)))

    @property
    def cv_max_abs_error_n(self) -> float:
        """Largest absolute cross-validated error, N."""
        return float(np.max(np.abs(self.cv_errors_n)))


@dataclass(frozen=True)
class CalibrationResult:
    """The chosen calibration, every candidate fit and the data."""

    calibration: Calibration
    candidates: dict[str, ModelFit]
    masses_g: np.ndarray
    forces_n: np.ndarray
    readings: np.ndarray
    cv_method: str
    skipped: dict[str, str]

    @property
    def best(self) -> ModelFit:
        """The fit of the chosen model."""
        return self.candidates[self.calibration.model]


def _fit_power(x: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    from scipy.optimize import curve_fit

    pos = (x > 0) & (f > 0)
    if np.count_nonzero(pos) >= 2 and np.ptp(np.log(x[pos])) > 0:
        b0, log_a0 = np.polyfit(np.log(x[pos]), np.log(f[pos]), 1)
        p0 = (math.exp(log_a0), min(max(b0, 0.05), 20.0))
    else:
        p0 = (max(float(np.max(f)), 1e-3) / max(float(np.max(x)), 1e-9), 1.0)
    try:
        popt, _ = curve_fit(
            lambda xx, a, b: a * np.power(np.maximum(xx, 0.0), b),
            x,
            f,
            p0=p0,
            bounds=([1e-12, 0.05], [np.inf, 20.0]),
            maxfev=5000,
        )
    except (RuntimeError, ValueError) as exc:
        raise CalibrationError(f"power-law fit did not converge ({exc})") from None
    return float(popt[0]), float(popt[1])


def _fit_model(model: str, x: np.ndarray, f: np.ndarray) -> tuple[float, ...]:
    if model == "power":
        return _fit_power(x, f)
    degree = N_PARAMS[model] - 1
    return tuple(float(c) for c in np.polynomial.polynomial.polyfit(x, f, degree))


def _folds(n: int) -> tuple[str, list[np.ndarray]]:
    if n <= LOO_MAX_POINTS:
        return "leave-one-out", [np.array([i]) for i in range(n)]
    return "10-fold", [np.arange(k, n, 10) for k in range(10)]


def _is_monotonic(model: str, params: Sequence[float], lo: float, hi: float) -> bool:
    grid = np.linspace(lo, hi, 256)
    return bool(np.all(np.diff(_eval_model(model, params, grid)) >= 0))


def _validate(
    masses_g: ArrayLike, readings: ArrayLike, kind: str, supply_v: float
) -> tuple[np.ndarray, np.ndarray]:
    _check_kind(kind)
    if not (math.isfinite(supply_v) and supply_v > 0):
        raise CalibrationError(f"supply voltage must be finite and > 0, got {supply_v!r}")
    try:
        m = np.asarray(masses_g, dtype=float).ravel()
        x = np.asarray(readings, dtype=float).ravel()
    except (TypeError, ValueError):
        raise CalibrationError("masses and readings must be numbers") from None
    if m.shape != x.shape:
        raise CalibrationError(f"{m.size} masses but {x.size} readings")
    if not (np.all(np.isfinite(m)) and np.all(np.isfinite(x))):
        bad = int(np.flatnonzero(~(np.isfinite(m) & np.isfinite(x)))[0])
        raise CalibrationError(f"point {bad + 1}: mass and reading must be finite numbers")
    if np.any(m < 0):
        bad = int(np.flatnonzero(m < 0)[0])
        raise CalibrationError(f"point {bad + 1}: negative mass {m[bad]:g} g")
    rail = _rail(kind, supply_v)
    margin = 0.05 * rail
    outside = (x < -margin) | (x > rail + margin)
    if np.any(outside):
        bad = int(np.flatnonzero(outside)[0])
        unit = _unit(kind)
        raise CalibrationError(
            f"point {bad + 1}: reading {x[bad]:g}{unit} is outside the {kind} span "
            f"0..{rail:g}{unit} (wrong column, input kind or supply voltage?)"
        )
    return m, x


def check_monotonic(
    masses_g: np.ndarray, readings: np.ndarray, tolerance: float = MONOTONIC_TOLERANCE
) -> None:
    """Raise CalibrationError unless mean readings grow with mass (within ``tolerance``)."""
    levels = np.unique(masses_g)
    means = np.array([readings[masses_g == lv].mean() for lv in levels])
    span = float(np.ptp(readings))
    if len(levels) >= 2 and span <= 0:
        raise CalibrationError("readings do not change with mass (is the sensor connected?)")
    drop = np.flatnonzero(np.diff(means) < -tolerance * span)
    if drop.size:
        i = int(drop[0])
        raise CalibrationError(
            f"readings are not increasing with mass: the mean at {levels[i + 1]:g} g "
            f"({means[i + 1]:.4g}) is below that at {levels[i]:g} g ({means[i]:.4g})"
        )


def fit(
    masses_g: ArrayLike,
    readings: ArrayLike,
    kind: str = "voltage",
    supply_v: float = 5.0,
    models: Sequence[str] = MODELS,
    full_scale_n: float = FULL_SCALE_N,
    g: float = G,
    source: str = "",
    now: _dt.datetime | None = None,
) -> CalibrationResult:
    """Fit the FSR curve to known masses and their readings; pick the model by CV error.

    Parameters
    ----------
    masses_g : array_like
        Applied masses, g (>= 0); repeated masses are fine.
    readings : array_like
        Readings of ``kind`` at those masses: volts, or ratios ``V / supply_v``.
    kind : str
        ``voltage`` or ``ratio``.
    supply_v : float
        Supply voltage, V (the span of voltage readings; stored for ratio conversion).
    models : sequence of str
        Candidate models (subset of :data:`MODELS`).
    full_scale_n : float
        Clip limit of the calibration (111 N for the A201).
    g : float
        Gravity for mass -> force, m/s^2.
    source : str
        Name of the data, stored in the calibration.
    now : datetime or None
        Time stamp to store (default: now, UTC).

    Returns
    -------
    CalibrationResult
        The best model (lowest cross-validated RMSE among the monotonic fits) as a
        :class:`Calibration`, all candidate fits and the data.

    Raises
    ------
    CalibrationError
        Bad input: non-finite values, negative masses, readings outside the input span,
        readings that do not grow with mass, too few points or distinct masses.
    """
    m, x = _validate(masses_g, readings, kind, supply_v)
    unknown = [name for name in models if name not in MODELS]
    if unknown or not models:
        raise CalibrationError(
            f"models must be chosen from {', '.join(MODELS)}, got {list(models)}"
        )
    check_monotonic(m, x)
    f = m * 1e-3 * g
    n_levels = len(np.unique(m))
    method, folds = _folds(m.size)
    lo, hi = float(np.min(x)), float(np.max(x))
    candidates: dict[str, ModelFit] = {}
    skipped: dict[str, str] = {}
    for name in models:
        k = N_PARAMS[name]
        if m.size < k + 1 or n_levels < k:
            skipped[name] = (
                f"needs at least {k + 1} points at {k} or more distinct masses "
                f"({m.size} points, {n_levels} masses)"
            )
            continue
        params = _fit_model(name, x, f)
        residuals = _eval_model(name, params, x) - f
        cv = np.empty_like(f)
        for test in folds:
            train = np.setdiff1d(np.arange(m.size), test)
            if len(np.unique(m[train])) < k:
                cv[test] = np.nan
                continue
            cv[test] = _eval_model(name, _fit_model(name, x[train], f[train]), x[test]) - f[test]
        if np.any(np.isnan(cv)):
            skipped[name] = "too few distinct masses for cross-validation"
            continue
        candidates[name] = ModelFit(
            name, params, residuals, cv, _is_monotonic(name, params, lo, hi)
        )
    usable = [c for c in candidates.values() if c.monotonic]
    if not usable:
        if not candidates:
            reasons = "; ".join(f"{k}: {v}" for k, v in skipped.items())
            raise CalibrationError(f"too few calibration points ({m.size}): {reasons}")
        raise CalibrationError(
            "no candidate model increases monotonically over the "
            "calibrated span; add points or use --model power"
        )
    for c in candidates.values():
        if not c.monotonic:
            skipped[c.model] = "not monotonic over the calibrated span"
    best = min(usable, key=lambda c: c.cv_rmse_n)
    stamp = (now or _dt.datetime.now(_dt.UTC)).replace(microsecond=0).isoformat()
    stats = {
        "n_points": int(m.size),
        "g": float(g),
        "mass_range_g": [float(m.min()), float(m.max())],
        "force_range_n": [float(f.min()), float(f.max())],
        "rmse_n": best.rmse_n,
        "max_abs_error_n": best.max_abs_error_n,
        "cv": {
            "method": method,
            "rmse_n": best.cv_rmse_n,
            "max_abs_error_n": best.cv_max_abs_error_n,
        },
        "candidates": {
            c.model: {
                "parameters": [float(p) for p in c.parameters],
                "rmse_n": c.rmse_n,
                "cv_rmse_n": c.cv_rmse_n,
                "cv_max_abs_error_n": c.cv_max_abs_error_n,
                "monotonic": c.monotonic,
            }
            for c in candidates.values()
        },
    }
    calibration = Calibration(
        best.model,
        best.parameters,
        kind,
        float(supply_v),
        (lo, hi),
        float(full_scale_n),
        stamp,
        source,
        stats,
    )
    return CalibrationResult(calibration, candidates, m, f, x, method, skipped)


# --- synthetic data ------------------------------------------------------------------------
def simulate_readings(
    masses_g: ArrayLike,
    kind: str = "voltage",
    params: FsrParams = NOMINAL_PARAMS,
    seed: int | None = 0,
    g: float = G,
) -> np.ndarray:
    """Return the readings the FSR model gives for the masses, in ``kind`` units.

    The model is :class:`fsr_driver.fsr_model.FsrModel` (curve, noise, ADC); used for the example
    data and tests.
    """
    _check_kind(kind)
    m = np.asarray(masses_g, dtype=float).ravel()
    model = FsrModel(params, n=m.size, seed=seed)
    volts = model.measure(m * 1e-3 * g).voltage_v
    return volts if kind == "voltage" else volts / params.supply_v


# --- applying to a live stream ---------------------------------------------------------
@dataclass(frozen=True)
class ForceSample:
    """One calibrated reading of a hardware source.

    ``t`` is the host's monotonic receive time, s; ``t_device`` the time the device
    printed, if any; ``reading`` is in the calibration's input kind.
    """

    t: float
    force_n: float
    reading: float
    saturated: bool
    out_of_range: bool
    t_device: float | None = None


class CalibratedStream:
    """Readings of one hardware channel -> calibrated forces, with staleness and counts.

    Thread-safe: a reader thread or device callback calls :meth:`push`; the node's timer
    calls :meth:`latest` or :meth:`drain`.

    Parameters
    ----------
    calibration : Calibration
        Curve applied to every reading.
    kind : str
        Kind of the pushed readings (``voltage`` or ``ratio``), converted if it differs
        from the calibration's.
    stale_after_s : float
        :meth:`latest` returns None once the newest reading is older than this.
    keep : int
        Readings kept for :meth:`drain` (oldest dropped first).
    """

    def __init__(
        self,
        calibration: Calibration,
        kind: str = "voltage",
        stale_after_s: float = 0.1,
        keep: int = 256,
    ) -> None:
        import threading
        from collections import deque

        _check_kind(kind)
        if not stale_after_s > 0:
            raise CalibrationError(f"stale_after_s must be > 0, got {stale_after_s!r}")
        self.calibration = calibration
        self.kind = kind
        self.stale_after_s = float(stale_after_s)
        self._lock = threading.Lock()
        self._queue: deque[ForceSample] = deque(maxlen=keep)
        self._latest: ForceSample | None = None
        self.readings = 0
        self.saturated = 0
        self.out_of_range = 0

    def push(
        self, reading: float, t: float, t_device: float | None = None, kind: str | None = None
    ) -> ForceSample:
        """Calibrate one reading (of ``kind``, default the stream's) received at ``t``."""
        x = float(self.calibration.convert(reading, kind or self.kind))
        cal = self.calibration
        sample = ForceSample(
            t,
            float(cal.to_force(x)),
            x,
            bool(cal.saturated(x)),
            bool(cal.out_of_range(x)),
            t_device,
        )
        with self._lock:
            self._queue.append(sample)
            self._latest = sample
            self.readings += 1
            self.saturated += sample.saturated
            self.out_of_range += sample.out_of_range
        return sample

    def latest(self, now: float) -> ForceSample | None:
        """Return the newest sample if it is at most ``stale_after_s`` old at ``now``, else None."""
        with self._lock:
            s = self._latest
        if s is None or now - s.t > self.stale_after_s:
            return None
        return s

    def drain(self) -> list[ForceSample]:
        """Every sample pushed since the last call, oldest first."""
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
        return out

    def invalidate(self) -> None:
        """Forget the newest sample (the device went away): :meth:`latest` gives None."""
        with self._lock:
            self._latest = None
            self._queue.clear()
