"""Parameters as a typed, range-checked contract.

Each node lists its parameters as :class:`ParamSpec` values. :func:`declare` declares them
with a ``ParameterDescriptor`` (description, range, read-only), validates the start-up
values and installs a callback that rejects bad run-time changes with a reason naming the
parameter. A bad start-up value raises :class:`ParameterError`; ``run_node`` turns that into
a clear message and a non-zero exit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any


class ParameterError(ValueError):
    """A parameter value outside its contract."""


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter: name, default (its type fixes the parameter type), limits."""

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: Sequence[str] | None = None
    read_only: bool = False
    unit: str = ""

    def check(self, value: Any) -> None:
        """Raise ParameterError if ``value`` breaks this spec."""
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(f"parameter '{self.name}' must be a bool, got {value!r}")
            return
        if isinstance(self.default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"parameter '{self.name}' must be a number, got {value!r}")
            if isinstance(self.default, int) and not isinstance(value, int):
                raise ParameterError(f"parameter '{self.name}' must be an integer, got {value!r}")
            if not math.isfinite(float(value)):
                raise ParameterError(f"parameter '{self.name}' must be finite, got {value!r}")
            lo = "-inf" if self.min is None else f"{self.min:g}"
            hi = "inf" if self.max is None else f"{self.max:g}"
            if (self.min is not None and value < self.min) or (
                self.max is not None and value > self.max
            ):
                unit = f" {self.unit}" if self.unit else ""
                raise ParameterError(
                    f"parameter '{self.name}' = {value!r} is outside [{lo}, {hi}]{unit}"
                )
            return
        if isinstance(self.default, str):
            if not isinstance(value, str):
                raise ParameterError(f"parameter '{self.name}' must be a string, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise ParameterError(
                    f"parameter '{self.name}' = {value!r} is not one of {list(self.choices)}"
                )


def check_all(specs: Iterable[ParamSpec], values: dict[str, Any]) -> None:
    """Validate a whole parameter snapshot (raises ParameterError)."""
    for spec in specs:
        spec.check(values[spec.name])


def _descriptor(spec: ParamSpec):
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    if spec.choices:
        text += f" (one of: {', '.join(spec.choices)})"
    desc = ParameterDescriptor(description=text, read_only=spec.read_only)
    is_number = isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool)
    if is_number and (spec.min is not None or spec.max is not None):
        lo = -1e300 if spec.min is None else spec.min
        hi = 1e300 if spec.max is None else spec.max
        if isinstance(spec.default, int):
            desc.integer_range = [IntegerRange(from_value=int(max(lo, -(2**62))),
                                               to_value=int(min(hi, 2**62)), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                            to_value=float(hi), step=0.0)]
    return desc


def declare(node, specs: Sequence[ParamSpec],
            on_change: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; return the validated start-up values.

    Run-time changes are checked against the same specs; an accepted change calls
    ``on_change`` with the new full snapshot.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import InvalidParameterValueException

    values: dict[str, Any] = {}
    by_name = {s.name: s for s in specs}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except InvalidParameterValueException as exc:
            raise ParameterError(f"parameter '{spec.name}': {exc}") from exc
        except Exception as exc:  # wrong type from a YAML file or the command line
            raise ParameterError(f"parameter '{spec.name}': {exc}") from exc
        value = param.value
        if isinstance(spec.default, float) and isinstance(value, int):
            value = float(value)
        spec.check(value)
        values[spec.name] = value

    def _validate(params) -> SetParametersResult:
        snapshot = dict(values)
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            value = p.value
            if isinstance(spec.default, float) and isinstance(value, int):
                value = float(value)
            try:
                spec.check(value)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            snapshot[p.name] = value
        values.update(snapshot)
        if on_change is not None:
            on_change(dict(values))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_validate)
    return dict(values)
