"""Print the parameter tables of every node (Markdown), from the nodes' declared PARAMS.

The README's parameter tables are this script's output; tests/test_docs.py checks that
every declared parameter is documented there.
"""

from __future__ import annotations

import importlib

NODES = (
    ("gripper_sim", "gripper_sim.sim_node", "GripperSimNode"),
    ("gripper_driver", "gripper_sim.driver_node", "GripperDriverNode"),
    ("fsr_driver", "fsr_driver.driver_node", "FsrDriverNode"),
    ("slip_sensor", "slip_sensor.sensor_node", "SlipSensorNode"),
    ("slip_filter", "slip_sensor.filter_node", "SlipFilterNode"),
    ("grasp_controller", "adaptive_grasp.controller_node", "GraspControllerNode"),
    ("grasp_supervisor", "adaptive_grasp.supervisor_node", "GraspSupervisorNode"),
)


def node_params(module: str, cls: str) -> list:
    return list(getattr(importlib.import_module(module), cls).PARAMS)


def _range(spec) -> str:
    if spec.choices:
        return ", ".join(spec.choices)
    if spec.min is None and spec.max is None:
        return ""
    return f"[{spec.min:g}, {spec.max:g}]"


def tables() -> str:
    out = []
    for exe, module, cls in NODES:
        out += [f"#### `{exe}` (`{module}:{cls}`)", "",
                "| parameter | default | range / choices | unit | meaning |",
                "|---|---|---|---|---|"]
        for spec in node_params(module, cls):
            ro = " (read-only)" if spec.read_only else ""
            out.append(f"| `{spec.name}` | `{spec.default!r}` | {_range(spec)} | {spec.unit} | "
                       f"{spec.description}{ro} |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(tables())
