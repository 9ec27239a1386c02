"""Benchmark: replay cost and memory against a gap in log time (prints figures; no thresholds).

Replays the same 60 s of inputs (alpha 100 Hz Float64, Odometry 50 Hz, WrenchStamped 100 Hz,
observed squeal 10 Hz, alpha above alpha_c from 20 to 40 s) without a gap, with a gap of
10^5 s and of 10^6 s after 30 s (a logger without a real-time clock), and with one Odometry
stamped 10^6 s ahead: each replay in its own process, wall time and peak RSS of that
process, side by side in one run. ``--code DIR`` replays with the squeal_ros found in DIR
(e.g. an older checkout, for comparison; a replay longer than ``--timeout`` is stopped).

    python bench/bench_replay_gap.py [--repeat 3] [--code DIR] [--timeout 120]
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from squeal_ros.bag import Rosbag2Writer

T0 = 1_700_000_000_000_000_000  # ns
DURATION_S = 60.0
TOPICS = {
    "/angle_of_attack": "std_msgs/msg/Float64",
    "/odom": "nav_msgs/msg/Odometry",
    "/wheel_load": "geometry_msgs/msg/WrenchStamped",
    "/observed_squeal": "std_msgs/msg/Bool",
}


def write_bag(path: Path, gap_s: float = 0.0, future_at_s: float | None = None) -> None:
    """The inputs; log times after DURATION_S / 2 shifted by ``gap_s``; one Odometry stamped
    10^6 s ahead at ``future_at_s``."""
    rng = np.random.default_rng(0)
    events = []
    for topic, rate in (
        ("/angle_of_attack", 100.0),
        ("/odom", 50.0),
        ("/wheel_load", 100.0),
        ("/observed_squeal", 10.0),
    ):
        events += [(t, topic) for t in np.arange(0.0, DURATION_S, 1.0 / rate)]
    events.sort()
    with Rosbag2Writer(path) as writer:
        for topic, type_name in TOPICS.items():
            writer.add_topic(topic, type_name)
        for t, topic in events:
            log_ns = T0 + round(1e9 * (t + (gap_s if t >= DURATION_S / 2 else 0.0)))
            squeal = 20.0 <= t < 40.0  # across the gap
            if topic == "/angle_of_attack":
                writer.write(
                    topic, log_ns, 0.02 if squeal else 0.005 + 0.001 * rng.standard_normal()
                )
            elif topic == "/odom":
                stamp = log_ns + (
                    10**15 if future_at_s is not None and abs(t - future_at_s) < 1e-9 else 0
                )
                writer.write(
                    topic,
                    log_ns,
                    {"header": {"stamp": stamp}, "twist": {"twist": {"linear": {"x": 5.56}}}},
                )
            elif topic == "/wheel_load":
                writer.write(
                    topic, log_ns, {"header": {"stamp": log_ns}, "wrench": {"force": {"z": 45e3}}}
                )
            else:
                writer.write(topic, log_ns, squeal)


def child(bag: str, out: str) -> None:
    """One replay in this process; prints wall time, peak RSS and the summary's figures as JSON."""
    from squeal_ros.offline.replay import load_config, plan_bags, replay_bag

    start = time.perf_counter()
    config = load_config(None)
    folder, plans = plan_bags([bag], config, out)
    folder.mkdir(parents=True, exist_ok=True)
    summary = replay_bag(plans[0], config, folder)
    elapsed = time.perf_counter() - start
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    longest = max((e["end_s"] - e["start_s"] for e in summary["episodes"]), default=0.0)
    print(
        json.dumps(
            {
                "seconds": elapsed,
                "peak_mib": peak_mib,
                "assessments": summary["assessments"],
                "episodes": len(summary["episodes"]),
                "longest_episode_s": longest,
                "future": summary.get("future"),
                "complete": summary["complete"],
                "f1": (summary["validation"] or {}).get("f1"),
            }
        )
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--repeat", type=int, default=3, help="replays per case (median time, max RSS)"
    )
    parser.add_argument(
        "--code",
        default=os.getcwd(),
        help="folder holding the squeal_ros package to run (default: .)",
    )
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="seconds after which a replay is stopped"
    )
    parser.add_argument("--child", nargs=2, metavar=("BAG", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    print(
        f"machine: {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()},"
        f" numpy {np.__version__}, load average {os.getloadavg()[0]:.2f}; code from {args.code}"
    )
    cases = {
        "no gap": {},
        "gap 1e5 s": {"gap_s": 1e5},
        "gap 1e6 s": {"gap_s": 1e6},
        "one stamp 1e6 s ahead": {"future_at_s": 12.0},
    }
    with tempfile.TemporaryDirectory() as folder:
        for label, options in cases.items():
            write_bag(Path(folder) / label.replace(" ", "_"), **options)
        print(
            f"{DURATION_S:.0f} s of inputs, {int(DURATION_S * 250)} input samples per bag;"
            " each replay in its own process"
        )
        results = {label: [] for label in cases}
        for _ in range(args.repeat):  # interleaved, so that the cases see the same machine
            for label in cases:
                bag = Path(folder) / label.replace(" ", "_")
                command = [
                    sys.executable,
                    __file__,
                    "--child",
                    str(bag),
                    str(Path(folder) / "out"),
                ]
                try:
                    output = subprocess.run(
                        command,
                        check=True,
                        capture_output=True,
                        text=True,
                        timeout=args.timeout,
                        env={**os.environ, "PYTHONPATH": args.code},
                    )
                except subprocess.TimeoutExpired:
                    results[label].append(None)
                    continue
                results[label].append(json.loads(output.stdout.splitlines()[-1]))
        base = np.median([r["seconds"] for r in results["no gap"]])
        for label, runs in results.items():
            if None in runs:
                print(f"   {label:22s}: stopped after {args.timeout:g} s")
                continue
            seconds = np.median([r["seconds"] for r in runs])
            last = runs[-1]
            print(
                f"   {label:22s}: {seconds:6.2f} s ({seconds / base:4.2f}x no gap), "
                f"peak RSS {max(r['peak_mib'] for r in runs):6.0f} MiB,"
                f" {last['assessments']} assessments, {last['episodes']} episodes "
                f"(longest {last['longest_episode_s']:.1f} s),"
                f" F1 {last['f1']}, future {last['future']}, complete {last['complete']}"
            )


if __name__ == "__main__":
    main()
