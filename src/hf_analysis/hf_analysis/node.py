"""Offline ROS 2 node: run the chapter-4 analysis once, publish a JSON summary, exit.

Parameters
----------
input_csv : str
    CSV to analyse; empty = the shipped synthetic dataset.
output_dir : str
    Directory for report, tables, figures, results.json and model.json; empty = none.
linger_s : float
    How long to keep the latched summary available for late subscribers (default 2 s);
    the node leaves earlier once a subscriber has matched and acknowledged it.

The summary (:func:`hf_analysis.analysis.summary`) is a ``std_msgs/String`` on
``hf_analysis/summary`` (reliable, transient local, depth 1). Exit code 0 on success,
2 on bad input or a bad parameter (one-line message).
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from hf_analysis.analysis import run_analysis, summary
from hf_analysis.dataset import DataError, load_csv
from hf_analysis.report import write_outputs

SUMMARY_TOPIC = "hf_analysis/summary"
SUMMARY_QOS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)


class HFAnalysisNode(Node):
    """Runs the analysis on construction and publishes the summary once (latched)."""

    def __init__(self) -> None:
        super().__init__("hf_analysis")
        self.declare_parameter(
            "input_csv",
            "",
            ParameterDescriptor(
                description="CSV with columns RT,SpO,SpV,VP,WM,GD,FD,WV,SV,DP; empty = "
                "shipped synthetic dataset"
            ),
        )
        self.declare_parameter(
            "output_dir",
            "",
            ParameterDescriptor(
                description="directory for report.md, tables, figures, results.json, "
                "model.json; empty = write nothing"
            ),
        )
        self.declare_parameter(
            "linger_s",
            2.0,
            ParameterDescriptor(
                description="seconds to keep the latched summary for late subscribers",
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=600.0)],
            ),
        )
        self.input_csv = str(self.get_parameter("input_csv").value)
        self.output_dir = str(self.get_parameter("output_dir").value)
        self.linger_s = float(self.get_parameter("linger_s").value)
        self.publisher = self.create_publisher(String, SUMMARY_TOPIC, SUMMARY_QOS)

    def run(self) -> dict:
        """Analyse, write outputs if asked, publish and log the summary; raise DataError."""
        start = time.perf_counter()
        analysis = run_analysis(load_csv(self.input_csv or None))
        if self.output_dir:
            write_outputs(analysis, self.output_dir, elapsed_s=time.perf_counter() - start)
        digest = summary(analysis)
        digest["output_dir"] = self.output_dir
        self.publisher.publish(String(data=json.dumps(digest)))
        self.get_logger().info(
            f"{digest['rows_used']} rows; groups {digest['groups']}; PCA keeps "
            f"{digest['n_components']} ({100 * digest['cumulative_kept']:.1f} %); "
            f"independence p = {digest['independence_p_value']:.3g}"
            + (f"; wrote {self.output_dir}" if self.output_dir else "")
        )
        return digest

    def linger(self) -> None:
        """Keep the summary available until a subscriber acknowledged it or linger_s passed."""
        deadline = time.monotonic() + self.linger_s
        while time.monotonic() < deadline:
            if self.publisher.get_subscription_count() > 0:
                remaining = max(deadline - time.monotonic(), 0.5)
                self.publisher.wait_for_all_acked(Duration(seconds=remaining))
                return
            rclpy.spin_once(self, timeout_sec=0.05)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``hf_analysis_node``: run once and exit (0 ok, 2 bad input)."""
    if args is None and any(a in ("-h", "--help") for a in sys.argv[1:2]):
        print(__doc__)
        return 0
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = HFAnalysisNode()
        node.run()
        node.linger()
    except InvalidParameterValueException as exc:
        print(f"hf_analysis_node: bad parameter: {exc}", file=sys.stderr)
        code = 2
    except DataError as exc:
        print(f"hf_analysis_node: error: {exc}", file=sys.stderr)
        code = 2
    except OSError as exc:
        print(f"hf_analysis_node: cannot write output: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code = 130
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
