"""``squeal-ros fleet``: replay a fleet of recordings in parallel on a Dask cluster, with fleet
tables.

Each bag is one task running the replay's per-bag function
(:func:`squeal_ros.offline.replay.replay_bag`) and one pass over its position topic; the per-bag
records are gathered into ``runs`` and ``episodes`` tables. A worker that dies costs only its bag
(retried), Ctrl-C or SIGTERM keeps the finished bags, and a rerun resumes. The README's "Fleet
processing" section states the rules (bags, tables, faults, clusters).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import glob
import hashlib
import importlib.util
import io
import json
import logging
import math
import os
import signal
import sys
import time
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import yaml

from ..bag import BagCorruptError, BagInfo, iter_sample_batches
from ..bag.atomic import AtomicFile
from ..bag.messages import normalize_type
from ..monitor.outputs import text
from ..progress import ProgressBar
from ..usage import EXIT_INCOMPLETE, UsageError, exit_code_of_stop
from .replay import (
    OUTPUT_SUFFIXES,
    RESULTS,
    SUMMARY,
    ReplayConfig,
    bag_name,
    load_config,
    match_topic,
    plan_bags,
    replay_bag,
    sample_stamps_s,
)

__all__ = [
    "ALLOWED_FAILURES",
    "NO_WORKER_TIMEOUT_S",
    "EPISODE_COLUMNS",
    "RUN_COLUMNS",
    "FleetBag",
    "configure_fleet_parser",
    "dask_setup",
    "find_bags",
    "iter_fleet",
    "parameters_fingerprint",
    "positions_at",
    "process_bag",
    "resumable_record",
    "run_fleet_cli",
    "start_local_cluster",
    "write_tables",
]

ALLOWED_FAILURES = 2  # retries of a bag whose worker died, on the local cluster
NO_WORKER_TIMEOUT_S = 60  # a bag waiting this long with no worker running fails (local cluster)
NEVER = "3650 days"  # a Dask timeout that never fires within a fleet run
RECORD_SUFFIX = ".fleet.json"
# column -> type (None allowed everywhere); SI units, times UTC ISO 8601, start_s in stamp seconds
RUN_COLUMNS = {
    "bag": str,
    "vehicle": str,
    "wheel": str,
    "start_utc": str,
    "end_utc": str,
    "duration_s": float,
    "samples": int,
    "rejected": int,
    "assessments": int,
    "complete": bool,
    "error": str,
    "time_at_risk_fraction": float,
    "episodes": int,
    "validation_f1": float,
    # validation.acoustic (squeal heard in the audio): None without audio
    "acoustic_observed_episodes": int,
    "acoustic_hits": int,
    "acoustic_misses": int,
    "acoustic_false_alarms": int,
    "acoustic_f1": float,
    "acoustic_mode_agreement": float,
}
EPISODE_COLUMNS = {
    "bag": str,
    "vehicle": str,
    "wheel": str,
    "start_utc": str,
    "start_s": float,
    "duration_s": float,
    "peak_risk": float,
    "predicted_mode": str,
    "predicted_frequency_hz": float,
    "max_growth_rate_db_s": float,
    "latitude_deg": float,
    "longitude_deg": float,
    "x_m": float,
    "y_m": float,
    # the heard squeal this predicted episode was matched to (validation.acoustic matches),
    # else None
    "observed_frequency_hz": float,
    "observed_mode": str,
    "observed_mode_distance_percent": float,
}
ACOUSTIC_MATCH_COLUMNS = (
    "observed_frequency_hz",
    "observed_mode",
    "observed_mode_distance_percent",
)
# position message type -> (episode column, field path) per coordinate
POSITION_FIELDS = {
    "sensor_msgs/msg/NavSatFix": (("latitude_deg", "latitude"), ("longitude_deg", "longitude")),
    "nav_msgs/msg/Odometry": (("x_m", "pose.pose.position.x"), ("y_m", "pose.pose.position.y")),
}
POSITION_COLUMNS = tuple(
    column for fields in POSITION_FIELDS.values() for column, _field in fields
)


# -- bags ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class FleetBag:
    """One bag of the fleet: its absolute path, the folder of its outputs and their ``<name>``."""

    path: str
    output_dir: str
    name: str

    def output(self, suffix: str) -> Path:
        return Path(self.output_dir) / f"{self.name}{suffix}"


def _is_bag_directory(path: Path) -> bool:
    return (path / "metadata.yaml").is_file()


def _search(root: Path) -> Iterator[Path]:
    """Bags under the folder ``root``, sorted: rosbag2 directories (not descended into) and
    ``*.mcap`` files, without hidden entries and our own ``*.results.mcap``."""
    for folder, directories, files in os.walk(root):
        directories.sort()
        bags = [
            name
            for name in directories
            if not name.startswith(".") and _is_bag_directory(Path(folder, name))
        ]
        directories[:] = [
            name for name in directories if not name.startswith(".") and name not in bags
        ]
        files = [
            name
            for name in files
            if name.endswith(".mcap") and not name.endswith(RESULTS) and not name.startswith(".")
        ]
        yield from (Path(folder, name) for name in sorted(bags + files))


def find_bags(paths: Sequence[str], output_dir: str) -> list[FleetBag]:
    """The bags the PATHs name, each with its output folder (DIR, or DIR/<its folder relative to
    PATH> for a bag found in a folder); UsageError when a PATH has none or two bags would share
    outputs."""
    bags, seen, owners = [], set(), {}
    for given in paths:
        root = Path(os.path.abspath(given))
        if not root.exists():
            raise UsageError(f"{given}: no such file or directory")
        if root.is_file() or _is_bag_directory(root):
            found = [(root, Path(os.path.abspath(output_dir)))]
        else:
            found = [
                (bag, Path(os.path.abspath(output_dir), bag.parent.relative_to(root)))
                for bag in _search(root)
            ]
            if not found:
                raise UsageError(
                    f"{given}: no bags (rosbag2 directories or .mcap files) in this folder"
                )
        for path, folder in found:
            if path.resolve() in seen:
                continue
            seen.add(path.resolve())
            bag = FleetBag(str(path), str(folder), bag_name(path))
            target = bag.output(".*")
            if target in owners:
                raise UsageError(f"bags {owners[target]} and {bag.path} would both write {target}")
            owners[target] = bag.path
            bags.append(bag)
    return bags


def _modified_ns(path: str) -> int:
    """Last modification (ns) of a bag: its file, or the newest entry of its directory."""
    if os.path.isfile(path):
        return os.stat(path).st_mtime_ns
    with os.scandir(path) as entries:
        return max([os.stat(path).st_mtime_ns, *(entry.stat().st_mtime_ns for entry in entries)])


def parameters_fingerprint(config: ReplayConfig) -> str:
    """A digest of the parameter values: outputs of other parameters are not resumed."""
    return hashlib.sha256(
        json.dumps(config.values, sort_keys=True, default=str).encode()
    ).hexdigest()


def resumable_record(bag: FleetBag, fingerprint: str) -> dict | None:
    """The bag's stored record when its outputs are complete, newer than the bag and of these
    parameters, else None."""
    outputs = [bag.output(suffix) for suffix in (*OUTPUT_SUFFIXES, RECORD_SUFFIX)]
    try:
        record = json.loads(outputs[-1].read_text(encoding="utf-8"))
        complete = json.loads(bag.output(SUMMARY).read_text(encoding="utf-8"))["complete"]
        fresh = min(output.stat().st_mtime_ns for output in outputs) >= _modified_ns(bag.path)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return record if complete and fresh and record.get("parameters") == fingerprint else None


# -- one bag (the task) -------------------------------------------------------------------


def _utc(seconds: float | None) -> str | None:
    if seconds is None:
        return None
    return (
        datetime.fromtimestamp(seconds, timezone.utc)
        .isoformat(timespec="milliseconds")
        .replace("+00:00", "Z")
    )


def _vehicle(bag: FleetBag, values: dict) -> str:
    """``vehicle_id``, else the rosbag2 metadata's custom_data vehicle_id, else the bag's name."""
    if values["vehicle_id"]:
        return values["vehicle_id"]
    try:
        with open(Path(bag.path, "metadata.yaml"), encoding="utf-8") as file:
            custom = yaml.safe_load(file)["rosbag2_bagfile_information"].get("custom_data") or {}
        return str(custom.get("vehicle_id") or bag.name)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return bag.name


def positions_at(info: BagInfo, values: dict, stamps_s: Sequence[float]) -> dict[str, list[float]]:
    """Position columns at ``stamps_s`` (stamp seconds) from the bag's position topic, interpolated
    linearly in time and held before the first and after the last fix; {} without one.

    One streaming pass over that topic only; a damaged bag gives the positions read before the
    damage.
    """
    wanted = values["position.topic"]
    try:
        topic = match_topic(wanted, info.topics) if wanted else None
    except LookupError:
        return {}
    type_name = normalize_type(values["position.type"])
    if (
        topic is None
        or info.topics[topic].type != type_name
        or type_name not in POSITION_FIELDS
        or not len(stamps_s)
    ):
        return {}
    columns = POSITION_FIELDS[type_name]
    read = {column: ([], []) for column, _ in columns}
    try:
        for batch in iter_sample_batches(
            info, {column: (topic, type_name, field) for column, field in columns}
        ):
            stamps = sample_stamps_s(batch)
            for index, (column, _field) in enumerate(columns):
                mine = (batch.input_index == index) & np.isfinite(batch.value)
                read[column][0].append(stamps[mine])
                read[column][1].append(batch.value[mine])
    except BagCorruptError:
        pass
    positions = {}
    for column, (stamps, coordinates) in read.items():
        stamps, coordinates = np.concatenate([[], *stamps]), np.concatenate([[], *coordinates])
        if len(stamps):
            order = np.argsort(stamps, kind="stable")
            positions[column] = np.interp(stamps_s, stamps[order], coordinates[order]).tolist()
    return positions


def _identity(bag: FleetBag, values: dict) -> dict:
    return {"bag": bag.path, "vehicle": _vehicle(bag, values), "wheel": values["wheel_id"]}


def _record(bag: FleetBag, values: dict, info: BagInfo | None, summary: dict) -> dict:
    """The bag's table rows: ``{"run": row, "episodes": [rows]}`` (:data:`RUN_COLUMNS`,
    :data:`EPISODE_COLUMNS`)."""
    identity = _identity(bag, values)
    episodes = summary["episodes"]
    validation = summary["validation"] or {}
    run = {
        **identity,
        "start_utc": _utc(info.start_ns * 1e-9) if info and info.start_ns is not None else None,
        "end_utc": _utc(info.end_ns * 1e-9) if info and info.end_ns is not None else None,
        "duration_s": summary["duration_s"],
        "samples": sum(summary["samples"].values()),
        "rejected": sum(summary["rejected"].values()),
        "assessments": summary["assessments"],
        "complete": summary["complete"],
        "error": summary["error"],
        "time_at_risk_fraction": summary["time_at_risk_fraction"],
        "episodes": len(episodes),
        "validation_f1": validation.get("f1"),
        **_acoustic_run_columns(validation.get("acoustic")),
    }
    starts = [episode["start_s"] for episode in episodes]
    positions = positions_at(info, values, starts) if info else {}
    rows = [
        {
            **identity,
            "start_utc": _utc(episode["start_s"]),
            "start_s": episode["start_s"],
            "duration_s": episode["end_s"] - episode["start_s"],
            **{
                key: episode[key]
                for key in (
                    "peak_risk",
                    "predicted_mode",
                    "predicted_frequency_hz",
                    "max_growth_rate_db_s",
                )
            },
            **{
                column: positions[column][k] if column in positions else None
                for column in POSITION_COLUMNS
            },
            **_acoustic_episode_columns(validation.get("acoustic"), episode["start_s"]),
        }
        for k, episode in enumerate(episodes)
    ]
    return {"run": run, "episodes": rows}


def _acoustic_run_columns(acoustic: dict | None) -> dict:
    """The acoustic_* columns of a run from ``validation.acoustic`` (None without audio)."""
    acoustic = acoustic or {}
    observed = acoustic.get("observed_episodes")
    return {
        "acoustic_observed_episodes": None if observed is None else len(observed),
        **{
            f"acoustic_{key}": acoustic.get(key)
            for key in ("hits", "misses", "false_alarms", "f1", "mode_agreement")
        },
    }


def _acoustic_episode_columns(acoustic: dict | None, start_s: float) -> dict:
    """The heard tone of the first hit matched to the predicted episode starting at ``start_s``
    (None elsewhere)."""
    match = next(
        (m for m in (acoustic or {}).get("matches", []) if m["predicted_start_s"] == start_s), {}
    )
    return {column: match.get(column) for column in ACOUSTIC_MATCH_COLUMNS}


def _failed_record(bag: FleetBag, values: dict, error: str) -> dict:
    """The record of a bag that could not be replayed at all (nothing read)."""
    return {
        "run": {
            **dict.fromkeys(RUN_COLUMNS),
            **_identity(bag, values),
            "complete": False,
            "error": error,
        },
        "episodes": [],
    }


def _write_text(path: Path, text: str, what: str) -> None:
    with AtomicFile(path, what) as document:
        document.write(text)


def _remove_partial_outputs(bags: Sequence[FleetBag]) -> None:
    """Remove the temporary files (``.<name><suffix>.*.tmp``) that stopped workers left for
    ``bags``."""
    for bag in bags:
        for suffix in (*OUTPUT_SUFFIXES, RECORD_SUFFIX):
            for partial in Path(bag.output_dir).glob(f".{glob.escape(bag.name + suffix)}.*.tmp"):
                partial.unlink(missing_ok=True)


def process_bag(bag: FleetBag, config: ReplayConfig, fingerprint: str) -> dict:
    """The fleet's task: replay one bag (:func:`replay_bag`), then store and return its record with
    ``fingerprint``.

    A bag the replay refuses (not MCAP, empty, a topic missing) gets a record with that error.
    """
    folder = Path(bag.output_dir)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        _folder, (plan,) = plan_bags([bag.path], config, folder)
    except UsageError as error:
        record = _failed_record(bag, config.values, str(error))
    else:
        record = _record(bag, config.values, plan.info, replay_bag(plan, config, folder))
    record["parameters"] = fingerprint
    _write_text(
        bag.output(RECORD_SUFFIX), json.dumps(record, allow_nan=False) + "\n", "fleet record"
    )
    return record


# -- the fleet ----------------------------------------------------------------------------


@contextlib.contextmanager
def start_local_cluster(workers: int) -> Iterator:
    """A Dask LocalCluster on 127.0.0.1 without dashboard, ``workers`` processes of one thread, and
    the Dask settings that bound its waits, held for as long as the cluster runs.

    * A bag whose worker died is retried :data:`ALLOWED_FAILURES` times
      (``distributed.scheduler.allowed-failures``).
    * A bag waiting while no worker is running fails after :data:`NO_WORKER_TIMEOUT_S`
      (``distributed.scheduler.no-workers-timeout``; a worker restarts in 1-15 s here).
    * A nanny is never closed for a lost worker (``distributed.deploy.lost-worker-timeout``): a
      nanny restarts its own worker, but Dask's SpecCluster otherwise closes it for good when no
      worker of its name is registered 15 s after a removal, which a worker that dies again during
      its restart can be. Then the cluster runs out of workers and a bag would wait forever.
    * A worker takes one bag at a time from the scheduler's queue
      (``distributed.scheduler.worker-saturation``) in a fleet of more than two bags per worker.
    """
    import dask
    from distributed import LocalCluster

    settings = {
        "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
        "distributed.scheduler.no-workers-timeout": f"{NO_WORKER_TIMEOUT_S}s",
        "distributed.deploy.lost-worker-timeout": NEVER,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with (
        dask.config.set(settings),
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            scheduler_kwargs={
                "dashboard_address": "127.0.0.1:0"
            },  # its HTTP routes (no dashboard): any free port
            silence_logs=logging.ERROR,
            preload=[__name__],
        ) as cluster,
    ):
        yield cluster


def dask_setup(worker) -> None:
    """Dask preload hook of the local cluster's workers: Ctrl-C is for the fleet process, which
    stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def iter_fleet(
    bags: Sequence[FleetBag],
    config: ReplayConfig,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
) -> Iterator[tuple[FleetBag, dict, bool]]:
    """``(bag, record, resumed)`` per bag as it is done: resumed ones first, then the others as the
    cluster finishes them.

    The cluster is the one at ``scheduler``, else a local one of ``workers`` processes (default:
    one per core), started only when a bag needs replaying. Closing the iterator, or an exception
    such as KeyboardInterrupt while it waits, cancels the bags not done.
    """
    from distributed import Client, as_completed

    fingerprint = parameters_fingerprint(config)
    pending = []
    for bag in bags:
        record = None if force else resumable_record(bag, fingerprint)
        if record is None:
            pending.append(bag)
        else:
            yield bag, record, True
    if not pending:
        return
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            client = Client(
                stack.enter_context(start_local_cluster(workers or os.cpu_count() or 1)),
                set_as_default=False,
            )
        else:
            try:
                client = Client(scheduler, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as error:
                raise UsageError(f"--scheduler {scheduler}: cannot connect ({error})") from None
        stack.enter_context(client)
        keys = [f"replay-{bag.name}-{uuid.uuid4().hex}" for bag in pending]
        futures = client.map(
            process_bag, pending, config=config, fingerprint=fingerprint, key=keys, pure=False
        )
        stack.callback(lambda: client.cancel([future for future in futures if not future.done()]))
        bag_of = dict(zip(keys, pending))
        # results are fetched as soon as they are done: a worker that dies later loses none
        for future, result in as_completed(
            futures, loop=client.loop, with_results=True, raise_errors=False
        ):
            bag = bag_of[future.key]
            yield (
                bag,
                result
                if isinstance(result, dict)
                else _failed_record(bag, config.values, _failure(result)),
                False,
            )
            future.release()


def _failure(outcome) -> str:
    """Why a task gave no record: its workers died, no worker was left to run it, it raised, or
    the cluster cancelled it.

    ``outcome`` is as_completed's (type, exception, traceback) of a failed task, or the
    CancelledError.
    """
    from distributed import KilledWorker
    from distributed.scheduler import NoWorkerError

    if not isinstance(outcome, tuple):
        return f"task cancelled by the cluster ({outcome})"
    error = outcome[1]
    if isinstance(error, KilledWorker):
        return f"worker died {error.allowed_failures + 1} times"
    if isinstance(error, NoWorkerError):
        return f"no worker running for {error.timeout:g} s"
    return f"{type(error).__name__}: {error}"


# -- tables -------------------------------------------------------------------------------


def _csv_text(rows: list[dict], columns: dict) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([text(row[column]) for column in columns] for row in rows)
    return buffer.getvalue()


def _jsonl_text(rows: list[dict], columns: dict) -> str:
    return "".join(
        json.dumps({column: row[column] for column in columns}, allow_nan=False) + "\n"
        for row in rows
    )


def _write_parquet(path: Path, rows: list[dict], columns: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = {str: pa.string(), float: pa.float64(), int: pa.int64(), bool: pa.bool_()}
    schema = pa.schema([(column, types[kind]) for column, kind in columns.items()])
    table = pa.Table.from_pylist(
        [{column: row[column] for column in columns} for row in rows], schema=schema
    )
    with AtomicFile(path, f"{path.stem} table", binary=True) as document:
        pq.write_table(table, document.file)


def write_tables(records: Sequence[dict], output_dir: str) -> list[Path]:
    """The ``runs`` and ``episodes`` tables of ``records`` in ``output_dir`` (CSV, JSON Lines,
    Parquet with pyarrow), each atomically.

    Without pyarrow, a Parquet table left by an earlier run is removed (it would disagree with the
    others).
    """
    parquet = importlib.util.find_spec("pyarrow") is not None
    written = []
    for name, columns in (("runs", RUN_COLUMNS), ("episodes", EPISODE_COLUMNS)):
        rows = (
            [record["run"] for record in records]
            if name == "runs"
            else [row for record in records for row in record["episodes"]]
        )
        base = Path(output_dir, name)
        for suffix, render in ((".csv", _csv_text), (".jsonl", _jsonl_text)):
            _write_text(base.with_suffix(suffix), render(rows, columns), f"{name} table")
            written.append(base.with_suffix(suffix))
        if parquet:
            _write_parquet(base.with_suffix(".parquet"), rows, columns)
            written.append(base.with_suffix(".parquet"))
        else:
            base.with_suffix(".parquet").unlink(missing_ok=True)
    return written


# -- command line -------------------------------------------------------------------------


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def configure_fleet_parser(parser) -> None:
    """Arguments of ``squeal-ros fleet`` on an argparse parser (sets ``handler``)."""
    parser.add_argument(
        "paths",
        nargs="+",
        metavar="PATH",
        help="bag (rosbag2 directory or .mcap file) or folder searched for bags",
    )
    parser.add_argument(
        "--params-file",
        metavar="FILE",
        help="ROS parameter YAML of the node (inputs, validation, position, ids)",
    )
    parser.add_argument(
        "--output-dir",
        metavar="DIR",
        default=".",
        help="folder for the per-bag outputs and the fleet tables (default: .)",
    )
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="local worker processes (default: one per core)",
    )
    cluster.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="existing Dask scheduler, e.g. tcp://host:8786, instead of local workers",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="one JSON line per bag as it completes, then one for the fleet",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no closing line")
    parser.add_argument(
        "--force", action="store_true", help="replay every bag, also those with complete outputs"
    )
    parser.set_defaults(handler=run_fleet_cli)


def _fleet_total(
    records: Sequence[dict],
    bags: int,
    resumed: int,
    elapsed_s: float,
    interrupted: bool,
    tables: list[Path],
) -> dict:
    complete = sum(bool(record["run"]["complete"]) for record in records)
    episodes = [row for record in records for row in record["episodes"]]
    return {
        "bags": bags,
        "done": len(records),
        "complete": complete,
        "incomplete": len(records) - complete,
        "resumed": resumed,
        "episodes": len(episodes),
        "duration_s": math.fsum(record["run"]["duration_s"] or 0.0 for record in records),
        "time_at_risk_s": math.fsum(row["duration_s"] for row in episodes),
        "elapsed_s": elapsed_s,
        "interrupted": interrupted,
        "tables": [str(path) for path in tables],
    }


def run_fleet_cli(args) -> int:
    """``squeal-ros fleet``: 0 when every bag is complete, 3 when one is not, 130 on Ctrl-C, 143 on
    SIGTERM; UsageError otherwise."""
    if importlib.util.find_spec("distributed") is None:
        raise UsageError("fleet needs Dask: pip install 'squeal_ros[fleet]'")
    config = load_config(args.params_file)
    bags = find_bags(args.paths, args.output_dir)
    Path(args.output_dir).mkdir(parents=True, exist_ok=True)
    records: dict[FleetBag, dict] = {}
    resumed, stop, started = 0, None, time.perf_counter()
    bar = ProgressBar(f"fleet of {len(bags)} bags", enabled=not args.quiet)
    try:
        with contextlib.closing(
            iter_fleet(bags, config, args.scheduler, args.workers, args.force)
        ) as finished:
            for bag, record, was_resumed in finished:
                records[bag] = record
                resumed += was_resumed
                if args.json:
                    print(
                        json.dumps({**record["run"], "resumed": was_resumed}, allow_nan=False),
                        flush=True,
                    )
                bar(len(records) / len(bags))
    except (
        KeyboardInterrupt
    ) as signalled:  # Ctrl-C or SIGTERM: the tables of the finished bags are still written
        stop = signalled
    finally:
        bar.close()
    interrupted = stop is not None
    if interrupted:
        _remove_partial_outputs([bag for bag in bags if bag not in records])
    fingerprint = parameters_fingerprint(config)
    done = [
        record
        for record in (records.get(bag) or resumable_record(bag, fingerprint) for bag in bags)
        if record
    ]
    tables = write_tables(done, args.output_dir)
    total = _fleet_total(
        done, len(bags), resumed, time.perf_counter() - started, interrupted, tables
    )
    for record in done:
        if not record["run"]["complete"]:
            print(
                f"squeal-ros: warning: {record['run']['bag']} is incomplete: "
                f"{record['run']['error']}",
                file=sys.stderr,
            )
    if args.json:
        print(json.dumps(total, allow_nan=False), flush=True)
    elif not args.quiet:
        print(
            f"fleet: {total['done']} of {len(bags)} bags done ({total['resumed']} resumed), "
            f"{total['complete']} complete, {total['incomplete']} incomplete; "
            f"{total['episodes']} episodes, {total['time_at_risk_s']:.1f} s at risk "
            f"in {total['duration_s']:.1f} s recorded; "
            f"tables {Path(args.output_dir, '{runs,episodes}')}.*",
            flush=True,
        )
    if interrupted:
        print(
            f"squeal-ros: interrupted after {total['done']} of {len(bags)} bags; "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return exit_code_of_stop(stop)
    return EXIT_INCOMPLETE if total["incomplete"] else 0
