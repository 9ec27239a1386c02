"""squeal-ros fleet: local Dask clusters over short generated bags, against serial replays of the
same bags."""

import contextlib
import io
import json
import os
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")
import dask  # noqa: E402

from squeal_ros import parameters as params  # noqa: E402
from squeal_ros.cli import _Parser  # noqa: E402
from squeal_ros.offline import fleet  # noqa: E402
from squeal_ros.offline.curve_run import CurveRun  # noqa: E402
from squeal_ros.offline.make_bag import SensorSetup, write_run_bag  # noqa: E402
from squeal_ros.offline.replay import load_config, plan_bags, replay_bag  # noqa: E402
from squeal_ros.usage import EXIT_INTERRUPTED, UsageError  # noqa: E402

BAGS = 20  # generated bags, plus one truncated
PARAMS = (
    "/**:\n  ros__parameters:\n    monitor.max_rate_hz: 20.0\n"  # 20 assessments/s: fast replays
)
ORIGIN = SensorSetup()


@pytest.fixture(scope="session")
def fleet_data(tmp_path_factory, wheel, contact):
    """``root/bags``: r00..r15 and line2/r16..r19 (rosbag2, 4 s curves of radius 40-58 m),
    truncated.mcap; ``root/params.yaml``."""
    root = tmp_path_factory.mktemp("fleet")
    values = params.defaults()
    for k in range(BAGS):
        run = CurveRun(
            radius_m=40 + 6 * (k % 4),
            curve_length_m=10,
            transition_length_m=4,
            straight_length_m=4,
        )
        folder = root / "bags" / ("line2" if k >= 16 else "")
        folder.mkdir(parents=True, exist_ok=True)
        write_run_bag(
            folder / f"r{k:02d}",
            run,
            values,
            wheel,
            contact,
            seed=k,
            check_period_s=0.5,
            max_growth_s=0.3 if k % 5 == 0 else 0.05,
        )  # observed squeal in every fifth bag
    whole = (root / "bags" / "r01" / "r01_0.mcap").read_bytes()
    (root / "bags" / "truncated.mcap").write_bytes(whole[: len(whole) // 3])
    (root / "params.yaml").write_text(PARAMS)
    return root


@pytest.fixture(scope="session")
def config(fleet_data):
    return load_config(str(fleet_data / "params.yaml"))


@pytest.fixture(scope="session")
def serial(fleet_data, config):
    """Summaries of in-process replays of every bag, by absolute bag path, in ``root/serial``."""
    bags = fleet.find_bags([str(fleet_data / "bags")], str(fleet_data / "serial"))
    summaries = {}
    for bag in bags:
        folder, (plan,) = plan_bags([bag.path], config, bag.output_dir)
        folder.mkdir(parents=True, exist_ok=True)
        summaries[bag.path] = replay_bag(plan, config, folder)
    return summaries


@pytest.fixture(scope="module")
def cluster():
    with fleet.start_local_cluster(2) as local:
        yield local


def run_cli(*argv) -> int:
    parser = _Parser(prog="squeal-ros fleet")
    fleet.configure_fleet_parser(parser)
    args = parser.parse_args([str(a) for a in argv])
    return args.handler(args)


def json_lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines()]


@pytest.fixture(scope="module")
def two_workers(fleet_data):
    """The whole fleet on the default local cluster with 2 workers: (exit code, JSON lines, stderr,
    output dir)."""
    out, stdout, stderr = fleet_data / "two", io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = run_cli(
            fleet_data / "bags",
            "--params-file",
            fleet_data / "params.yaml",
            "--output-dir",
            out,
            "--workers",
            2,
            "--json",
        )
    return code, json_lines(stdout.getvalue()), stderr.getvalue(), out


def test_tables_match_serial_replays(two_workers, serial, fleet_data):
    code, lines, err, out = two_workers
    assert code == 3  # the truncated bag
    *per_bag, total = lines
    assert (
        total["bags"] == total["done"] == BAGS + 1
        and total["incomplete"] == 1
        and total["resumed"] == 0
    )
    assert sorted(line["bag"] for line in per_bag) == sorted(serial)
    truncated = str(fleet_data / "bags" / "truncated.mcap")
    assert f"{truncated} is incomplete" in err
    runs = json_lines((out / "runs.jsonl").read_text())
    episodes = json_lines((out / "episodes.jsonl").read_text())
    assert [row["bag"] for row in runs] == list(serial)  # bag order: sorted search
    for row in runs:
        expected = serial[row["bag"]]
        bag = Path(row["bag"])
        written = (
            out
            / ("line2" if bag.parent.name == "line2" else "")
            / f"{bag.name.removesuffix('.mcap')}.summary.json"
        )
        assert json.loads(written.read_text()) == expected  # the replay's own outputs, unchanged
        assert row["complete"] is expected["complete"] and row["error"] == expected["error"]
        assert row["samples"] == sum(expected["samples"].values()) and row["rejected"] == sum(
            expected["rejected"].values()
        )
        assert row["time_at_risk_fraction"] == expected["time_at_risk_fraction"]
        assert row["episodes"] == len(expected["episodes"])
        assert row["validation_f1"] == (expected["validation"] or {}).get("f1")
        assert (
            row["start_utc"] == "2026-06-01T08:00:00.002Z"
            and row["wheel"] == "wheel"
            and row["vehicle"] == bag.stem
        )
        mine = [e for e in episodes if e["bag"] == row["bag"]]
        assert [
            (
                e["start_s"],
                e["duration_s"],
                e["peak_risk"],
                e["predicted_mode"],
                e["max_growth_rate_db_s"],
            )
            for e in mine
        ] == [
            (
                e["start_s"],
                e["end_s"] - e["start_s"],
                e["peak_risk"],
                e["predicted_mode"],
                e["max_growth_rate_db_s"],
            )
            for e in expected["episodes"]
        ]
    (incomplete,) = [row for row in runs if not row["complete"]]
    assert incomplete["bag"] == truncated and "truncated" in incomplete["error"]
    assert len(episodes) > BAGS  # squeal in every curve
    for (
        episode
    ) in episodes:  # GNSS fix interpolated to the episode start: within 100 m of the origin
        assert (
            abs(episode["latitude_deg"] - ORIGIN.origin_lat_deg) < 1e-3
            and abs(episode["longitude_deg"] - ORIGIN.origin_lon_deg) < 1e-3
        )
        assert episode["x_m"] is None and episode["start_utc"].startswith("2026-06-01T08:00:0")
    assert any(row["validation_f1"] is not None for row in runs)


def test_csv_and_parquet_hold_the_same_rows(two_workers):
    out = two_workers[3]
    runs = json_lines((out / "runs.jsonl").read_text())
    csv_lines = (out / "runs.csv").read_text().splitlines()
    assert csv_lines[0] == ",".join(fleet.RUN_COLUMNS) and len(csv_lines) == len(runs) + 1
    assert not [p for p in out.rglob(".*") if p.name.endswith(".tmp")]
    pq = pytest.importorskip("pyarrow.parquet")
    assert pq.read_table(out / "runs.parquet").to_pylist() == runs
    assert pq.read_table(out / "episodes.parquet").to_pylist() == json_lines(
        (out / "episodes.jsonl").read_text()
    )


def test_results_identical_whatever_the_worker_count(two_workers, fleet_data):
    out = fleet_data / "one"
    assert (
        run_cli(
            fleet_data / "bags",
            "--params-file",
            fleet_data / "params.yaml",
            "--output-dir",
            out,
            "--workers",
            1,
            "--quiet",
        )
        == 3
    )
    two = two_workers[3]
    for table in ("runs.jsonl", "episodes.jsonl", "runs.csv", "episodes.csv"):
        assert (out / table).read_text() == (two / table).read_text()
    for summary in two.rglob("*.summary.json"):
        assert (out / summary.relative_to(two)).read_text() == summary.read_text()


def test_ctrl_c_then_resume(fleet_data, config, cluster, capsys, monkeypatch):
    out = fleet_data / "resume"
    argv = [fleet_data / "bags", "--params-file", fleet_data / "params.yaml", "--output-dir", out]
    calls = []

    def ctrl_c_at_the_fourth_bag(self, fraction):
        calls.append(fraction)
        if len(calls) == 4:
            raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(fleet.ProgressBar, "__call__", ctrl_c_at_the_fourth_bag)
        assert run_cli(*argv, "--workers", 2) == EXIT_INTERRUPTED
    assert "run the same command again to resume" in capsys.readouterr().err
    bags = fleet.find_bags([str(fleet_data / "bags")], str(out))
    finished = {
        bag.path
        for bag in bags
        if fleet.resumable_record(bag, fleet.parameters_fingerprint(config))
    }
    runs = json_lines((out / "runs.jsonl").read_text())
    assert (
        4 <= len(runs) < BAGS and {row["bag"] for row in runs if row["complete"]} == finished
    )  # tables of the finished bags
    for summary in out.rglob("*.summary.json"):  # nothing half-written under a final name
        assert json.loads(summary.read_text())["complete"] == (
            summary.name != "truncated.summary.json"
        )
    assert not [path for path in out.rglob(".*") if path.name.endswith(".tmp")]

    os.utime(bags[0].path)  # a bag newer than its outputs is replayed again
    argv += ["--scheduler", cluster.scheduler_address]
    assert run_cli(*argv, "--json") == 3
    *lines, total = json_lines(capsys.readouterr().out)
    assert {line["bag"] for line in lines if line["resumed"]} == finished - {bags[0].path}
    assert (
        total["done"] == BAGS + 1 and len(json_lines((out / "runs.jsonl").read_text())) == BAGS + 1
    )
    assert run_cli(*argv, "--quiet") == 3  # all resumed but the truncated bag, retried
    assert capsys.readouterr().out == ""
    assert run_cli(*argv, "--force", "--json") == 3
    assert not any(line.get("resumed") for line in json_lines(capsys.readouterr().out))


class DyingWorker(distributed.WorkerPlugin):
    """Test only: the worker process exits when it starts replaying a listed bag (``once``: on its
    first attempt only)."""

    def __init__(self, once: str, always: str, markers: str):
        self.once, self.always, self.markers = once, always, markers

    def transition(self, key, start, finish, **kwargs):
        if finish != "executing":
            return
        if key.startswith(f"replay-{self.always}-"):
            os._exit(1)
        marker = Path(self.markers, self.once)
        if key.startswith(f"replay-{self.once}-") and not marker.exists():
            marker.touch()
            os._exit(1)


# The fleet bounds every wait itself (start_local_cluster); the timeout only makes a regression a
# failure with a traceback well within CI's 10 minutes instead of a stuck job.
@pytest.mark.timeout(240, method="signal")
def test_a_killed_workers_bag_is_retried_then_reported(fleet_data, config, tmp_path):
    bags = fleet.find_bags(
        [str(fleet_data / "bags" / f"r{k:02d}") for k in range(4)], str(tmp_path)
    )
    with fleet.start_local_cluster(2) as local, distributed.Client(local) as client:
        client.register_plugin(DyingWorker(once="r01", always="r02", markers=str(tmp_path)))
        records = {
            bag.name: record["run"]
            for bag, record, _ in fleet.iter_fleet(bags, config, scheduler=local.scheduler_address)
        }
    assert (records["r01"]["complete"], records["r01"]["error"], (tmp_path / "r01").exists()) == (
        True,
        None,
        True,
    )  # died once, then replayed
    assert records["r02"] == {
        **records["r02"],
        "complete": False,
        "error": f"worker died {fleet.ALLOWED_FAILURES + 1} times",
    }
    assert records["r00"]["complete"] and records["r03"]["complete"]


def test_bags_waiting_with_no_worker_fail_after_the_timeout(
    fleet_data, config, tmp_path, monkeypatch
):
    monkeypatch.setattr(fleet, "NO_WORKER_TIMEOUT_S", 1)
    bags = fleet.find_bags(
        [str(fleet_data / "bags" / f"r{k:02d}") for k in range(2)], str(tmp_path)
    )
    with fleet.start_local_cluster(0) as local:  # no worker will ever run them
        # held while the cluster runs: Dask reads them when a worker goes
        lost_worker_timeout = dask.config.get("distributed.deploy.lost-worker-timeout")
        assert dask.utils.parse_timedelta(lost_worker_timeout) > 86400
        records = sorted(
            (record["run"]["bag"], record["run"]["complete"], record["run"]["error"])
            for _, record, _ in fleet.iter_fleet(bags, config, scheduler=local.scheduler_address)
        )
    assert records == [(bag.path, False, "no worker running for 1 s") for bag in bags]


def test_find_bags(tmp_path):
    bag = tmp_path / "line" / "run1"
    (bag / "sub").mkdir(parents=True)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (bag / "sub" / "inside.mcap").write_bytes(b"")  # inside a bag: not a bag
    for name in ("b.mcap", "a.mcap", "a.results.mcap", "notes.txt", ".hidden.mcap"):
        (tmp_path / "line" / name).write_bytes(b"")
    found = fleet.find_bags(
        [str(tmp_path), str(tmp_path / "line" / "a.mcap")], str(tmp_path / "out")
    )
    assert [(Path(b.path).relative_to(tmp_path).as_posix(), b.name) for b in found] == [
        ("line/a.mcap", "a"),
        ("line/b.mcap", "b"),
        ("line/run1", "run1"),
    ]
    assert {b.output_dir for b in found} == {str(tmp_path / "out" / "line")}
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "a.mcap").write_bytes(b"")
    with pytest.raises(UsageError, match="would both write"):
        fleet.find_bags(
            [str(tmp_path / "line" / "a.mcap"), str(tmp_path / "other" / "a.mcap")],
            str(tmp_path / "out"),
        )
    (tmp_path / "empty" / ".cache").mkdir(parents=True)
    (tmp_path / "empty" / ".cache" / "c.mcap").write_bytes(b"")
    with pytest.raises(UsageError, match="no bags"):
        fleet.find_bags([str(tmp_path / "empty")], str(tmp_path / "out"))
    with pytest.raises(UsageError, match="no such file"):
        fleet.find_bags([str(tmp_path / "missing")], str(tmp_path / "out"))


