"""squeal_ros.bag.reader against bags written by the official mcap / mcap_ros2 writers and by
our own writer, including damaged bags."""

import os
import random
import struct
import tracemalloc

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as Ros2Writer

from squeal_ros.bag import (
    NO_STAMP,
    SUPPORTED_INPUT_TYPES,
    BagCorruptError,
    BagEmptyError,
    BagError,
    BagNotFoundError,
    BagTopicError,
    ResultsWriter,
    Rosbag2Writer,
    Sample,
    iter_sample_batches,
    iter_samples,
    numeric_field_paths,
    open_bag,
)
from squeal_ros.bag.messages import encode, schema_text

F64 = "std_msgs/msg/Float64"
T0 = 1_700_000_000_000_000_000
COMPRESSIONS = {
    "none": CompressionType.NONE,
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
}


def drain(bag, sel):
    """All samples up to the damage, and the BagCorruptError (or None)."""
    out = []
    try:
        for s in iter_samples(bag, sel):
            out.append(s)
    except BagCorruptError as exc:
        return out, exc
    return out, None


def ros2_bag(path, messages, chunk_size=4096, compression="zstd"):
    """Write ``[(topic, type, log_time, msg_dict)]`` with mcap_ros2 (independent of our writer)."""
    schemas = {}
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        for topic, type_name, t, msg in messages:
            if type_name not in schemas:
                schemas[type_name] = w.register_msgdef(type_name, schema_text(type_name))
            w.write_message(topic, schemas[type_name], msg, log_time=t, publish_time=t)
        w.finish()
    return path


def float_bag(path, n=3000, topics=("/a", "/b", "/c"), **kw):
    """Float64 topics round-robin, 1 ms apart; value = message number."""
    kw.setdefault("compression", "zstd")
    kw.setdefault("chunk_size", 8192)
    with ResultsWriter(path, **kw) as w:
        for t in topics:
            w.add_topic(t, F64)
        for i in range(n):
            w.write(topics[i % len(topics)], T0 + i * 1_000_000, float(i))
    return path


SEL3 = {"a": ("/a", F64, "data"), "b": ("/b", F64, "data"), "c": ("/c", F64, "data")}


def full_samples(n=3000):
    return [Sample("abc"[i % 3], T0 + i * 1_000_000, None, float(i)) for i in range(n)]


# ------------------------------------------------------------------ decoding every type and path
def _msg_for(type_name, i):
    hdr = {"stamp": {"sec": 1000 + i, "nanosec": 7 * i}, "frame_id": "f" * (i % 9)}
    v = lambda k: float(i * 10 + k)  # noqa: E731
    vec = lambda k: {"x": v(k), "y": v(k + 1), "z": v(k + 2)}  # noqa: E731
    return {
        "std_msgs/msg/Float64": {"data": v(0)},
        "std_msgs/msg/Float32": {"data": v(0)},
        "std_msgs/msg/Bool": {"data": i % 2 == 1},
        "geometry_msgs/msg/Vector3Stamped": {"header": hdr, "vector": vec(0)},
        "geometry_msgs/msg/TwistStamped": {
            "header": hdr,
            "twist": {"linear": vec(0), "angular": vec(3)},
        },
        "geometry_msgs/msg/WrenchStamped": {
            "header": hdr,
            "wrench": {"force": vec(0), "torque": vec(3)},
        },
        "nav_msgs/msg/Odometry": {
            "header": hdr,
            "child_frame_id": "base" * (i % 3),
            "pose": {
                "pose": {
                    "position": vec(0),
                    "orientation": {"x": v(3), "y": v(4), "z": v(5), "w": v(6)},
                },
                "covariance": [0.5] * 36,
            },
            "twist": {"twist": {"linear": vec(7), "angular": vec(10)}, "covariance": [0.25] * 36},
        },
        "sensor_msgs/msg/NavSatFix": {
            "header": hdr,
            "status": {"status": i % 3 - 1, "service": i},
            "latitude": v(0),
            "longitude": v(1),
            "altitude": v(2),
            "position_covariance": [1.0] * 9,
            "position_covariance_type": i % 4,
        },
    }[type_name]


