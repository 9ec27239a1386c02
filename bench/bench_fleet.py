#!/usr/bin/env python3
"""Throughput and machinery cost of ``squeal-ros fleet`` on 1 and 2 local workers (figures only).

Makes, in a temporary directory, ``--bags`` short rosbag2 curve runs (copies of 8 generated ones:
4 s runs through curves of radius 40-58 m) and a parameter file that limits the monitor to
``--rate`` assessments per second, so that replays are short and the fleet's own cost shows. Then:

1. a plain in-process loop over the bags: ``plan_bags`` + ``replay_bag``, no Dask;
2. :func:`squeal_ros.offline.fleet.iter_fleet` on a local cluster of 1, then of 2 workers, each
   started and warmed up (imports) before the clock starts; start-up time is given apart.

Prints bags/s, the speed-up of 2 workers over 1 (goal >= 1.8 on 2 cores), the per-bag overhead
of the fleet with one worker over the plain loop (goal <= 50 ms: scheduling, transfers, the
position pass and the fleet record) and the peak RSS of each worker process (ru_maxrss).

    python bench/bench_fleet.py [--bags 200] [--rate 20]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import tempfile
import time
from pathlib import Path

from distributed import Client

from squeal_ros import parameters as params
from squeal_ros.offline import fleet
from squeal_ros.offline.curve_run import CurveRun
from squeal_ros.offline.make_bag import write_run_bag
from squeal_ros.offline.replay import load_config, plan_bags, replay_bag

DISTINCT_BAGS = 8


def make_bags(folder: Path, count: int, rate_hz: float) -> Path:
    """``count`` bags in ``folder/bags`` and ``folder/params.yaml``; returns the parameter file."""
    values = params.defaults()
    config = load_config(None)
    originals = folder / "originals"
    originals.mkdir()
    for k in range(DISTINCT_BAGS):
        run = CurveRun(
            radius_m=40 + 6 * (k % 4),
            curve_length_m=10,
            transition_length_m=4,
            straight_length_m=4,
        )
        write_run_bag(
            originals / f"run{k}",
            run,
            values,
            config.wheel,
            params.contact_law(values),
            seed=k,
            check_period_s=0.5,
            max_growth_s=0.3,
        )
    for k in range(count):
        shutil.copytree(originals / f"run{k % DISTINCT_BAGS}", folder / "bags" / f"bag{k:04d}")
    parameter_file = folder / "params.yaml"
    parameter_file.write_text(f"/**:\n  ros__parameters:\n    monitor.max_rate_hz: {rate_hz}\n")
    return parameter_file


def plain_loop(bags, config, output_dir: Path) -> float:
    """Seconds for the replays one after another in this process."""
    output_dir.mkdir()
    start = time.perf_counter()
    for path in bags:
        folder, (plan,) = plan_bags([path], config, output_dir)
        replay_bag(plan, config, folder)
    return time.perf_counter() - start


def usage(dask_worker=None) -> tuple[float, float]:
    """(CPU s, peak RSS MiB) of this process so far."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    return own.ru_utime + own.ru_stime, own.ru_maxrss / 1024


def fleet_run(workers: int, paths, config, folder: Path) -> dict:
    """Start-up s, run s, client CPU s, CPU s and peak RSS MiB per worker of the fleet on
    ``workers`` local workers."""
    start = time.perf_counter()
    with fleet.start_local_cluster(workers) as cluster, Client(cluster) as client:
        warm_up = fleet.find_bags(paths[:workers], str(folder / f"warm-up-{workers}"))
        list(fleet.iter_fleet(warm_up, config, scheduler=cluster.scheduler_address))
        started = time.perf_counter() - start
        bags = fleet.find_bags(paths, str(folder / f"fleet-{workers}"))
        before, client_cpu = client.run(usage), time.process_time()
        start = time.perf_counter()
        records = list(fleet.iter_fleet(bags, config, scheduler=cluster.scheduler_address))
        elapsed, client_cpu = time.perf_counter() - start, time.process_time() - client_cpu
        after = client.run(usage)
        assert len(records) == len(bags) and all(
            record["run"]["complete"] for _bag, record, _resumed in records
        )
        return {
            "start-up": started,
            "run": elapsed,
            "client cpu": client_cpu,
            "worker cpu": [after[w][0] - before[w][0] for w in sorted(after)],
            "worker rss": [after[w][1] for w in sorted(after)],
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bags", type=int, default=200, help="number of bags (default 200)")
    parser.add_argument(
        "--rate",
        type=float,
        default=20.0,
        help="monitor.max_rate_hz in assessments/s (default 20; 0: every sample)",
    )
    args = parser.parse_args()
    load = os.getloadavg()[0]  # others' work on this machine skews the speed-up
    print(
        f"{platform.processor() or platform.machine()}, {len(os.sched_getaffinity(0))} cores, "
        f"Python {platform.python_version()}, "
        f"load average {load:.2f} at the start"
    )
    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        start = time.perf_counter()
        config = load_config(str(make_bags(folder, args.bags, args.rate)))
        paths = [str(path) for path in sorted((folder / "bags").iterdir())]
        print(
            f"{args.bags} bags of 4 s ({DISTINCT_BAGS} distinct), "
            f"monitor at {args.rate:g} assessments/s: made in {time.perf_counter() - start:.1f} s"
        )
        plain_loop(paths[:2], config, folder / "warm-up")
        loop_cpu = time.process_time()
        loop_s = plain_loop(paths, config, folder / "loop")
        loop_cpu = time.process_time() - loop_cpu
        print(
            f"plain in-process loop: {loop_s:6.2f} s, {args.bags / loop_s:6.1f} bags/s, "
            f"{1e3 * loop_s / args.bags:.1f} ms per bag ({loop_cpu:.1f} CPU s)"
        )
        runs = {}
        for workers in (1, 2):
            run = runs[workers] = fleet_run(workers, paths, config, folder)
            print(
                f"fleet, {workers} worker{'s' if workers > 1 else ' '}:     {run['run']:6.2f} s, "
                f"{args.bags / run['run']:6.1f} bags/s "
                f"(cluster start-up and warm-up {run['start-up']:.1f} s); "
                f"CPU s: client {run['client cpu']:.1f}, workers "
                f"{', '.join(f'{c:.1f}' for c in run['worker cpu'])}; "
                f"peak RSS per worker {', '.join(f'{m:.0f}' for m in run['worker rss'])} MiB"
            )
        one, two = runs[1]["run"], runs[2]["run"]
        print(f"speed-up, 2 workers over 1: {one / two:.2f}x (goal >= 1.8)")
        one_cpu = sum(runs[1]["worker cpu"]) + runs[1]["client cpu"]
        print(
            "fleet overhead per bag, 1 worker over the plain loop: "
            f"{1e3 * (one - loop_s) / args.bags:.1f} ms wall, "
            f"{1e3 * (one_cpu - loop_cpu) / args.bags:.1f} ms CPU (goal <= 50 ms)"
        )
        print(f"peak RSS of this process (client and scheduler): {usage()[1]:.0f} MiB")


if __name__ == "__main__":
    main()
