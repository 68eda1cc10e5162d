"""Parameters as a typed, range-checked contract.

Each node lists its parameters as :class:`ParamSpec` values. :func:`declare` declares them
with a ``ParameterDescriptor`` (description, range, read-only) and validates the start-up
values. A run-time change is validated as a whole before anything is stored: every changed
value against its spec, then the node's own cross-checks (``validate``, which builds the
node's configuration from the candidate snapshot) on the full snapshot the change would
make. A rejected change answers ``successful=False`` with the reason and changes nothing;
an accepted one is stored by rclpy and then handed to ``on_change``.

A bad start-up value raises :class:`ParameterError`; ``run_nodes`` turns that into a clear
message and exit code 2. :func:`check_params_file` checks a ``--params-file`` before rcl
reads it, so a malformed file is reported the same way.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Validator = Callable[[dict[str, Any]], object]
"""A node's cross-checks: raises :class:`ParameterError` for a snapshot it cannot run with
(whatever it returns, the configuration it built for instance, is ignored)."""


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

    def coerce(self, value: Any) -> Any:
        """``value`` as this parameter's type where that is lossless (an int for a float)."""
        if (
            isinstance(self.default, float)
            and isinstance(value, int)
            and not isinstance(value, bool)
        ):
            return float(value)
        return value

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


FRAME_PREFIX = ParamSpec(
    "frame_prefix",
    "",
    "prepended to every frame id this node stamps (e.g. 'left/' for the "
    "gripper in namespace /left), as robot_state_publisher's frame_prefix",
    read_only=True,
)
"""The frame prefix every node that stamps messages declares (:func:`frame_id`)."""


def frame_id_spec(default: str, name: str = "frame_id", what: str = "its messages") -> ParamSpec:
    """Declare a node's frame id parameter (read-only: stamped into every message it publishes)."""
    return ParamSpec(
        name, default, f"header.frame_id of {what}, after frame_prefix", read_only=True
    )


def frame_id(values: Mapping[str, Any], name: str = "frame_id") -> str:
    """``frame_prefix + <name>`` of a parameter snapshot: the frame id the node stamps.

    Raises ParameterError unless it is a tf2 frame id: not empty, no leading '/', no
    whitespace.
    """
    frame = f"{values.get('frame_prefix', '')}{values[name]}"
    if not frame or frame.startswith("/") or any(c.isspace() for c in frame):
        raise ParameterError(
            f"parameters 'frame_prefix' + '{name}' = {frame!r} is not a "
            "frame id (not empty, no leading '/', no whitespace)"
        )
    return frame


def apply_change(
    specs: Sequence[ParamSpec],
    current: Mapping[str, Any],
    changes: Iterable[tuple[str, Any]],
    validate: Validator | None = None,
) -> dict[str, Any]:
    """Return the full snapshot ``changes`` would make of ``current``, validated as a whole.

    ``changes`` are ``(name, value)`` pairs; names without a spec (``use_sim_time``, QoS
    overrides) are left to rclpy. Each changed value is checked against its spec, then
    ``validate`` runs on the candidate snapshot. Raises :class:`ParameterError` with the
    reason (naming the change) if any check fails; ``current`` is never modified.
    """
    by_name = {s.name: s for s in specs}
    candidate = dict(current)
    changed: list[str] = []
    for name, value in changes:
        spec = by_name.get(name)
        if spec is None:
            continue
        value = spec.coerce(value)
        spec.check(value)
        candidate[name] = value
        changed.append(f"{name} = {value!r}")
    if changed and validate is not None:
        try:
            validate(dict(candidate))
        except ValueError as exc:  # ParameterError, or a core's own check
            raise ParameterError(f"{', '.join(changed)} rejected: {exc}") from None
    return candidate


def rename_fields(text: str, names: Mapping[str, str]) -> str:
    """Replace every whole word of ``text`` that is a key of ``names`` by its value.

    Used to tell a core's message about its fields in the node's parameter names.
    """
    return re.sub(r"\b\w+\b", lambda m: names.get(m[0], m[0]), text)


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
            desc.integer_range = [
                IntegerRange(
                    from_value=int(max(lo, -(2**62))), to_value=int(min(hi, 2**62)), step=0
                )
            ]
        else:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
    return desc