def _expected(type_name, path, msg):
    x = msg
    for part in path.split("."):
        x = x[part]
    return float(x)


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_every_input_type_and_field_path(tmp_path, compression):
    msgs, sel, expect = [], {}, []
    for k, type_name in enumerate(SUPPORTED_INPUT_TYPES):
        topic = f"/t{k}"
        for path in numeric_field_paths(type_name):
            sel[f"{topic}:{path}"] = (topic, type_name, path)
        for i in range(5):
            msgs.append((topic, type_name, T0 + (i * 100 + k) * 1000, _msg_for(type_name, i)))
    msgs.sort(key=lambda m: m[2])
    bag = ros2_bag(tmp_path / "all.mcap", msgs, compression=compression)
    for topic, type_name, t, msg in msgs:
        stamp = msg["header"]["stamp"] if "header" in msg else None
        for path in numeric_field_paths(type_name):
            expect.append(
                Sample(
                    f"{topic}:{path}",
                    t,
                    stamp and stamp["sec"] * 10**9 + stamp["nanosec"],
                    _expected(type_name, path, msg),
                )
            )
    got = list(iter_samples(bag, sel))
    assert got == expect


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    frames=st.lists(st.text(max_size=11), min_size=1, max_size=20),
    xs=st.lists(st.floats(allow_nan=False), min_size=20, max_size=20),
)
def test_variable_length_frame_ids_keep_alignment(tmp_path, frames, xs):
    msgs = [
        (
            "/odom",
            "nav_msgs/msg/Odometry",
            T0 + i,
            {
                "header": {"stamp": {"sec": i, "nanosec": 1}, "frame_id": fr},
                "child_frame_id": fr[::-1],
                "twist": {"twist": {"linear": {"x": xs[i]}}},
            },
        )
        for i, fr in enumerate(frames)
    ]
    bag = ros2_bag(tmp_path / f"o{random.getrandbits(40)}.mcap", msgs)
    got = list(iter_samples(bag, {"v": ("/odom", None, "twist.twist.linear.x")}))
    assert [s.value for s in got] == xs[: len(frames)]
    assert [s.stamp_ns for s in got] == [i * 10**9 + 1 for i in range(len(frames))]


# ------------------------------------------------------------------ ordering
@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_log_time_order_across_topics_with_overlapping_chunks(tmp_path, compression):
    rng = random.Random(3)
    times = [T0 + rng.randrange(0, 10**9) for _ in range(4000)]
    times[10:20] = [times[5]] * 10  # ties
    msgs = [(f"/x{i % 4}", F64, t, {"data": float(i)}) for i, t in enumerate(times)]
    bag = ros2_bag(
        tmp_path / "o.mcap", msgs, chunk_size=2000, compression=compression
    )  # file order = random
    sel = {f"x{k}": (f"/x{k}", F64, "data") for k in range(4)}
    got = list(iter_samples(bag, sel))
    expect = sorted(((t, i) for i, t in enumerate(times)))  # ties in file (= write) order
    assert [(s.log_time_ns, int(s.value)) for s in got] == expect
    assert all(s.input_name == f"x{int(s.value) % 4}" for s in got)


def test_same_topic_twice_and_ties_between_selections(tmp_path):
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", T0 + i // 2, _msg_for("nav_msgs/msg/Odometry", i))
        for i in range(6)
    ]
    bag = ros2_bag(tmp_path / "o.mcap", msgs)
    sel = {
        "vx": ("/odom", None, "twist.twist.linear.x"),
        "px": ("/odom", None, "pose.pose.position.x"),
    }
    got = list(iter_samples(bag, sel))
    assert [s.input_name for s in got] == ["vx", "px"] * 6
    assert [s.value for s in got[::2]] == [i * 10 + 7.0 for i in range(6)]


def test_batches_match_samples(tmp_path):
    bag = float_bag(tmp_path / "f.mcap")
    batches = list(iter_sample_batches(bag, SEL3))
    assert len(batches) > 3
    flat = [s for b in batches for s in b.samples()]
    assert flat == list(iter_samples(bag, SEL3)) == full_samples()
    b = batches[0]
    assert b.names == ("a", "b", "c") and b.input_index.dtype == np.int32
    assert (
        (b.stamp_ns == NO_STAMP).all()
        and b.log_time_ns.dtype == np.int64
        and b.value.dtype == np.float64
    )


