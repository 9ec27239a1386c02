#!/usr/bin/env python3
"""End-to-end ``squeal-ros replay`` vs a bare mcap_ros2 read loop over the same bag (figures only).

Makes, in a temporary directory, rosbag2 bags (Rosbag2Writer defaults: uncompressed 768 KiB
chunks) of three std_msgs/Float64 topics -- alpha, speed, load -- at 100 Hz, interleaved
like a recording, with the wheel in a curve: speed 20 km/h, load 45 kN, the angle of
attack alternating every 10 s between 5 and 25 mrad (below and above alpha_c = 13.2 mrad)
with noise. Then, each in a fresh process (rate and peak RSS, VmHWM):

1. bare loop: ``for m in mcap_ros2.reader.read_ros2_messages(bag): m.ros_msg.data``;
2. full replay: :func:`squeal_ros.offline.replay.replay_bag` with the default parameters
   (an assessment for every input sample, nominal coupled analysis, risk from 256 draws),
   writing the results bag, the CSV and the summary;

for a short and a long bag (memory must not grow with length), and the ratio of the rates
(goal >= 1.0; the fastest of ``--runs`` bare loops against one replay). Last, where the replay's
time goes, in us per input sample, from timing wrappers put around the stages in this process (a
few tenths of a us per wrapped call).

    python bench/bench_replay.py [--seconds 1000] [--short 100] [--breakdown 60]
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core, as the node

import argparse  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from squeal_ros.bag import Rosbag2Writer  # noqa: E402
from squeal_ros.model.reference import REFERENCE  # noqa: E402

RATE_HZ = 100
TOPICS = {"alpha": "/angle_of_attack", "speed": "/speed", "load": "/load"}
PARAMS = "/**:\n  ros__parameters:\n    inputs:\n" + "".join(
    f'      {name}:\n        topic: "{topic.lstrip("/")}"\n'
    '        type: "std_msgs/msg/Float64"\n        field: "data"\n'
    for name, topic in TOPICS.items()
)


def make_bag(path: Path, seconds: float) -> int:
    """Three Float64 topics at RATE_HZ for ``seconds``; the number of messages."""
    n = int(seconds * RATE_HZ)
    rng = np.random.default_rng(0)
    t = np.arange(n) / RATE_HZ
    series = {
        "alpha": np.where((t // 10) % 2 == 1, 0.025, 0.005) + 2e-4 * rng.standard_normal(n),
        "speed": REFERENCE.speed_m_s * (1 + 0.01 * rng.standard_normal(n)),
        "load": REFERENCE.load_n * (1 + 0.01 * rng.standard_normal(n)),
    }
    start = 1_780_300_800_000_000_000
    with Rosbag2Writer(path, fsync=False) as writer:
        for topic in TOPICS.values():
            writer.add_topic(topic, "std_msgs/msg/Float64")
        write = writer.write
        for k in range(n):
            stamp = start + k * 10_000_000
            for offset, (name, topic) in enumerate(TOPICS.items()):
                write(topic, stamp + offset * 3_300_000, float(series[name][k]))
    return 3 * n


def peak_rss_mb() -> float:
    return (
        int(
            next(line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM"))
        )
        / 1024
    )


def bare_loop(bag: Path) -> int:
    import warnings

    from mcap_ros2.reader import read_ros2_messages

    warnings.simplefilter("ignore", DeprecationWarning)  # mcap_ros2.reader warns on import
    count = 0
    for message in read_ros2_messages(str(next(bag.glob("*.mcap")))):
        _ = message.ros_msg.data
        count += 1
    return count


def full_replay(bag: Path, params: Path, out: Path) -> int:
    from squeal_ros.offline.replay import load_config, plan_bags, replay_bag

    config = load_config(str(params))
    folder, (plan,) = plan_bags([str(bag)], config, out)
    folder.mkdir(exist_ok=True)
    summary = replay_bag(plan, config, folder)
    assert summary["complete"] and summary["assessments"] == sum(summary["samples"].values())
    return summary["assessments"]


def measured(task: str, *args: str) -> dict:
    """Run ``task`` in a fresh interpreter: messages, seconds, peak RSS (MB)."""
    code = (
        f"import sys, time; sys.path.insert(0, {str(ROOT / 'bench')!r}); "
        "import bench_replay as b; from pathlib import Path; "
        f"start = time.perf_counter(); n = b.{task}(*map(Path, sys.argv[1:])); "
        "elapsed = time.perf_counter() - start; "
        "import json; "
        "print(json.dumps({'messages': n, 'seconds': elapsed, 'rss_mb': b.peak_rss_mb()}))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, *args], check=True, capture_output=True, text=True
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


class Stopwatch:
    """Exclusive time (s) and calls of wrapped callables by label: a wrapped call's time less
    that of the wrapped calls it makes."""

    def __init__(self):
        self.seconds, self.calls, self._stack, self._undo = {}, {}, [], []

    def _start(self, label: str) -> float:
        self._stack.append(label)
        return time.perf_counter()

    def _stop(self, started: float) -> None:
        elapsed = time.perf_counter() - started
        label = self._stack.pop()
        self.seconds[label] += elapsed
        self.calls[label] += 1
        if self._stack:
            self.seconds[self._stack[-1]] -= elapsed

    def _register(self, owner, name: str, label: str, timed) -> None:
        self.seconds.setdefault(label, 0.0)
        self.calls.setdefault(label, 0)
        self._undo.append((owner, name, getattr(owner, name)))
        setattr(owner, name, timed)

    def wrap(self, owner, name: str, label: str) -> None:
        original, start, stop = getattr(owner, name), self._start, self._stop

        @functools.wraps(original)
        def timed(*args, **kwargs):
            started = start(label)
            try:
                return original(*args, **kwargs)
            finally:
                stop(started)

        self._register(owner, name, label, timed)

    def wrap_iterator(self, owner, name: str, label: str) -> None:
        """Time spent producing the items of the iterator that ``owner.name(...)`` returns."""
        original, start, stop = getattr(owner, name), self._start, self._stop

        def timed(*args, **kwargs):
            iterator = iter(original(*args, **kwargs))
            while True:
                started = start(label)
                try:
                    item = next(iterator)
                except StopIteration:
                    return
                finally:
                    stop(started)
                yield item

        self._register(owner, name, label, timed)

    def restore(self) -> None:
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)

    def overhead_s(self, calls: int = 20000) -> float:
        """Cost (s) of one wrapped call beyond the call itself."""
        holder = type("Holder", (), {"nothing": staticmethod(lambda: None)})
        start = time.perf_counter()
        for _ in range(calls):
            holder.nothing()
        bare = time.perf_counter() - start
        self.wrap(holder, "nothing", "overhead")
        start = time.perf_counter()
        for _ in range(calls):
            holder.nothing()
        wrapped = time.perf_counter() - start
        self.restore()
        del self.seconds["overhead"], self.calls["overhead"]
        self._undo.clear()
        return (wrapped - bare) / calls


STAGES = (  # label, owner path, attribute, description (exclusive time)
    (
        "read",
        "replay",
        "iter_sample_batches",
        "read: iter_sample_batches (decode, log-time merge)",
    ),
    ("feed", "replay._Replay", "feed", "replay: stamps, scale factors, diagnostics ticks"),
    ("ingest", "monitor.Monitor", "_ingest", "monitor: ingest (validate per input, clock)"),
    ("due", "monitor.Monitor", "_due", "monitor: rate limit"),
    ("assess", "monitor.Monitor", "_assess", "monitor: snapshot, status latch, columns"),
    (
        "nominal",
        "monitor",
        "analyse_batch",
        "model: analyse_batch (nominal, coupled, secular solver)",
    ),
    ("risk", "monitor", "unstable_share", "model: unstable_share (risk, 256 draws, eq. 14)"),
    (
        "publish",
        "replay._Replay",
        "_publish",
        "replay: output topics (output_columns, CDR payloads)",
    ),
    ("write", "ResultsWriter", "write_rows", "bag writer: message records in bulk (write_rows)"),
    ("flush", "ResultsWriter", "_flush_chunk", "bag writer: chunk sort, compression, indexes"),
    ("table", "replay", "format_rows", "replay: CSV rows (vectorised formatting)"),
    ("record", "replay._Replay", "_record", "replay: episodes, validation, bookkeeping"),
    (
        "diagnostics",
        "replay",
        "diagnostic_array",
        "replay: 1 Hz diagnostics contents (encoded in write_rows)",
    ),
)


def breakdown(bag: Path, params: Path, out: Path) -> None:
    """Where the replay's time goes (us per input sample), exclusive times of the stages."""
    from squeal_ros.bag import ResultsWriter
    from squeal_ros.monitor import monitor
    from squeal_ros.offline import replay, validation

    owners = {
        "replay": replay,
        "monitor": monitor,
        "validation": validation,
        "ResultsWriter": ResultsWriter,
    }
    watch = Stopwatch()
    overhead = watch.overhead_s()
    for label, path, attribute, _description in STAGES:
        head, *rest = path.split(".")
        owner = functools.reduce(getattr, rest, owners[head])
        (watch.wrap_iterator if label == "read" else watch.wrap)(owner, attribute, label)
    start = time.perf_counter()
    try:
        samples = full_replay(bag, params, out)
    finally:
        watch.restore()
    total = time.perf_counter() - start
    calls = sum(watch.calls.values())
    print(
        f"\n3. where the time goes: {samples:,} input samples in {total:.1f} s = "
        f"{1e6 * total / samples:.1f} us per sample;"
        f" exclusive times, {calls / samples:.1f} wrapped calls per sample at "
        f"{1e6 * overhead:.2f} us each (included)"
    )
    for label, _path, _attribute, description in STAGES:
        seconds = watch.seconds[label]
        print(
            f"   {description:<56} {1e6 * seconds / samples:8.2f} us/sample {seconds / total:6.1%}"
        )
    rest = total - sum(watch.seconds.values())
    print(
        f"   {'open, plan, summary, close, rename':<56} {1e6 * rest / samples:8.2f} us/sample "
        f"{rest / total:6.1%}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds", type=float, default=1000.0, help="long bag (s of recording; default 1000)"
    )
    parser.add_argument(
        "--short",
        type=float,
        default=100.0,
        help="short bag for the memory comparison (default 100)",
    )
    parser.add_argument(
        "--breakdown",
        type=float,
        default=60.0,
        help="bag length for the per-stage breakdown (default 60)",
    )
    parser.add_argument(
        "--runs",
        type=int,
        default=3,
        help="bare-loop runs per bag, the fastest counts (default 3; one replay)",
    )
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(
        f"machine: {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}, numpy {np.__version__},"
        f" load average {os.getloadavg()[0]:.2f}, one core"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        params = tmp / "params.yaml"
        params.write_text(PARAMS)
        bags = {}
        for seconds in (args.short, args.seconds, args.breakdown):
            bag = tmp / f"bag{seconds:g}s"
            if bag not in bags.values():
                count = make_bag(bag, seconds)
                bags[seconds] = bag
                print(
                    f"bag {seconds:g} s: {count:,} messages, "
                    f"{sum(f.stat().st_size for f in bag.iterdir()) / 1e6:.1f} MB"
                )
        results = {}
        for seconds in (args.short, args.seconds):
            bare = min(
                (measured("bare_loop", str(bags[seconds])) for _ in range(args.runs)),
                key=lambda run: run["seconds"],
            )
            replay = measured(
                "full_replay", str(bags[seconds]), str(params), str(tmp / f"out{seconds:g}")
            )
            results[seconds] = bare, replay
        print("\n1./2. rates and memory (fresh process each)")
        for seconds, (bare, replay) in results.items():
            bare_rate, replay_rate = (
                bare["messages"] / bare["seconds"],
                replay["messages"] / replay["seconds"],
            )
            print(
                f"   {seconds:6g} s bag: bare loop {bare_rate:10,.0f} msgs/s "
                f"({bare['rss_mb']:6.1f} MB peak RSS); "
                f"full replay {replay_rate:8,.0f} msgs/s ({replay['rss_mb']:6.1f} MB peak RSS); "
                f"ratio {replay_rate / bare_rate:.4f}"
            )
        breakdown(bags[args.breakdown], params, tmp / "breakdown")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
