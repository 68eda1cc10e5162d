"""``grasp_bag``: record, play, info, plot and recover rosbag2 MCAP bags.

Exit codes: 0 success, 1 the recording stopped on a write error, 2 bad input (a missing,
truncated or corrupt bag, an unknown type, a bad option), with a one-line message.
Arguments after ``--ros-args`` go to rclpy (remapping, namespace, ``use_sim_time``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence

from grasp_bag.reader import BagError

from .writer import COMPRESSIONS, BagWriteError


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, not {text}")
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, not {text}")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, not {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of all subcommands."""
    parser = argparse.ArgumentParser(
        prog="grasp_bag",
        description="Record, play, inspect, plot and recover rosbag2 MCAP "
        "bags of the grasping graph.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    rec = sub.add_parser(
        "record",
        help="record topics to a new bag",
        description="Record topics (default: every contract topic) to a "
        "new rosbag2 MCAP bag until SIGINT/SIGTERM or --duration.",
    )
    rec.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    rec.add_argument("-o", "--output", required=True, metavar="DIR", help="bag directory to create")
    rec.add_argument(
        "-a",
        "--all",
        action="store_true",
        help="also record every other topic that appears in the graph",
    )
    rec.add_argument("--zstd", action="store_true", help="zstd-compress the chunks")
    rec.add_argument(
        "--compression",
        choices=sorted(COMPRESSIONS),
        default=None,
        help="chunk compression (--zstd is short for --compression zstd)",
    )
    rec.add_argument(
        "--chunk-size",
        type=_positive_int,
        default=1 << 20,
        metavar="BYTES",
        help="close a chunk at this size (default 1 MiB)",
    )
    rec.add_argument(
        "--chunk-duration",
        type=_positive_float,
        default=1.0,
        metavar="S",
        help="close a chunk at this age, bounding crash losses (default 1 s)",
    )
    rec.add_argument(
        "--queue",
        type=_positive_int,
        default=50_000,
        metavar="N",
        help="messages queued ahead of the writer before drops (default 50000)",
    )
    rec.add_argument(
        "--duration", type=_positive_float, default=None, metavar="S", help="stop after S seconds"
    )
    rec.add_argument(
        "--use-header-stamp",
        action="store_true",
        help="log time = header.stamp where the type has a header",
    )

    ply = sub.add_parser("play", help="publish a bag with its original timing")
    ply.add_argument("bag", metavar="BAG")
    ply.add_argument(
        "--rate", type=_positive_float, default=1.0, metavar="R", help="speed factor (default 1)"
    )
    ply.add_argument(
        "--start-offset",
        type=_non_negative_float,
        default=0.0,
        metavar="S",
        help="skip the first S seconds",
    )
    ply.add_argument("--loop", action="store_true", help="play again and again")
    ply.add_argument(
        "--topics", nargs="+", default=None, metavar="T", help="play only these topics"
    )
    ply.add_argument(
        "--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish topic FROM as TO"
    )
    ply.add_argument(
        "--clock",
        nargs="?",
        type=_positive_float,
        const=40.0,
        default=None,
        metavar="HZ",
        help="publish /clock at HZ (default 40 Hz)",
    )
    ply.add_argument(
        "--delay",
        type=_non_negative_float,
        default=0.0,
        metavar="S",
        help="wait S seconds before playing",
    )
    ply.add_argument(
        "--wait-for-subscribers",
        nargs="?",
        type=_positive_float,
        const=10.0,
        default=None,
        metavar="S",
        help="start once every topic has a subscriber (at most S s, default 10)",
    )

    inf = sub.add_parser("info", help="summarise a bag")
    inf.add_argument("bag", metavar="BAG")
    inf.add_argument("--json", action="store_true", help="print JSON")

    plt = sub.add_parser("plot", help="plot forces, slip velocities and grasp phases")
    plt.add_argument("bag", metavar="BAG")
    plt.add_argument("-o", "--output", required=True, metavar="PNG")
    plt.add_argument("--title", default=None)

    rcv = sub.add_parser("recover", help="make a bag of a killed recorder whole again")
    rcv.add_argument("bag", metavar="BAG_OR_MCAP")
    rcv.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="OUT",
        help="new bag directory (default: repair in place, keep <file>.orig; "
        "refused when <file>.orig exists)",
    )
    return parser


def _run(ns: argparse.Namespace, ros_args: list[str]) -> int:
    if ns.command == "record":
        from .record import record

        compression = ns.compression or ("zstd" if ns.zstd else "none")
        stats = record(
            ns.output,
            ns.topics or None,
            duration_s=ns.duration,
            args=ros_args,
            all_topics=ns.all,
            compression=compression,
            chunk_size=ns.chunk_size,
            chunk_duration_s=ns.chunk_duration,
            queue_size=ns.queue,
            use_header_stamp=ns.use_header_stamp,
        )
        print(f"grasp_bag record: {stats.summary()}", file=sys.stderr, flush=True)
        return 1 if stats.error else 0
    if ns.command == "play":
        from .play import play

        stats = play(
            ns.bag,
            rate=ns.rate,
            start_offset_s=ns.start_offset,
            loop=ns.loop,
            topics=ns.topics,
            remap=ns.remap,
            clock_hz=ns.clock,
            delay_s=ns.delay,
            wait_for_subscribers_s=ns.wait_for_subscribers,
            args=ros_args,
        )
        print(f"grasp_bag play: {stats.summary()}", file=sys.stderr, flush=True)
        return 0
    if ns.command == "info":
        from .info import bag_info, format_info

        info = bag_info(ns.bag)
        print(json.dumps(info, indent=2) if ns.json else format_info(info))
        return 0
    if ns.command == "plot":
        from .plot import plot_bag

        notes = plot_bag(ns.bag, ns.output, ns.title)
        for note in notes:
            print(f"grasp_bag plot: {note}", file=sys.stderr)
        print(f"grasp_bag plot: wrote {ns.output}")
        return 0
    if ns.command == "recover":
        from .recover import recover

        report = recover(ns.bag, ns.output)
        print(f"grasp_bag recover: {report.summary()}")
        return 0
    raise AssertionError(ns.command)  # pragma: no cover - argparse enforces the choices


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``grasp_bag`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    ns = build_parser().parse_args(argv)
    try:
        code = _run(ns, ["grasp_bag", *ros_args])
    except (BagError, BagWriteError) as exc:
        print(f"grasp_bag {ns.command}: error: {exc}", file=sys.stderr)
        code = 2
    except BrokenPipeError:  # the reader of our output went away (grasp_bag info | head)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    except OSError as exc:
        print(f"grasp_bag {ns.command}: error: {exc}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    main()