# ------------------------------------------------------------------ bag layouts
@pytest.mark.parametrize("layout", ["unchunked", "no_message_index", "lz4", "no_summary"])
def test_other_mcap_layouts(tmp_path, layout):
    path = tmp_path / "l.mcap"
    kw = {
        "unchunked": {"use_chunking": False},
        "no_message_index": {"index_types": IndexType.NONE},
        "lz4": {"compression": CompressionType.LZ4},
        "no_summary": {
            "use_statistics": False,
            "repeat_channels": False,
            "repeat_schemas": False,
            "use_summary_offsets": False,
            "index_types": IndexType.NONE,
        },
    }[layout]
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=3000, **kw)
        w.start("ros2", "test")
        sid = w.register_schema(F64, "ros2msg", schema_text(F64).encode())
        ch = {t: w.register_channel(t, "cdr", sid) for t in ("/a", "/b", "/c")}
        for i in range(900):
            w.add_message(ch["/" + "abc"[i % 3]], T0 + i * 1_000_000, encode(F64, float(i)), T0)
        w.finish()
    info = open_bag(path)
    assert {t: i.message_count for t, i in info.topics.items()} == {
        "/a": 300,
        "/b": 300,
        "/c": 300,
    }
    assert (info.start_ns, info.end_ns) == (T0, T0 + 899_000_000)
    assert list(iter_samples(info, SEL3)) == full_samples(900)


def test_rosbag2_directory_and_split_bags(tmp_path):
    with Rosbag2Writer(tmp_path / "rec") as w:
        w.add_topic("/a", F64)
        for i in range(10):
            w.write("/a", T0 + i, float(i))
    info = open_bag(tmp_path / "rec")
    assert info.files == (str(tmp_path / "rec" / "rec_0.mcap"),)
    assert info.topics["/a"].message_count == 10
    # a split bag: two files listed by metadata.yaml, read as one in log-time order
    split = tmp_path / "split"
    split.mkdir()
    for k in range(2):
        with ResultsWriter(split / f"split_{k}.mcap") as w:
            w.add_topic("/a", F64)
            for i in range(5):
                w.write("/a", T0 + 10 * k + i, float(10 * k + i))
    meta = {
        "rosbag2_bagfile_information": {
            "version": 9,
            "storage_identifier": "mcap",
            "relative_file_paths": ["split_0.mcap", "split_1.mcap"],
        }
    }
    (split / "metadata.yaml").write_text(yaml.safe_dump(meta))
    info = open_bag(split)
    assert info.topics["/a"].message_count == 10 and len(info.files) == 2
    assert [s.value for s in iter_samples(info, {"a": ("/a", None, "data")})] == [
        0,
        1,
        2,
        3,
        4,
        10,
        11,
        12,
        13,
        14,
    ]
    (split / "metadata.yaml").unlink()
    assert len(open_bag(split).files) == 2  # no metadata.yaml: every .mcap, sorted


def test_open_bag_reports_topics_counts_and_times(tmp_path):
    info = open_bag(float_bag(tmp_path / "f.mcap", n=30))
    assert info.message_count == 30 and info.problem is None
    assert (info.start_ns, info.end_ns) == (T0, T0 + 29_000_000)
    assert info.topics["/b"] == (("/b", F64, 10, "cdr", "ros2msg"))


# ------------------------------------------------------------------ clear errors
def test_not_found_not_mcap_and_empty(tmp_path):
    with pytest.raises(BagNotFoundError, match="not found"):
        open_bag(tmp_path / "nope.mcap")
    (tmp_path / "d").mkdir()
    with pytest.raises(BagNotFoundError, match="without .mcap"):
        open_bag(tmp_path / "d")
    (tmp_path / "x.mcap").write_bytes(b"SQLite format 3\0" + bytes(100))
    with pytest.raises(BagError, match="not an MCAP file") as err:
        open_bag(tmp_path / "x.mcap")
    assert not isinstance(err.value, BagCorruptError)
    (tmp_path / "zero.mcap").write_bytes(b"")
    with pytest.raises(BagEmptyError, match="0 bytes"):
        open_bag(tmp_path / "zero.mcap")
    with ResultsWriter(tmp_path / "e.mcap") as w:
        w.add_topic("/a", F64)
    with pytest.raises(BagEmptyError, match="no messages.*/a"):
        open_bag(tmp_path / "e.mcap")
    (tmp_path / "db").mkdir()
    (tmp_path / "db" / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "storage_identifier": "sqlite3",
                    "relative_file_paths": ["db_0.db3"],
                }
            }
        )
    )
    with pytest.raises(BagError, match="sqlite3"):
        open_bag(tmp_path / "db")


def test_missing_topic_lists_what_the_bag_has(tmp_path):
    bag = ros2_bag(
        tmp_path / "b.mcap",
        [
            ("/odom", "nav_msgs/msg/Odometry", T0, _msg_for("nav_msgs/msg/Odometry", 0)),
            ("/v", F64, T0, {"data": 1.0}),
        ],
    )
    with pytest.raises(BagTopicError) as err:
        iter_samples(bag, {"speed": ("/speed", F64, "data")})
    msg = str(err.value)
    assert (
        "/speed" in msg
        and "/odom [nav_msgs/msg/Odometry]" in msg
        and "/v [std_msgs/msg/Float64]" in msg
    )
    assert "\n" not in msg


