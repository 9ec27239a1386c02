#!/usr/bin/env python3
"""Throughput of squeal_ros.bag against the official mcap / mcap_ros2 readers.

Generates, in a temporary directory, a bag of three std_msgs/Float64 topics at 100 Hz for
1000 s (300 000 messages, interleaved in log-time order like a recording, rosbag2 defaults:
uncompressed 768 KiB chunks) plus a zstd copy, then prints messages/s (median of --runs) for:
  read:  mcap_ros2 read_ros2_messages (log-time order), mcap raw iter_messages (file order),
         squeal iter_messages (raw, file order), squeal iter_samples, squeal iter_sample_batches
  write: Float64 per message, Float64 write_batch, a mix incl. DiagnosticArray at 1 Hz
  replay: read + 6 Float64 result topics per input sample (per message / batched)
  memory: tracemalloc peak and fresh-process max RSS of iter_samples, 100 s vs 1000 s bag
Figures only -- nothing is asserted.
Usage: python3 bench/bench_bag_io.py [--runs 3] [--seconds 1000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from squeal_ros.bag import (
    ResultsWriter,
    iter_messages,
    iter_sample_batches,
    iter_samples,
    open_bag,
)  # noqa: E402

TOPICS = ("/wheel/speed", "/rail/lateral_force", "/curve/radius")
SEL = {t.split("/")[-1]: (t, "std_msgs/msg/Float64", "data") for t in TOPICS}


def timeline(seconds: float):
    """Merged (log_time, topic index, value) of three 100 Hz topics with phase and jitter."""
    n = int(seconds * 100)
    rng = np.random.default_rng(1)
    t = np.concatenate(
        [
            1_700_000_000_000_000_000
            + np.arange(n) * 10_000_000
            + i * 3_300_000
            + rng.integers(0, 500_000, n)
            for i in range(3)
        ]
    )
    idx = np.repeat(np.arange(3), n)
    order = np.argsort(t, kind="stable")
    return t[order], idx[order], rng.standard_normal(3 * n)


def write_bag(path, seconds, compression="", chunk_size=768 * 1024, chunk_crc=False):
    t, idx, v = timeline(seconds)
    with ResultsWriter(
        path, compression=compression, chunk_size=chunk_size, chunk_crc=chunk_crc, fsync=False
    ) as w:
        for topic in TOPICS:
            w.add_topic(topic, "std_msgs/msg/Float64")
        names = [TOPICS[i] for i in idx.tolist()]
        for topic, lt, val in zip(names, t.tolist(), v.tolist()):
            w.write(topic, lt, val)
    return len(t)


def timed(fn, runs):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        n = fn()
        times.append(time.perf_counter() - t0)
    return n, statistics.median(times)


def report(label, n, secs):
    print(f"  {label:<52} {n / secs:>12,.0f} msgs/s  ({secs:6.3f} s for {n:,})")


def read_ros2(path):
    from mcap_ros2.reader import read_ros2_messages

    n = 0
    for m in read_ros2_messages(path):
        _ = m.ros_msg.data
        n += 1
    return n


def read_raw(path):
    from mcap.reader import make_reader

    n = 0
    with open(path, "rb") as f:
        for _s, _c, m in make_reader(f).iter_messages(log_time_order=False):
            _ = m.data
            n += 1
    return n


def read_squeal_raw(path):
    n = 0
    for m in iter_messages(path):
        _ = m.data
        n += 1
    return n


def read_squeal(path):
    n = 0
    for s in iter_samples(path, SEL):
        _ = s.value
        n += 1
    return n


def read_squeal_batches(path):
    return sum(len(b) for b in iter_sample_batches(path, SEL))


def write_per_message(path, t, idx, v):
    with ResultsWriter(path, fsync=False) as w:
        for topic in TOPICS:
            w.add_topic(topic, "std_msgs/msg/Float64")
        write = w.write
        for topic, lt, val in zip([TOPICS[i] for i in idx.tolist()], t.tolist(), v.tolist()):
            write(topic, lt, val)
    return len(t)


def write_batched(path, t, idx, v, block=3000):
    with ResultsWriter(path, fsync=False) as w:
        for topic in TOPICS:
            w.add_topic(topic, "std_msgs/msg/Float64")
        for s in range(0, len(t), block):
            ts, ids, vs = t[s : s + block], idx[s : s + block], v[s : s + block]
            for i, topic in enumerate(TOPICS):
                m = ids == i
                w.write_batch(topic, ts[m], vs[m])
    return len(t)


def write_mix(path, t, idx, v):
    diag_every = 300  # three 100 Hz topics -> one DiagnosticArray per second
    n = 0
    with ResultsWriter(path, fsync=False) as w:
        for topic in TOPICS:
            w.add_topic(topic, "std_msgs/msg/Float64")
        w.add_topic("/squeal/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        w.add_topic("/squeal/state", "std_msgs/msg/String")
        for k, (i, lt, val) in enumerate(zip(idx.tolist(), t.tolist(), v.tolist())):
            w.write(TOPICS[i], lt, val)
            n += 1
            if k % diag_every == 0:
                w.write(
                    "/squeal/diagnostics",
                    lt,
                    {
                        "header": {"stamp": lt, "frame_id": "squeal"},
                        "status": [
                            {
                                "level": 0,
                                "name": "squeal_ros/predictor",
                                "message": "ok",
                                "hardware_id": "bogie1",
                                "values": [
                                    {"key": "level_db", "value": f"{val:.2f}"},
                                    {"key": "samples", "value": str(k)},
                                ],
                            }
                        ],
                    },
                )
                w.write("/squeal/state", lt, "NO_SQUEAL" if val < 1 else "SQUEAL")
                n += 2
    return n


OUT = [f"/squeal/out{i}" for i in range(6)]


def replay_per_message(src, dst):
    n = 0
    with ResultsWriter(dst, fsync=False) as w:
        for topic in OUT:
            w.add_topic(topic, "std_msgs/msg/Float64")
        write = w.write
        for s in iter_samples(src, SEL):
            lt, x = s.log_time_ns, s.value
            for topic in OUT:
                write(topic, lt, x)
            n += 1
    return n


def replay_batched(src, dst):
    n = 0
    with ResultsWriter(dst, fsync=False) as w:
        for topic in OUT:
            w.add_topic(topic, "std_msgs/msg/Float64")
        for b in iter_sample_batches(src, SEL):
            w.write_batches({topic: (b.log_time_ns, b.value * k) for k, topic in enumerate(OUT)})
            n += len(b)
    return n


def peak_memory(path):
    tracemalloc.start()
    read_squeal(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def max_rss_mb(path):
    """Peak RSS (VmHWM; ru_maxrss would survive exec) of a fresh interpreter reading ``path``."""
    code = (
        "import sys; sys.path.insert(0, sys.argv[2]); import bench_bag_io as b; "
        "b.read_squeal(sys.argv[1]); "
        "print([l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')][0])"
    )
    here = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run(
        [sys.executable, "-c", code, path, here], check=True, capture_output=True, text=True
    ).stdout
    return int(out) / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=1000.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = os.path.join(tmp, "in.mcap")
        zbag = os.path.join(tmp, "in_zstd.mcap")
        n = write_bag(bag, args.seconds)
        write_bag(zbag, args.seconds, compression="zstd", chunk_size=1 << 20, chunk_crc=True)
        info = open_bag(bag)
        print(
            f"bag: {n:,} Float64 messages on {len(info.topics)} topics, "
            f"{os.path.getsize(bag) / 1e6:.1f} MB raw, {os.path.getsize(zbag) / 1e6:.1f} MB zstd"
        )
        for label, path in (("rosbag2 default (uncompressed)", bag), ("zstd + CRC", zbag)):
            # each lambda is called by timed() within this iteration: path is the current one
            print(f"read, {label}:")
            report(
                "mcap_ros2 read_ros2_messages (log-time order)",
                *timed(lambda: read_ros2(path), args.runs),  # noqa: B023
            )
            report(
                "mcap iter_messages raw (file order)",
                *timed(lambda: read_raw(path), args.runs),  # noqa: B023
            )
            report(
                "squeal iter_messages raw (file order)",
                *timed(lambda: read_squeal_raw(path), args.runs),  # noqa: B023
            )
            report(
                "squeal iter_samples (log-time order)",
                *timed(lambda: read_squeal(path), args.runs),  # noqa: B023
            )
            report(
                "squeal iter_sample_batches",
                *timed(lambda: read_squeal_batches(path), args.runs),  # noqa: B023
            )
        t, idx, v = timeline(args.seconds)
        out = os.path.join(tmp, "out.mcap")
        print("write (zstd, CRC):")
        report(
            "Float64 write() per message",
            *timed(lambda: write_per_message(out, t, idx, v), args.runs),
        )
        report(
            "Float64 write_batch() (3000 msgs/call)",
            *timed(lambda: write_batched(out, t, idx, v), args.runs),
        )
        report(
            "mix: Float64 + DiagnosticArray + String at 1 Hz",
            *timed(lambda: write_mix(out, t, idx, v), args.runs),
        )
        print("replay (read + 6 Float64 results per input sample; msgs = input samples):")
        report(
            "per message: iter_samples + 6x write()",
            *timed(lambda: replay_per_message(bag, out), args.runs),
        )
        report(
            "batched: iter_sample_batches + write_batches()",
            *timed(lambda: replay_batched(bag, out), args.runs),
        )
        short = os.path.join(tmp, "short.mcap")
        write_bag(short, args.seconds / 10)
        print("memory while reading with iter_samples:")
        for label, path in (
            (f"{args.seconds / 10:g} s bag", short),
            (f"{args.seconds:g} s bag", bag),
        ):
            print(
                f"  {label:<12} tracemalloc peak {peak_memory(path) / 1e6:6.2f} MB, "
                f"max RSS of a fresh process {max_rss_mb(path):6.1f} MB"
            )


if __name__ == "__main__":
    main()
