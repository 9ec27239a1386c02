"""squeal_ros.bag.writer, checked with the official mcap reader (CRC-validating stream reader,
indexed reader, summary) and mcap_ros2 decoding."""

import os
import struct
import zlib

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer, Message, MessageIndex
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from squeal_ros.bag import (
    SUPPORTED_OUTPUT_TYPES,
    BagError,
    ResultsWriter,
    Rosbag2Writer,
    iter_samples,
    open_bag,
)
from squeal_ros.bag.messages import encode, schema_text

F64 = "std_msgs/msg/Float64"
T0 = 1_700_000_000_000_000_000
HOSTILE = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def decoded(path, log_time_order=True):
    """[(topic, log_time, publish_time, ros_msg)] via mcap + mcap_ros2, CRCs validated."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        return [
            (c.topic, m.log_time, m.publish_time, d)
            for _s, c, m, d in reader.iter_decoded_messages(log_time_order=log_time_order)
        ]


def records(path):
    with open(path, "rb") as f:
        return list(StreamReader(f, validate_crcs=True, emit_chunks=True).records)


def check_summary_crc(path):
    raw = open(path, "rb").read()
    footer = raw[-8 - 29 : -8]
    assert footer[0] == 0x02
    start, _offsets, crc = struct.unpack("<QQI", footer[9:])
    assert crc != 0 and zlib.crc32(raw[start : len(raw) - 8 - 4]) == crc


def sample_messages():
    return {
        F64: 2.5,
        "std_msgs/msg/Float32": {"data": 0.5},
        "std_msgs/msg/Bool": True,
        "std_msgs/msg/String": "squeal ✓",
        "std_msgs/msg/Float64MultiArray": {
            "layout": {"dim": [{"label": "band", "size": 3, "stride": 3}], "data_offset": 0},
            "data": [1.0, 2.0, 3.0],
        },
        "diagnostic_msgs/msg/DiagnosticArray": {
            "header": {"stamp": {"sec": 5, "nanosec": 6}, "frame_id": "bogie"},
            "status": [
                {
                    "level": 2,
                    "name": "squeal",
                    "message": "curve",
                    "hardware_id": "hw",
                    "values": [{"key": "dB", "value": "93.1"}],
                }
            ],
        },
        "geometry_msgs/msg/Vector3Stamped": {
            "header": {"stamp": T0, "frame_id": "imu"},
            "vector": {"z": 9.81},
        },
        "geometry_msgs/msg/TwistStamped": {
            "header": {"frame_id": "b"},
            "twist": {"linear": {"x": 12.0}},
        },
        "geometry_msgs/msg/WrenchStamped": {"wrench": {"force": {"y": -3.0}}},
        "nav_msgs/msg/Odometry": {
            "child_frame_id": "base",
            "twist": {"twist": {"angular": {"z": 0.1}}},
        },
        "sensor_msgs/msg/NavSatFix": {"latitude": 47.4, "longitude": 8.5, "altitude": 410.0},
        "std_msgs/msg/Float32MultiArray": {
            "data": np.array([0.25, -0.5], np.float32)
        },  # microphone audio
        "std_msgs/msg/Int16MultiArray": {"data": np.array([-32768, 7, 32767], np.int16)},
    }


def as_dict(ros_msg):
    if hasattr(ros_msg, "__slots__"):
        return {k: as_dict(getattr(ros_msg, k)) for k in ros_msg.__slots__}
    if isinstance(ros_msg, list):
        return [as_dict(x) for x in ros_msg]
    return ros_msg


def test_every_output_type_round_trips_through_mcap_ros2(tmp_path):
    path = tmp_path / "out.mcap"
    msgs = sample_messages()
    assert set(msgs) == set(SUPPORTED_OUTPUT_TYPES)
    with ResultsWriter(path) as w:
        for k, (type_name, msg) in enumerate(msgs.items()):
            w.add_topic(f"/t{k}", type_name)
            w.write(f"/t{k}", T0 + k, msg, publish_time_ns=T0 - k)
    got = decoded(path)
    assert [(t, lt, pt) for t, lt, pt, _ in got] == [
        (f"/t{k}", T0 + k, T0 - k) for k in range(len(msgs))
    ]
    d = {t: as_dict(m) for t, _, _, m in got}
    assert d["/t0"]["data"] == 2.5 and d["/t2"]["data"] is True and d["/t3"]["data"] == "squeal ✓"
    assert d["/t4"]["layout"]["dim"][0] == {"label": "band", "size": 3, "stride": 3} and d["/t4"][
        "data"
    ] == [1.0, 2.0, 3.0]
    status = d["/t5"]["status"][0]
    assert (status["level"], status["name"], status["values"]) == (
        2,
        "squeal",
        [{"key": "dB", "value": "93.1"}],
    )
    assert (
        d["/t6"]["header"]["stamp"] == {"sec": T0 // 10**9, "nanosec": 0}
        and d["/t6"]["vector"]["z"] == 9.81
    )
    assert (
        d["/t9"]["pose"]["pose"]["orientation"]["w"] == 1.0
        and d["/t9"]["twist"]["twist"]["angular"]["z"] == 0.1
    )
    assert d["/t10"]["status"]["status"] == -2 and d["/t10"]["latitude"] == 47.4
    assert list(d["/t11"]["data"]) == [0.25, -0.5] and list(d["/t12"]["data"]) == [
        -32768,
        7,
        32767,
    ]


def test_file_structure_is_conformant(tmp_path):
    path = tmp_path / "out.mcap"
    with ResultsWriter(path, chunk_size=2000) as w:
        w.add_topic("/a", F64)
        w.add_topic("/s", "std_msgs/msg/String")
        w.add_topic("/never", "diagnostic_msgs/msg/DiagnosticArray")
        for i in range(500):
            w.write("/a", T0 + i, float(i))
            if i % 50 == 0:
                w.write("/s", T0 + i, f"at {i}")
    recs = records(path)  # validates the chunk CRCs and the data section CRC
    assert isinstance(recs[-1], Footer) and any(
        isinstance(r, DataEnd) and r.data_section_crc for r in recs
    )
    chunks = [r for r in recs if isinstance(r, Chunk)]
    assert len(chunks) > 5 and all(c.compression == "zstd" and c.uncompressed_crc for c in chunks)
    assert any(isinstance(r, MessageIndex) for r in recs)
    check_summary_crc(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        assert header.profile == "ros2"
        assert summary.statistics.message_count == 510
        assert summary.statistics.channel_message_counts == {1: 500, 2: 10}
        assert (
            summary.statistics.message_start_time == T0
            and summary.statistics.message_end_time == T0 + 499
        )
        assert {c.topic for c in summary.channels.values()} == {"/a", "/s", "/never"}
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            F64: "ros2msg",
            "std_msgs/msg/String": "ros2msg",
            "diagnostic_msgs/msg/DiagnosticArray": "ros2msg",
        }
        for s in summary.schemas.values():
            assert s.data.decode() == schema_text(s.name)
        for c in summary.channels.values():
            assert c.message_encoding == "cdr"
            qos = yaml.safe_load(c.metadata["offered_qos_profiles"])
            assert qos[0]["reliability"] == "reliable" and c.metadata["topic_type_hash"] == ""
        assert len(summary.chunk_indexes) == len(chunks)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    bag = yaml.safe_load(meta["rosbag2"]["serialized_metadata"])
    assert (
        bag["version"] == 9 and bag["message_count"] == 510 and bag["storage_identifier"] == "mcap"
    )
    assert {
        t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]
    } == {"/a": 500, "/s": 10, "/never": 0}


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_batch_and_per_message_writes_agree_and_chunks_are_time_sorted(tmp_path, compression):
    rng = np.random.default_rng(0)
    t = T0 + np.sort(rng.integers(0, 10**9, 3000))
    v = rng.standard_normal(3000)
    per, batch = tmp_path / "per.mcap", tmp_path / "batch.mcap"
    with ResultsWriter(per, compression=compression, chunk_size=5000) as w:
        for topic in ("/x", "/y"):
            w.add_topic(topic, F64)
        for i in range(3000):
            w.write("/x" if i % 2 else "/y", int(t[i]), float(v[i]))
    with ResultsWriter(batch, compression=compression, chunk_size=5000) as w:
        for topic in ("/x", "/y"):
            w.add_topic(topic, F64)
        for s in range(0, 3000, 500):  # blocks per topic: out of log-time order inside a chunk
            idx = np.arange(s, s + 500)
            w.write_batch("/x", t[idx[idx % 2 == 1]], v[idx[idx % 2 == 1]])
            w.write_batch("/y", t[idx[idx % 2 == 0]], v[idx[idx % 2 == 0]])
        assert w.topics == {"/x": (F64, 1500), "/y": (F64, 1500)}
    a, b = decoded(per), decoded(batch)
    assert [(x[0], x[1], x[3].data) for x in a] == [(x[0], x[1], x[3].data) for x in b]
    assert [x[3].data for x in a] == v.tolist()
    for chunk in (r for r in records(batch) if isinstance(r, Chunk)):  # every chunk time-sorted
        times = [m.log_time for m in breakup_chunk(chunk) if isinstance(m, Message)]
        assert times == sorted(times)
    merged = tmp_path / "merged.mcap"
    with ResultsWriter(merged, compression=compression, chunk_size=5000) as w:
        for topic in ("/x", "/y"):
            w.add_topic(topic, F64)
        for s in range(0, 3000, 500):
            idx = np.arange(s, s + 500)
            w.write_batches(
                {
                    "/x": (t[idx[idx % 2 == 1]], v[idx[idx % 2 == 1]]),
                    "/y": (t[idx[idx % 2 == 0]], v[idx[idx % 2 == 0]]),
                }
            )
    assert [(x[0], x[1], x[3].data) for x in decoded(merged)] == [
        (x[0], x[1], x[3].data) for x in a
    ]
    file_order = [lt for _, lt, _, _ in decoded(merged, log_time_order=False)]
    assert file_order == sorted(file_order)  # chunks in sequence too


def test_write_batch_for_float32_bool_and_generic_types(tmp_path):
    path = tmp_path / "b.mcap"
    with ResultsWriter(path) as w:
        w.add_topic("/f", "std_msgs/msg/Float32")
        w.add_topic("/b", "std_msgs/msg/Bool")
        w.add_topic("/s", "std_msgs/msg/String")
        w.write_batch("/f", [T0, T0 + 1], np.array([0.5, 1.5], np.float32))
        w.write_batch("/b", [T0 + 2, T0 + 3], [True, False])
        w.write_batch("/s", [T0 + 4, T0 + 5], ["a", "b"], publish_times_ns=[1, 2])
        with pytest.raises(ValueError):
            w.write_batch("/f", [T0], [1.0, 2.0])
        with pytest.raises(ValueError):
            w.write_batch("/f", [-1], [1.0])
    got = decoded(path)
    assert [m.data for *_, m in got] == [0.5, 1.5, True, False, "a", "b"]
    assert [pt for _, _, pt, _ in got][-2:] == [1, 2]


def test_float64_accepts_mappings_and_rejects_garbage(tmp_path):
    with ResultsWriter(tmp_path / "m.mcap") as w:
        w.add_topic("/a", F64)
        w.write("/a", T0, {"data": 4.0})
        w.write("/a", T0 + 1, np.float64(5.0))
        with pytest.raises((ValueError, TypeError)):
            w.write("/a", T0 + 2, "not a number")
        with pytest.raises(ValueError, match="log time"):
            w.write("/a", -5, 1.0)
    assert [m.data for *_, m in decoded(tmp_path / "m.mcap")] == [4.0, 5.0]


def test_topic_registration_errors(tmp_path):
    with ResultsWriter(tmp_path / "r.mcap") as w:
        w.add_topic("/a", F64)
        w.add_topic("/a", "std_msgs/Float64")  # same type, other spelling: fine
        with pytest.raises(BagError, match="already registered"):
            w.add_topic("/a", "std_msgs/msg/String")
        with pytest.raises(BagError, match="not registered"):
            w.write("/b", T0, 1.0)
        with pytest.raises(ValueError, match="supported: std_msgs/msg/Float64"):
            w.add_topic("/c", "sensor_msgs/msg/Imu")


# ------------------------------------------------------------------ atomicity
def test_nothing_under_the_final_name_after_an_exception(tmp_path):
    path = tmp_path / "result.mcap"
    with pytest.raises(RuntimeError):
        with ResultsWriter(path) as w:
            w.add_topic("/a", F64)
            w.write_batch("/a", T0 + np.arange(100000), np.zeros(100000))
            assert not path.exists()
            raise RuntimeError("analysis failed")
    assert os.listdir(tmp_path) == []


def test_close_is_atomic_and_keeps_an_old_result_on_failure(tmp_path):
    path = tmp_path / "result.mcap"
    with ResultsWriter(path) as w:
        w.add_topic("/a", F64)
        w.write("/a", T0, 1.0)
    old = path.read_bytes()
    w = ResultsWriter(path)
    w.add_topic("/a", F64)
    w.write("/a", T0, 2.0)
    assert path.read_bytes() == old  # still the old file while writing
    w.abort()
    assert path.read_bytes() == old and os.listdir(tmp_path) == ["result.mcap"]
    w = ResultsWriter(path)
    w.add_topic("/a", F64)
    w.write("/a", T0, 3.0)
    w.close()
    w.close()  # idempotent
    assert [m.data for *_, m in decoded(path)] == [3.0] and os.listdir(tmp_path) == ["result.mcap"]


def test_rosbag2_directory_like_ros2_bag_record(tmp_path):
    bag = tmp_path / "rosbag2_2026_01_01-12_00_00"
    with Rosbag2Writer(bag) as w:
        w.add_topic("/speed", "nav_msgs/msg/Odometry")
        w.add_topic("/flag", "std_msgs/msg/Bool")
        for i in range(20):
            w.write(
                "/speed",
                T0 + i * 10,
                {
                    "header": {"stamp": T0 + i * 10, "frame_id": "odom"},
                    "twist": {"twist": {"linear": {"x": float(i)}}},
                },
            )
        w.write("/flag", T0 + 5, True)
    assert sorted(os.listdir(tmp_path)) == [bag.name]
    assert sorted(os.listdir(bag)) == ["metadata.yaml", f"{bag.name}_0.mcap"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (
        meta["version"] == 9
        and meta["storage_identifier"] == "mcap"
        and meta["ros_distro"] == "jazzy"
    )
    assert meta["relative_file_paths"] == [f"{bag.name}_0.mcap"] and meta["message_count"] == 21
    assert (
        meta["starting_time"]["nanoseconds_since_epoch"] == T0
        and meta["duration"]["nanoseconds"] == 190
    )
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/speed"]["message_count"] == 20
    assert topics["/speed"]["topic_metadata"]["type"] == "nav_msgs/msg/Odometry"
    assert topics["/speed"]["topic_metadata"]["serialization_format"] == "cdr"
    assert (
        topics["/speed"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "volatile"
    )
    assert meta["files"][0]["message_count"] == 21
    mcap_file = bag / f"{bag.name}_0.mcap"
    recs = records(mcap_file)
    chunks = [r for r in recs if isinstance(r, Chunk)]
    assert chunks and all(
        c.compression == "" and c.uncompressed_crc == 0 for c in chunks
    )  # rosbag2 defaults
    assert [m.twist.twist.linear.x for t, *_, m in decoded(mcap_file) if t == "/speed"] == [
        float(i) for i in range(20)
    ]
    got = list(
        iter_samples(
            bag, {"v": ("/speed", None, "twist.twist.linear.x"), "f": ("/flag", None, "data")}
        )
    )
    assert [s.input_name for s in got][:3] == ["v", "f", "v"] and got[1].value == 1.0
    with pytest.raises(FileExistsError):
        Rosbag2Writer(bag)


def test_rosbag2_directory_is_not_created_on_error(tmp_path):
    with pytest.raises(KeyError):
        with Rosbag2Writer(tmp_path / "bag") as w:
            w.add_topic("/a", F64)
            w.write("/a", T0, 1.0)
            raise KeyError("boom")
    assert os.listdir(tmp_path) == []


@HOSTILE
@given(
    values=st.lists(st.floats(allow_nan=False), min_size=1, max_size=300),
    texts=st.lists(st.text(max_size=30), max_size=20),
    chunk=st.integers(200, 5000),
)
def test_round_trip_through_our_reader_and_mcap(tmp_path, values, texts, chunk):
    path = tmp_path / f"h{chunk}_{len(values)}_{len(texts)}.mcap"
    with ResultsWriter(path, chunk_size=chunk, fsync=False) as w:
        w.add_topic("/v", F64)
        w.add_topic("/t", "std_msgs/msg/String")
        for i, x in enumerate(values):
            w.write("/v", T0 + 2 * i, x)
        for i, s in enumerate(texts):
            w.write("/t", T0 + 2 * i + 1, s)
    got = decoded(path)
    assert [m.data for t, *_, m in got if t == "/v"] == values
    assert [m.data for t, *_, m in got if t == "/t"] == texts
    assert [s.value for s in iter_samples(path, {"v": ("/v", F64, "data")})] == values
    assert open_bag(path).topics["/t"].message_count == len(texts)


def test_write_rows_gives_the_messages_of_one_write_per_message(tmp_path):
    rng = np.random.default_rng(2)
    rows = 700
    lt = T0 + np.arange(rows) * 1000
    values = rng.standard_normal(rows)
    labels = ["", "0L3", "0L10"]
    pick = rng.integers(0, 3, rows)
    present = rng.random((2, rows)) < 0.8
    encoded = [encode("std_msgs/msg/String", label) for label in labels]
    table = np.array([np.frombuffer(e.ljust(16, b"\0"), np.uint8) for e in encoded])
    floats = np.frombuffer(
        b"".join(encode("std_msgs/msg/Float64", float(v)) for v in values), np.uint8
    ).reshape(rows, -1)
    bulk, one = tmp_path / "bulk.mcap", tmp_path / "one.mcap"
    for path in (bulk, one):
        with ResultsWriter(path, chunk_size=4096) as writer:  # many chunks: rows split across them
            writer.add_topic("/f", "std_msgs/msg/Float64")
            writer.add_topic("/s", "std_msgs/msg/String")
            if path == bulk:
                lengths = np.array([len(e) for e in encoded])[pick]
                writer.write_rows(
                    lt,
                    [("/f", present[0], floats, None), ("/s", present[1], table[pick], lengths)],
                )
            else:
                for k in range(rows):
                    if present[0, k]:
                        writer.write("/f", int(lt[k]), float(values[k]))
                    if present[1, k]:
                        writer.write("/s", int(lt[k]), labels[pick[k]])

    def plain(path):
        return [
            (topic, log_time, publish_time, message.data)
            for topic, log_time, publish_time, message in decoded(path, False)
        ]

    expected = plain(one)
    assert plain(bulk) == expected and len(expected) == present.sum()
    chunks = [r for r in records(bulk) if isinstance(r, Chunk)]
    assert len(chunks) > 3 and all(c.message_start_time <= c.message_end_time for c in chunks)
    assert all(
        a.message_end_time <= b.message_start_time for a, b in zip(chunks, chunks[1:])
    )  # rows in order: no overlap
    check_summary_crc(bulk)


# ---------------------------------------------------------- write_rows, read back record by record
DIAG = "diagnostic_msgs/msg/DiagnosticArray"
STRING = "std_msgs/msg/String"
ARRAY = "std_msgs/msg/Float64MultiArray"


def row_calls(rng, calls):
    """Random write_rows calls and, in write order, the (topic, log time, publish time, CDR
    payload) of every message they hold: some calls empty, some logged before the previous one,
    absent messages (in runs and scattered), strings of one or of several lengths, interleaved
    diagnostics (also before the first and after the last row)."""
    labels = [encode(STRING, text) for text in ("", "0L3", "0L10", "a much longer mode name")]
    table = np.array([np.frombuffer(label.ljust(40, b"\0"), np.uint8) for label in labels])
    out, expected, t = [], [], T0
    for _ in range(calls):
        rows = int(rng.choice([0, 1, 7, 60, 250]))
        lt = (
            t + np.arange(rows) * 1000 - (5_000_000 if rng.random() < 0.2 else 0)
        )  # some go back in time
        t += rows * 1000 + 1
        floats = np.frombuffer(
            b"".join(encode(F64, float(v)) for v in rng.standard_normal(rows)), np.uint8
        ).reshape(rows, 12)
        arrays = np.frombuffer(
            b"".join(encode(ARRAY, rng.standard_normal(3)) for _ in range(rows)), np.uint8
        ).reshape(rows, len(encode(ARRAY, [0.0] * 3)))
        kind = rng.integers(0, 4)
        pick = [
            np.zeros(rows, int),
            np.repeat(rng.integers(0, 4, rows), 40)[:rows],
            rng.integers(0, 4, rows),
            np.full(rows, 2),
        ][kind]
        present = [
            np.ones(rows, bool),
            np.repeat(rng.random(rows) < 0.7, 30)[:rows],
            rng.random(rows) < 0.6,
        ][rng.integers(0, 3)]
        lengths = np.array([len(label) for label in labels])[pick]
        messages = [
            ("/f", np.ones(rows, bool), floats, None),
            ("/s", present, table[pick], lengths),
            ("/a", rng.random(rows) < 0.9, arrays, None),
        ]
        cuts = np.sort(rng.integers(0, rows + 1, int(rng.choice([0, 1, 4])))).tolist()
        values = [{"key": "k", "value": "v" * int(n)} for n in rng.integers(0, 9, 3)]
        interleaved = [
            (
                row,
                "/d",
                int(lt[min(row, rows - 1)]) if rows else t,
                {
                    "header": {"stamp": t, "frame_id": ""},
                    "status": [{"level": 1, "name": "n", "values": values}],
                },
            )
            for row in cuts
        ]
        out.append((lt, messages, interleaved))
        pending = iter(interleaved)
        message = next(pending, None)
        for r in range(rows + 1):
            while message is not None and message[0] == r:
                expected.append(("/d", message[2], message[2], encode(DIAG, message[3])))
                message = next(pending, None)
            for topic, present_r, payloads, used in messages if r < rows else ():
                if present_r[r]:
                    payload = payloads[
                        r, : payloads.shape[1] if used is None else used[r]
                    ].tobytes()
                    expected.append((topic, int(lt[r]), int(lt[r]), payload))
    return out, expected


def chunk_contents(path):
    """Per chunk: its decompressed records and its messages (topic, log time, publish time, data)
    in file order."""
    import zstandard

    chunks, topics = [], {}
    for record in records(path):
        if isinstance(record, Chunk):
            raw = (
                record.data
                if record.compression == ""
                else zstandard.ZstdDecompressor().decompress(
                    record.data, max_output_size=record.uncompressed_size
                )
            )
            messages = []
            for inner in breakup_chunk(record):
                if type(inner).__name__ == "Channel":
                    topics[inner.id] = inner.topic
                elif isinstance(inner, Message):
                    messages.append(
                        (
                            topics[inner.channel_id],
                            inner.log_time,
                            inner.publish_time,
                            bytes(inner.data),
                        )
                    )
            chunks.append((record, raw, messages))
    return chunks


def check_indexes(path):
    """Message indexes, chunk indexes and statistics against the records they describe (raw
    bytes)."""
    raw = open(path, "rb").read()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    stream = records(path)
    chunks = [r for r in stream if isinstance(r, Chunk)]
    assert len(summary.chunk_indexes) == len(chunks) == summary.statistics.chunk_count
    counts = {}
    for index, chunk in zip(summary.chunk_indexes, chunks):
        start = index.chunk_start_offset
        assert (
            raw[start] == 0x06
            and struct.unpack_from("<Q", raw, start + 1)[0] == index.chunk_length - 9
        )
        assert (index.message_start_time, index.message_end_time) == (
            chunk.message_start_time,
            chunk.message_end_time,
        )
        assert (index.compressed_size, index.uncompressed_size) == (
            len(chunk.data),
            chunk.uncompressed_size,
        )
        body = (
            chunk.data
            if chunk.compression == ""
            else __import__("zstandard")
            .ZstdDecompressor()
            .decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        )
        assert zlib.crc32(body) == chunk.uncompressed_crc
        positions, pos = {}, 0
        while pos < len(body):  # every Message record of the chunk, by channel, in chunk order
            op, length = struct.unpack_from("<BQ", body, pos)
            if op == 0x05:
                cid, _seq, log_time = struct.unpack_from("<HIQ", body, pos + 9)
                positions.setdefault(cid, []).append((log_time, pos))
            pos += 9 + length
        assert pos == len(body)
        times = [t for entries in positions.values() for t, _ in entries]
        assert (min(times), max(times)) == (chunk.message_start_time, chunk.message_end_time)
        assert sorted(index.message_index_offsets) == sorted(positions)
        for cid, offset in index.message_index_offsets.items():
            assert raw[offset] == 0x07 and struct.unpack_from("<H", raw, offset + 9)[0] == cid
            length = struct.unpack_from("<Q", raw, offset + 1)[0]
            entries = list(struct.iter_unpack("<QQ", raw[offset + 15 : offset + 9 + length]))
            assert entries == positions[cid]
            counts[cid] = counts.get(cid, 0) + len(entries)
        index_start = min(index.message_index_offsets.values())
        assert index_start == start + index.chunk_length and index.message_index_length == sum(
            9 + struct.unpack_from("<Q", raw, o + 1)[0]
            for o in index.message_index_offsets.values()
        )
    assert summary.statistics.channel_message_counts == counts
    assert summary.statistics.message_count == sum(counts.values())


@pytest.mark.parametrize(
    "seed, chunk_size, compression",
    [
        (0, 600, "zstd"),
        (1, 4096, "zstd"),
        (2, 1 << 20, "zstd"),
        (3, 1500, ""),
        (4, 9000, ""),
        (5, 300, "zstd"),
    ],
)
def test_write_rows_edge_cases_read_back_by_mcap(tmp_path, seed, chunk_size, compression):
    rng = np.random.default_rng(seed)
    calls, expected = row_calls(rng, 14)
    path = tmp_path / "rows.mcap"
    with ResultsWriter(path, chunk_size=chunk_size, compression=compression, fsync=False) as w:
        for topic, type_name in (("/f", F64), ("/s", STRING), ("/a", ARRAY), ("/d", DIAG)):
            w.add_topic(topic, type_name)
        for lt, messages, interleaved in calls:
            w.write_rows(lt, messages, interleaved)
            w.write_rows(
                lt[:0],
                [(t, p[:0], q[:0], None if n is None else n[:0]) for t, p, q, n in messages],
            )  # empty
    chunks = chunk_contents(path)
    assert sum(len(messages) for *_, messages in chunks) == len(expected)
    done = 0
    # each chunk: the next messages written, sorted by log time (stably)
    for _chunk, _raw, messages in chunks:
        assert messages == sorted(expected[done : done + len(messages)], key=lambda m: m[1])
        sizes = [9 + 22 + len(m[3]) for m in expected[done : done + len(messages)]]
        # closed by its last message reaching the chunk size
        if done + len(messages) < len(expected):
            assert sum(sizes[:-1]) < chunk_size <= sum(sizes)
        done += len(messages)
    check_indexes(path)
    check_summary_crc(path)
    got = decoded(path, log_time_order=False)
    assert len(got) == len(expected) and {t for t, *_ in got} == {"/f", "/s", "/a", "/d"}


def test_write_rows_interleaved_messages_equal_separate_writes(tmp_path):
    calls, _ = row_calls(np.random.default_rng(9), 10)
    together, apart = (
        tmp_path / "together" / "rows.mcap",
        tmp_path / "apart" / "rows.mcap",
    )  # (the file names its name)
    for path in (together, apart):
        path.parent.mkdir()
        with ResultsWriter(path, chunk_size=2000, fsync=False) as w:
            for topic, type_name in (("/f", F64), ("/s", STRING), ("/a", ARRAY), ("/d", DIAG)):
                w.add_topic(topic, type_name)
            for lt, messages, interleaved in calls:
                if path == together:
                    w.write_rows(lt, messages, interleaved)
                    continue
                start = 0
                for row, topic, log_time, value in [*interleaved, (len(lt), None, None, None)]:
                    w.write_rows(
                        lt[start:row],
                        [
                            (t, p[start:row], q[start:row], None if n is None else n[start:row])
                            for t, p, q, n in messages
                        ],
                    )
                    if topic is not None:
                        w.write(topic, log_time, value)
                    start = row
    assert together.read_bytes() == apart.read_bytes()


def test_write_rows_errors_are_one_line(tmp_path):
    with ResultsWriter(tmp_path / "e.mcap") as w:
        w.add_topic("/s", STRING)
        w.add_topic("/d", DIAG)
        payloads = np.zeros((2, 8), np.uint8)
        cases = [
            (
                [0, 1],
                [("/s", [True, True], payloads, [4, 9])],
                (),
                ValueError,
                "lengths must be between 0 and 8",
            ),
            (
                [0, 1],
                [("/s", [True, True], payloads, [-1, 4])],
                (),
                ValueError,
                "lengths must be between 0 and 8",
            ),
            (
                [0, 1],
                [],
                [(1, "/d", 0, {}), (0, "/d", 0, {})],
                ValueError,
                "non-decreasing rows between 0 and 2",
            ),
            ([0, 1], [], [(3, "/d", 0, {})], ValueError, "non-decreasing rows between 0 and 2"),
            ([0, 1], [], [(0, "/nowhere", 0, {})], BagError, "not registered"),
            ([-1, 1], [], (), ValueError, "log times must be >= 0"),
            (
                [0, 1],
                [("/s", [True, True], payloads[:1], None)],
                (),
                ValueError,
                "one row per log time",
            ),
        ]
        for lt, messages, interleaved, error, text in cases:
            with pytest.raises(error, match=text) as caught:
                w.write_rows(lt, messages, interleaved)
            assert "\n" not in str(caught.value)
        assert w.topics == {
            "/s": (STRING, 0),
            "/d": (DIAG, 0),
        }  # nothing written by a call that failed