def test_type_mismatch_names_bag_type_and_supported_types(tmp_path):
    bag = ros2_bag(
        tmp_path / "b.mcap",
        [("/v", F64, T0, {"data": 1.0}), ("/s", "std_msgs/msg/String", T0, {"data": "x"})],
    )
    with pytest.raises(BagTopicError) as err:
        iter_samples(bag, {"v": ("/v", "std_msgs/msg/Float32", "data")})
    msg = str(err.value)
    assert (
        "std_msgs/msg/Float64" in msg
        and "std_msgs/msg/Float32" in msg
        and "nav_msgs/msg/Odometry" in msg
    )
    with pytest.raises(BagTopicError, match="String.*supported"):
        iter_samples(bag, {"s": ("/s", None, "data")})
    with pytest.raises(ValueError, match="valid fields: data"):
        iter_samples(bag, {"v": ("/v", F64, "value")})


# ------------------------------------------------------------------ damage
def _record_ends(raw, n=3000):
    """File offset where each Float64 message record of float_bag (uncompressed) ends."""
    ends = []
    for i in range(n):
        needle = struct.pack("<Q", T0 + i * 1_000_000) * 2 + encode(F64, float(i))
        at = raw.find(needle)
        assert at > 0
        ends.append(at + len(needle))
    return ends


@pytest.mark.parametrize("flavour", ["rosbag2_default", "zstd_crc", "lz4"])
@pytest.mark.parametrize("fraction", [0.0001, 0.02, 0.37, 0.5, 0.81, 0.9999, 1.0])
def test_truncated_bags_yield_everything_before_the_cut(tmp_path, flavour, fraction):
    kw = {
        "rosbag2_default": dict(compression="", chunk_crc=False),
        "zstd_crc": dict(compression="zstd"),
        "lz4": dict(compression="lz4"),
    }[flavour]
    bag = float_bag(tmp_path / "f.mcap", **kw)
    raw = bag.read_bytes()
    cut = max(9, int(len(raw) * fraction) - (1 if fraction == 1.0 else 0))
    (tmp_path / "t.mcap").write_bytes(raw[:cut])
    try:
        got, err = drain(tmp_path / "t.mcap", SEL3)
    except BagCorruptError as exc:  # nothing readable at all: open_bag says so
        got, err = [], exc
    assert err is not None and "\n" not in str(err) and str(tmp_path / "t.mcap") in str(err)
    assert got == full_samples()[: len(got)]
    if flavour == "rosbag2_default":  # every record wholly before the cut is delivered
        assert len(got) == sum(e <= cut for e in _record_ends(raw))


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(cut=st.integers(8, 200_000), seed=st.integers(0, 2**32 - 1), width=st.integers(1, 64))
def test_truncation_or_garbage_anywhere_loses_nothing_before_it(tmp_path, cut, seed, width):
    name = tmp_path / "g.mcap"
    if not name.exists():
        float_bag(name, compression="zstd", chunk_crc=True)
    raw = bytearray(name.read_bytes())
    cut %= len(raw)
    rng = random.Random(seed)
    damaged = tmp_path / f"d{seed}.mcap"
    if seed % 2:
        damaged.write_bytes(raw[:cut])
    else:
        raw[cut : cut + width] = bytes(rng.randrange(256) for _ in range(width))
        damaged.write_bytes(raw)
    try:
        got, err = drain(damaged, SEL3)
    except BagError as exc:  # open_bag itself refused (nothing readable / header destroyed)
        got, err = [], exc
    if err is None:
        assert got == full_samples()
    else:
        assert "\n" not in str(err)
        assert got == full_samples()[: len(got)]


def test_crc_mismatch_keeps_earlier_chunks(tmp_path):
    bag = float_bag(tmp_path / "f.mcap", compression="", chunk_crc=True)
    raw = bytearray(bag.read_bytes())
    at = raw.find(encode(F64, 2000.0))
    raw[at + 6] ^= 0x40  # one bit of message 2000's value
    (tmp_path / "c.mcap").write_bytes(raw)
    got, err = drain(tmp_path / "c.mcap", SEL3)
    assert err is not None and "CRC" in str(err) and "offset" in str(err)
    assert 1000 < len(got) < 2000 and got == full_samples()[: len(got)]