def test_odometry_positions(fleet_data, config):
    _folder, (plan,) = plan_bags([str(fleet_data / "bags" / "r00")], config, fleet_data / "serial")
    values = {**config.values, "position.topic": "odom", "position.type": "nav_msgs/msg/Odometry"}
    start = plan.info.start_ns * 1e-9
    positions = fleet.positions_at(
        plan.info, values, [start - 1.0, start + 1.0, start + 2.0, start + 100.0]
    )
    assert set(positions) == {"x_m", "y_m"} and positions["y_m"] == [0.0] * 4
    x = positions["x_m"]
    assert (
        x[0] < 0.1 and 4 < x[1] < x[2] < x[3] <= 36.0
    )  # metres along the 36 m track, held after the end
    assert (
        fleet.positions_at(plan.info, {**config.values, "position.topic": "nowhere"}, [start])
        == {}
    )


def test_without_dask_names_the_extra(monkeypatch, tmp_path):
    real = fleet.importlib.util.find_spec
    monkeypatch.setattr(
        fleet.importlib.util,
        "find_spec",
        lambda name: None if name == "distributed" else real(name),
    )
    with pytest.raises(UsageError, match=r"pip install 'squeal_ros\[fleet\]'"):
        run_cli(tmp_path)


def test_bad_usage_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match="not allowed with"):
        run_cli(tmp_path, "--workers", 2, "--scheduler", "tcp://127.0.0.1:1")
    with pytest.raises(UsageError, match="at least 1"):
        run_cli(tmp_path, "--workers", 0)
    (tmp_path / "empty").mkdir()
    with pytest.raises(UsageError, match="no bags"):
        run_cli(tmp_path / "empty")