def declare(
    node,
    specs: Sequence[ParamSpec],
    validate: Validator | None = None,
    on_change: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; return the validated start-up values.

    ``validate`` is the node's cross-check of a full snapshot (it raises ParameterError,
    typically by building the node's configuration from it). It runs on the start-up
    values (a failure raises ParameterError) and on every run-time change before anything
    is stored (a failure answers ``successful=False`` with the reason and leaves the
    parameters as they were). ``on_change`` gets the new full snapshot after rclpy stored
    an accepted change; it must not fail, since ``validate`` accepted that snapshot.
    """
    from rcl_interfaces.msg import SetParametersResult

    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except Exception as exc:  # out of range, or a wrong type from a YAML file or -p
            raise ParameterError(f"parameter '{spec.name}': {exc}") from exc
        value = spec.coerce(param.value)
        spec.check(value)
        values[spec.name] = value
    if validate is not None:
        try:
            validate(dict(values))
        except ValueError as exc:  # ParameterError, or a core's own check
            raise ParameterError(str(exc)) from None

    def check_change(params) -> SetParametersResult:
        try:
            apply_change(specs, values, ((p.name, p.value) for p in params), validate)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def commit(params) -> None:
        new = apply_change(specs, values, ((p.name, p.value) for p in params))
        if new == values:
            return
        values.update(new)
        if on_change is not None:
            on_change(dict(values))

    node.add_on_set_parameters_callback(check_change)
    node.add_post_set_parameters_callback(commit)
    return dict(values)


# ------------------------------------------------------------------------- params files
def params_files(argv: Sequence[str]) -> list[str]:
    """Return the files named by ``--params-file`` among the ROS arguments of ``argv``.

    ROS arguments are the ones after ``--ros-args``, up to a ``--`` (there may be several
    such sections).
    """
    files: list[str] = []
    in_ros_args = False
    args = list(argv)
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and arg == "--params-file" and i + 1 < len(args):
            files.append(args[i + 1])
            i += 1
        i += 1
    return files


def _yaml_error(exc: Exception) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if mark is None:
        return f"invalid YAML: {problem}"
    return f"invalid YAML at line {mark.line + 1}, column {mark.column + 1}: {problem}"


def _scalar_kind(value: Any) -> str | None:
    for kind in (bool, int, float, str):
        if isinstance(value, kind):
            return kind.__name__
    return None


def _check_values(values: Mapping, node: str, prefix: str = "") -> None:
    for name, value in values.items():
        full = f"{prefix}{name}"
        if isinstance(value, Mapping):
            _check_values(value, node, f"{full}.")  # "a: {b: 1}" is parameter a.b
        elif isinstance(value, list):
            kinds = {_scalar_kind(v) for v in value}
            if None in kinds or len(kinds) > 1:
                raise ParameterError(
                    f"parameter '{full}' of '{node}' must be a list of values "
                    f"of one type (bool, int, float or string), got {value!r}"
                )


def _check_namespace(tree: Mapping, where: str) -> None:
    for key, value in tree.items():
        if key == "ros__parameters":
            if not isinstance(value, Mapping):
                raise ParameterError(
                    f"'ros__parameters' of '{where}' must be a mapping of "
                    f"parameter names to values, got {value!r}"
                )
            _check_values(value, where)
            continue
        path = f"{where}/{key}" if where else str(key)
        if not isinstance(value, Mapping):
            raise ParameterError(
                f"'{path}' must be a node name or namespace holding "
                f"'ros__parameters', got {value!r}"
            )
        _check_namespace(value, path)


def check_params_file(path: str | Path) -> None:
    """Raise ParameterError (naming the file) unless ``path`` is a readable ROS 2 parameter file.

    Such a file is YAML whose documents map node names (or namespaces) to ``ros__parameters``
    mappings. An empty document sets nothing and is accepted.
    """
    import yaml

    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise ParameterError(f"params file '{path}': cannot read it: {reason}") from None
    try:
        documents = list(yaml.safe_load_all(text))
    except yaml.YAMLError as exc:
        raise ParameterError(f"params file '{path}': {_yaml_error(exc)}") from None
    for document in documents:
        if document is None:
            continue
        if not isinstance(document, Mapping):
            raise ParameterError(
                f"params file '{path}': expected a mapping of node names to "
                f"'ros__parameters' (e.g. '/**: {{ros__parameters: {{...}}}}'), got "
                f"{type(document).__name__} {document!r}"
            )
        try:
            _check_namespace(document, "")
        except ParameterError as exc:
            raise ParameterError(f"params file '{path}': {exc}") from None
