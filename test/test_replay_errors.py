"""squeal-ros replay on damaged bags (exit 3, partial outputs) and bad usage (exit 2, one line,
nothing written)."""

import errno
import io
import json
import os
import random
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from mcap_ros2._cdr import CdrWriter, EncapsulationKind
from test_replay import (
    F64,
    FAST,
    FLOAT_INPUTS,
    STEP,
    T0,
    N,
    V,
    alpha_at,
    csv_rows,
    curve_bag,
    params_file,
    run,
)

from squeal_ros import cli
from squeal_ros.bag import ResultsWriter, Rosbag2Writer
from squeal_ros.bag.atomic import AtomicFile
from squeal_ros.bag.messages import encode, schema_text

OUTPUTS = ("results.mcap", "assessments.csv", "summary.json")


def float_messages(ticks, first=0):
    """(topic, log time, value) of three Float64 inputs per 0.1 s tick."""
    messages = []
    for k in range(first, first + ticks):
        t = T0 + k * STEP
        messages += [
            ("/angle_of_attack", t, alpha_at(k)),
            ("/speed", t + 1, V),
            ("/load", t + 2, N),
        ]
    return messages


def float_bag(path, ticks=200):
    with ResultsWriter(path, chunk_size=2048) as writer:  # zstd, chunk CRCs: many small chunks
        for topic in ("/angle_of_attack", "/speed", "/load"):
            writer.add_topic(topic, F64)
        for topic, t, value in float_messages(ticks):
            writer.write(topic, t, value)
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An undamaged bare .mcap bag, its parameter file and the CSV rows of its full replay."""
    folder = tmp_path_factory.mktemp("damage")
    bag = float_bag(folder / "good.mcap")
    config = params_file(folder / "p.yaml", **FLOAT_INPUTS, **FAST)
    assert run([bag, "--params-file", config, "--output-dir", folder, "--quiet"]) == 0
    return bag, config, csv_rows(folder / "good.assessments.csv")


def replay_damaged(path, config, out, capsys):
    """Replay a damaged bag: exit code 3, a warning, and every output written; (summary, CSV
    rows)."""
    assert run([path, "--params-file", config, "--output-dir", out, "--quiet"]) == 3
    assert "is incomplete" in capsys.readouterr().err
    stem = path.stem if path.suffix == ".mcap" else path.name
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(stem + ".")) == sorted(
        f"{stem}.{s}" for s in OUTPUTS
    )
    summary = json.loads((out / f"{stem}.summary.json").read_text())
    assert summary["complete"] is False and summary["error"] and "\n" not in summary["error"]
    with open(out / f"{stem}.results.mcap", "rb") as f:  # still a whole, readable results bag
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) >= 0
    return summary, csv_rows(out / f"{stem}.assessments.csv")


@pytest.mark.parametrize("fraction", [0.0001, 0.3, 0.6, 0.95])
def test_truncated_bags_are_replayed_up_to_the_cut(reference, tmp_path, capsys, fraction):
    bag, config, full = reference
    raw = bag.read_bytes()
    damaged = tmp_path / "cut.mcap"
    damaged.write_bytes(raw[: max(20, int(fraction * len(raw)))])
    summary, rows = replay_damaged(damaged, config, tmp_path / "out", capsys)
    assert (
        rows[0] == full[0] and rows == full[: len(rows)]
    )  # header, then a prefix of the full replay
    assert (
        summary["assessments"] == len(rows) - 1 <= len(full) - 1
    )  # a cut in the summary section loses no message
    assert "truncated" in summary["error"] or "no readable message" in summary["error"]
    assert (summary["assessments"] == 0) == (
        fraction < 0.01
    )  # a cut in the file header: nothing readable


def test_garbage_bytes_in_the_middle(reference, tmp_path, capsys):
    bag, config, full = reference
    raw = bytearray(bag.read_bytes())
    with open(bag, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    middle = (
        chunks[len(chunks) // 2].chunk_start_offset + 100
    )  # inside the compressed records of a middle chunk
    raw[middle : middle + 64] = random.Random(1).randbytes(64)
    damaged = tmp_path / "garbage.mcap"
    damaged.write_bytes(raw)
    summary, rows = replay_damaged(damaged, config, tmp_path / "out", capsys)
    assert 50 < summary["assessments"] < len(full) - 1 and rows == full[: len(rows)]


def test_garbage_from_the_first_byte_of_a_rosbag2_bag(reference, tmp_path, capsys):
    """A rosbag2 directory whose .mcap is garbage throughout is a damaged bag (a bare file that is
    no MCAP is bad usage)."""
    bag, config, _ = reference
    damaged = tmp_path / "run"
    damaged.mkdir()
    (damaged / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n"
        "  storage_identifier: mcap\n"
        "  relative_file_paths: [run_0.mcap]\n"
    )
    (damaged / "run_0.mcap").write_bytes(random.Random(2).randbytes(len(bag.read_bytes())))
    summary, rows = replay_damaged(damaged, config, tmp_path / "out", capsys)
    assert "not an MCAP file" in summary["error"] and "damaged" in summary["error"]
    assert summary["assessments"] == 0 and rows == [rows[0]]  # the header only


def split_bag(path, alpha_schema, alpha_encoding):
    """A rosbag2 directory split in two files: ticks 0-99 sound, ticks 100-199 with the given alpha
    channel."""
    path.mkdir()
    with ResultsWriter(path / "split_0.mcap") as writer:
        for topic in ("/angle_of_attack", "/speed", "/load"):
            writer.add_topic(topic, F64)
        for topic, t, value in float_messages(100):
            writer.write(topic, t, value)
    with open(path / "split_1.mcap", "wb") as f:
        writer = McapWriter(f, chunk_size=2048)
        writer.start("ros2", "test")
        good = writer.register_schema(F64, "ros2msg", schema_text(F64).encode())
        wrong = writer.register_schema(F64, "ros2msg", alpha_schema.encode())
        channels = {
            "/angle_of_attack": writer.register_channel("/angle_of_attack", alpha_encoding, wrong),
            "/speed": writer.register_channel("/speed", "cdr", good),
            "/load": writer.register_channel("/load", "cdr", good),
        }
        for topic, t, value in float_messages(100, first=100):
            writer.add_message(channels[topic], t, encode(F64, value), t)
        writer.finish()
    (path / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "version": 9,
                    "storage_identifier": "mcap",
                    "relative_file_paths": ["split_0.mcap", "split_1.mcap"],
                }
            }
        )
    )
    return path


@pytest.mark.parametrize(
    "schema, encoding, reason",
    [
        ("float32 data\n", "cdr", "wrong schema"),  # declares Float64, holds a float32
        (schema_text(F64), "json", "'json'"),
    ],
)
def test_wrong_schema_or_unknown_encoding_in_a_split_bag(
    reference, tmp_path, capsys, schema, encoding, reason
):
    _bag, config, full = reference
    damaged = split_bag(tmp_path / "split", schema, encoding)
    out = tmp_path / "out"
    summary, rows = replay_damaged(damaged, config, out, capsys)
    assert reason in summary["error"]
    assert (
        rows == full[: len(rows)] and summary["assessments"] >= 300
    )  # the whole sound first file


# -- bad usage: exit code 2, one line on stderr, nothing written ----------------------------


def usage_error(argv, capsys, out=None):
    assert run(argv) == 2
    captured = capsys.readouterr()
    assert (
        captured.out == ""
        and captured.err.startswith("squeal-ros: error: ")
        and captured.err.count("\n") == 1
    )
    if out is not None:
        assert not out.exists() or not any(out.iterdir())
    return captured.err


def test_a_missing_topic_lists_the_topics_and_types_of_the_bag(tmp_path, capsys):
    bag = float_bag(tmp_path / "floats.mcap", ticks=5)
    message = usage_error(
        [bag, "--output-dir", tmp_path / "out"], capsys, tmp_path / "out"
    )  # default inputs: odom, wheel_load
    assert "input 'speed'" in message and "/odom" in message
    assert (
        "/angle_of_attack [std_msgs/msg/Float64], /speed [std_msgs/msg/Float64], "
        "/load [std_msgs/msg/Float64]" in message
    )


def test_every_bag_is_checked_before_any_is_replayed(reference, tmp_path, capsys):
    bag, _config, _full = reference
    usage_error(
        [bag, bag.parent / "absent.mcap", "--output-dir", tmp_path / "out"],
        capsys,
        tmp_path / "out",
    )


def test_type_errors(tmp_path, capsys):
    bag = curve_bag(tmp_path / "curve", ticks=5)
    unsupported = params_file(tmp_path / "u.yaml", inputs__alpha__type="std_msgs/msg/Bool")
    message = usage_error(
        [bag, "--params-file", unsupported, "--output-dir", tmp_path / "out"], capsys
    )
    assert (
        "inputs.alpha.type = 'std_msgs/msg/Bool' is not supported" in message
        and "nav_msgs/msg/Odometry" in message
    )
    mismatch = params_file(
        tmp_path / "m.yaml",
        inputs__speed__type="geometry_msgs/msg/TwistStamped",
        inputs__speed__field="twist.linear.x",
    )
    message = usage_error(
        [bag, "--params-file", mismatch, "--output-dir", tmp_path / "out"], capsys
    )
    assert (
        "topic /odom has type nav_msgs/msg/Odometry in the bag, not geometry_msgs/msg/TwistStamped"
        in message
    )
    field = params_file(tmp_path / "f.yaml", inputs__load__field="wrench.force.w")
    assert "valid fields" in usage_error(
        [bag, "--params-file", field, "--output-dir", tmp_path / "out"], capsys
    )


def test_an_ambiguous_topic_lists_the_candidates(tmp_path, capsys):
    bag = tmp_path / "two.mcap"
    with ResultsWriter(bag) as writer:
        for topic in ("/a/angle_of_attack", "/b/angle_of_attack"):
            writer.add_topic(topic, F64)
            writer.write(topic, T0, 0.01)
    message = usage_error([bag, "--output-dir", tmp_path / "out"], capsys)
    assert "/a/angle_of_attack, /b/angle_of_attack" in message


def test_empty_missing_and_unreadable_bags(tmp_path, capsys):
    with Rosbag2Writer(tmp_path / "empty") as writer:
        writer.add_topic("/angle_of_attack", F64)
    assert "holds no messages" in usage_error([tmp_path / "empty"], capsys)
    assert "not found" in usage_error([tmp_path / "nope"], capsys)
    (tmp_path / "text.mcap").write_text("not a bag at all")
    assert "not an MCAP file" in usage_error([tmp_path / "text.mcap"], capsys)
    (tmp_path / "bad.yaml").write_text("/**: {ros__parameters: {risk: {samples: -1}}}")
    assert "risk.samples" in usage_error(
        [tmp_path / "text.mcap", "--params-file", tmp_path / "bad.yaml"], capsys
    )


def test_outputs_never_overwrite_an_input(tmp_path, capsys, monkeypatch):
    bag = curve_bag(tmp_path / "run", ticks=5)
    assert "inside the input bag" in usage_error([bag, "--output-dir", bag / "results"], capsys)
    monkeypatch.chdir(bag)
    assert "inside the input bag" in usage_error(["."], capsys)
    monkeypatch.chdir(tmp_path)
    first = curve_bag(tmp_path / "x.mcap", ticks=5)
    second = curve_bag(tmp_path / "y.mcap", ticks=5).rename(
        tmp_path / "x.assessments.csv"
    )  # named as an output of x.mcap
    before = second.read_bytes()
    assert "would overwrite an input" in usage_error([first, second], capsys)
    assert second.read_bytes() == before
    (tmp_path / "other").mkdir()
    twin = curve_bag(tmp_path / "other" / "run", ticks=5)
    assert "would both write" in usage_error([bag, twin, "--output-dir", tmp_path / "out"], capsys)
    (tmp_path / "file").write_text("")
    assert "not a directory" in usage_error([bag, "--output-dir", tmp_path / "file"], capsys)


# -- bags of other writers, damage that spares the rest ---------------------------------------


def float64_payload(value, encapsulation):
    """A Float64 CDR payload: CDR_LE and CDR_BE by mcap_ros2's CDR writer, plain XCDR2 (0x0007) by
    hand."""
    if encapsulation == "XCDR2_LE":
        return b"\x00\x07\x00\x00" + struct.pack("<d", value)
    buffer = io.BytesIO()
    CdrWriter(buffer, kind=EncapsulationKind[encapsulation]).write_float64(value)
    return buffer.getvalue()


@pytest.mark.parametrize(
    "slash, encapsulation", [("", "CDR_LE"), ("/", "CDR_BE"), ("/", "XCDR2_LE")]
)
def test_bags_of_other_writers_replay_as_ours(reference, tmp_path, capsys, slash, encapsulation):
    """Topics recorded without a leading slash (as rosbag2's own test bags, topic1, AAA),
    big-endian CDR, XCDR2."""
    bag, config, full = reference
    with open(tmp_path / "other.mcap", "wb") as f:
        writer = McapWriter(f, chunk_size=2048)
        writer.start("ros2", "test")
        schema = writer.register_schema(F64, "ros2msg", schema_text(F64).encode())
        channels = {
            topic: writer.register_channel(slash + topic.lstrip("/"), "cdr", schema)
            for topic in ("/angle_of_attack", "/speed", "/load")
        }
        for topic, t, value in float_messages(200):
            writer.add_message(channels[topic], t, float64_payload(value, encapsulation), t)
        writer.finish()
    assert (
        run(
            [tmp_path / "other.mcap", "--params-file", config, "--output-dir", tmp_path, "--quiet"]
        )
        == 0
    )
    assert csv_rows(tmp_path / "other.assessments.csv") == full


def rosbag2_of(path, files):
    (path / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "version": 9,
                    "storage_identifier": "mcap",
                    "relative_file_paths": files,
                }
            }
        )
    )
    return path


@pytest.mark.parametrize(
    "content, reason",
    [(b"", "is empty (0 bytes)"), (b"\x89MCA", "truncated after 4 bytes, inside the MCAP magic")],
)
def test_an_empty_or_4_byte_file_in_a_rosbag2_bag_is_damage_and_stops_no_other_bag(
    reference, tmp_path, capsys, content, reason
):
    bag, config, full = reference
    damaged = tmp_path / "run"
    damaged.mkdir()
    (damaged / "run_0.mcap").write_bytes(bag.read_bytes())
    (damaged / "run_1.mcap").write_bytes(content)
    rosbag2_of(damaged, ["run_0.mcap", "run_1.mcap"])
    out = tmp_path / "out"
    assert run([damaged, bag, "--params-file", config, "--output-dir", out, "--quiet"]) == 3
    assert capsys.readouterr().err.count("is incomplete") == 1
    summary = json.loads((out / "run.summary.json").read_text())
    assert summary["complete"] is False
    assert summary["error"] == (
        f"{damaged / 'run_1.mcap'}: the file is damaged: {reason}; the bag's other files were read"
    )
    assert csv_rows(out / "run.assessments.csv") == full  # the sound file whole
    assert (
        csv_rows(out / "good.assessments.csv") == full
        and json.loads((out / "good.summary.json").read_text())["complete"]
    )


def test_damage_in_the_first_file_of_a_split_bag_spares_the_later_files(
    reference, tmp_path, capsys
):
    _bag, config, _full = reference
    split = tmp_path / "split"
    split.mkdir()
    for part in range(3):  # 100 ticks each
        with ResultsWriter(split / f"split_{part}.mcap", chunk_size=2048) as writer:
            for topic in ("/angle_of_attack", "/speed", "/load"):
                writer.add_topic(topic, F64)
            for topic, t, value in float_messages(100, first=100 * part):
                writer.write(topic, t, value)
    raw = (split / "split_0.mcap").read_bytes()
    (split / "split_0.mcap").write_bytes(raw[: len(raw) // 2])
    rosbag2_of(split, [f"split_{part}.mcap" for part in range(3)])
    summary, rows = replay_damaged(split, config, tmp_path / "out", capsys)
    assert (
        summary["error"].startswith(f"{split / 'split_0.mcap'}: ")
        and "truncated" in summary["error"]
    )
    assert summary["error"].endswith("; the bag's other files were read")
    assert (
        200 < summary["samples"]["alpha"] < 300
        and summary["samples"]["speed"] == summary["samples"]["load"]
    )
    later = [row for row in rows[1:] if int(row[0]) >= T0 + 100 * STEP]
    assert len(later) == 200 * 3 and later[-1][0] == str(
        T0 + 299 * STEP + 2
    )  # files 1 and 2 whole, to the last tick


def test_our_own_results_bags_are_skipped_saying_so_once(reference, tmp_path, capsys):
    bag, config, full = reference
    folder = tmp_path / "runs"
    folder.mkdir()
    (folder / "a.mcap").write_bytes(bag.read_bytes())
    argv = [
        *sorted(folder.glob("*.mcap")),
        "--params-file",
        config,
        "--output-dir",
        folder,
        "--quiet",
    ]
    assert run(argv) == 0 and capsys.readouterr().err == ""
    again = [
        *sorted(folder.glob("*.mcap")),
        *argv[-5:],
    ]  # replay *.mcap again: a.mcap, a.results.mcap
    assert run(again) == 0
    assert capsys.readouterr().err == (
        "squeal-ros: skipping 1 results bag of an earlier replay (*.results.mcap): "
        f"{folder / 'a.results.mcap'}\n"
    )
    assert csv_rows(folder / "a.assessments.csv") == full
    assert "every BAG given is a results bag" in usage_error([folder / "a.results.mcap"], capsys)


# -- usage errors that used to hang or print a traceback ----------------------------------------


def squeal_ros_process(*argv, **options):
    """``python -m squeal_ros ...`` from this checkout, in a process of its own."""
    root = Path(__file__).resolve().parents[1]
    return subprocess.Popen(
        [sys.executable, "-m", "squeal_ros", *map(str, argv)],
        cwd=root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **options,
    )


def test_a_named_pipe_as_a_bag_is_a_usage_error_at_once(tmp_path):
    os.mkfifo(tmp_path / "pipe.mcap")
    process = squeal_ros_process(
        "replay", tmp_path / "pipe.mcap", "--output-dir", tmp_path / "out"
    )
    _out, err = process.communicate(timeout=60)  # it used to block forever opening the pipe
    assert process.returncode == 2
    assert err == (
        f"squeal-ros: error: {tmp_path / 'pipe.mcap'} is not a regular file "
        "(a named pipe, socket or device?); "
        "give a .mcap file or a rosbag2 directory\n"
    )


def test_malformed_metadata_yaml_is_one_line_naming_file_line_and_column(
    reference, tmp_path, capsys
):
    bag, config, _ = reference
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "run_0.mcap").write_bytes(bag.read_bytes())
    (run_dir / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  relative_file_paths: [run_0.mcap\n"
    )
    message = usage_error(
        [run_dir, "--params-file", config, "--output-dir", tmp_path / "out"],
        capsys,
        tmp_path / "out",
    )
    assert message.startswith(
        f"squeal-ros: error: {run_dir / 'metadata.yaml'}: line 4, column 1: not valid YAML ("
    )


# -- stopped by a signal or a full disk: nothing partial left ------------------------------------


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory):
    """Three Float64 inputs at 100 Hz for 300 s: a replay of a few seconds."""
    folder = tmp_path_factory.mktemp("long")
    ticks = 30_000
    t = T0 + 10_000_000 * np.arange(ticks, dtype=np.int64)
    with ResultsWriter(folder / "long.mcap", compression="") as writer:
        for topic in ("/angle_of_attack", "/speed", "/load"):
            writer.add_topic(topic, F64)
        writer.write_batches(
            {
                "/angle_of_attack": (t, np.where(np.arange(ticks) % 2000 < 1000, 0.005, 0.025)),
                "/speed": (t + 1, np.full(ticks, V)),
                "/load": (t + 2, np.full(ticks, N)),
            }
        )
    return folder / "long.mcap", params_file(folder / "p.yaml", **FLOAT_INPUTS, **FAST)


@pytest.mark.parametrize(
    "stop, code, line",
    [(signal.SIGINT, 130, "interrupted (Ctrl-C)"), (signal.SIGTERM, 143, "terminated (SIGTERM)")],
)
def test_a_signal_stops_the_replay_with_its_exit_code_and_leaves_nothing_partial(
    long_bag, tmp_path, stop, code, line
):
    bag, config = long_bag
    out = tmp_path / "out"
    out.mkdir()
    process = squeal_ros_process(
        "replay", bag, "--params-file", config, "--output-dir", out, "--quiet"
    )
    deadline = time.monotonic() + 60
    while not list(out.glob(".*.tmp")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)  # the replay is under way once its temporary outputs exist
    assert process.poll() is None, process.communicate()
    process.send_signal(stop)
    _out, err = process.communicate(timeout=60)
    assert process.returncode == code
    assert err == f"squeal-ros: {line}; no partial output left\n"
    assert list(out.iterdir()) == []  # no *.tmp, and nothing half-written under a final name


class FullDisk:
    """A file whose disk fills after ``room`` bytes (every write then raises ENOSPC)."""

    def __init__(self, file, room):
        self.file, self.room = file, room

    def write(self, data):
        if len(data) > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(data)
        return self.file.write(data)

    def __getattr__(self, name):
        return getattr(self.file, name)


@pytest.mark.parametrize(
    "suffix, what",
    [
        ("results.mcap", "results bag"),
        ("assessments.csv", "assessment table"),
        ("summary.json", "summary"),
    ],
)
def test_a_full_disk_names_the_output_and_what_was_being_written(
    reference, tmp_path, capsys, monkeypatch, suffix, what
):
    bag, config, _ = reference
    opened = AtomicFile.__init__

    def filling(self, path, kind, **options):
        opened(self, path, kind, **options)
        if kind == what:
            self.file = FullDisk(self.file, 300)

    monkeypatch.setattr(AtomicFile, "__init__", filling)
    out = tmp_path / "out"
    assert (
        cli.main(
            ["replay", str(bag), "--params-file", str(config), "--output-dir", str(out), "--quiet"]
        )
        == 1
    )
    captured = capsys.readouterr()
    assert captured.err == (
        f"squeal-ros: error: cannot write {out / ('good.' + suffix)} ({what}): "
        "No space left on device\n"
    )
    assert list(out.iterdir()) == []  # neither temporary files nor outputs


def test_an_interrupt_removes_temporary_files_not_yet_held_by_their_owner(tmp_path):
    """remove_pending takes every uncommitted temporary (a signal right after mkstemp)."""
    from squeal_ros.bag.atomic import remove_pending

    committed = AtomicFile(tmp_path / "done.csv", "assessment table")
    committed.write("a,b\n")
    committed.commit()
    AtomicFile(tmp_path / "cut.csv", "assessment table").write("a,b\n")  # owner never held it
    assert len(list(tmp_path.glob(".cut.csv.*.tmp"))) == 1
    remove_pending()
    assert sorted(path.name for path in tmp_path.iterdir()) == ["done.csv"]