def test_garbage_in_a_record_header(tmp_path):
    bag = float_bag(tmp_path / "f.mcap", compression="zstd")
    raw = bytearray(bag.read_bytes())
    with open(bag, "rb") as f:
        index = make_reader(f).get_summary().chunk_indexes
    third = index[2].chunk_start_offset
    raw[third : third + 9] = b"\xde\xad\xbe\xef" * 2 + b"\x01"
    (tmp_path / "g.mcap").write_bytes(raw)
    got, err = drain(tmp_path / "g.mcap", SEL3)
    assert err is not None and f"offset {third}" in str(err)
    assert 0 < len(got) and got == full_samples()[: len(got)]


def test_broken_message_index_still_reads_all_then_reports(tmp_path):
    bag = float_bag(tmp_path / "f.mcap", compression="zstd")
    with open(bag, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[1]
    raw = bytearray(bag.read_bytes())
    off = next(iter(ci.message_index_offsets.values()))
    raw[off + 15 : off + 31] = b"\xff" * 16  # first (log time, offset) entry
    (tmp_path / "m.mcap").write_bytes(raw)
    got, err = drain(tmp_path / "m.mcap", SEL3)
    assert got == full_samples()
    assert err is not None and "message index" in str(err)


def _raw_bag(path, channels, messages):
    """mcap Writer with hand-made schemas/channels: channels = {topic: (schema_name, schema_text,
    message_encoding)}, messages = [(topic, log_time, payload bytes)]."""
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=1000)
        w.start("ros2", "test")
        ids = {}
        for topic, (name, text, enc) in channels.items():
            sid = w.register_schema(name, "ros2msg", text.encode())
            ids[topic] = w.register_channel(topic, enc, sid)
        for topic, t, data in messages:
            w.add_message(ids[topic], t, data, t)
        w.finish()
    return path


def test_wrong_schema_yields_data_before_the_first_bad_message(tmp_path):
    good = (F64, schema_text(F64), "cdr")
    wrong = (F64, "float32 data\n", "cdr")  # declares Float64 but is a Float32
    msgs = [("/good", T0 + i, encode(F64, float(i))) for i in range(100)]
    msgs[60:60] = [("/bad", T0 + 60, encode("std_msgs/msg/Float32", 1.0))]
    bag = _raw_bag(tmp_path / "w.mcap", {"/good": good, "/bad": wrong}, msgs)
    got, err = drain(bag, {"g": ("/good", F64, "data"), "b": ("/bad", F64, "data")})
    assert [s.value for s in got] == [float(i) for i in range(60)]
    assert (
        err is not None
        and "schema" in str(err)
        and "float32 data" in str(err)
        and "/bad" in str(err)
    )
    assert (
        len(list(iter_samples(bag, {"g": ("/good", F64, "data")}))) == 100
    )  # not selected: no harm


def test_unknown_message_encoding(tmp_path):
    msgs = [("/good", T0 + i, encode(F64, float(i))) for i in range(50)] + [
        ("/json", T0 + 50, b'{"data": 1.0}')
    ]
    bag = _raw_bag(
        tmp_path / "j.mcap",
        {"/good": (F64, schema_text(F64), "cdr"), "/json": (F64, schema_text(F64), "json")},
        msgs,
    )
    got, err = drain(bag, {"g": ("/good", F64, "data"), "j": ("/json", F64, "data")})
    assert len(got) == 50 and err is not None and "'json'" in str(err)


def test_malformed_payload(tmp_path):
    msgs = [
        ("/a", T0 + i, encode(F64, float(i)) if i != 40 else b"\x00\x01\x00\x00\x01")
        for i in range(80)
    ]
    bag = _raw_bag(tmp_path / "p.mcap", {"/a": (F64, schema_text(F64), "cdr")}, msgs)
    got, err = drain(bag, {"a": ("/a", F64, "data")})
    assert [s.value for s in got] == [float(i) for i in range(40)]
    assert err is not None and "not a valid std_msgs/msg/Float64" in str(err)


# ------------------------------------------------------------------ bounded memory
def test_memory_does_not_grow_with_bag_length(tmp_path):
    def peak(n):
        bag = float_bag(tmp_path / f"m{n}.mcap", n=n, chunk_size=64 * 1024)
        tracemalloc.start()
        count = sum(1 for _ in iter_samples(bag, SEL3))
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert count == n
        return p

    short, long = peak(20_000), peak(200_000)
    assert long < 1.5 * short + 500_000, (short, long)
    assert os.path.getsize(tmp_path / "m200000.mcap") > 4 * long
