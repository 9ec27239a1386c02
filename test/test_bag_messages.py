"""squeal_ros.bag.messages: definitions, rosbag2 schema text, field paths, CDR coding.

Encoding and decoding are checked against mcap_ros2's independent CDR implementation.
"""

import math
import struct
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

from squeal_ros.bag import messages as M
from squeal_ros.bag.msgdefs import MSG_FILES

DELIM = "\n" + "=" * 80 + "\nMSG: "
FINITE = st.floats(allow_nan=False, allow_infinity=False)
# frame ids of every length mod 8 shift the alignment of all later fields
FRAME = st.text(alphabet=st.characters(codec="utf-8", exclude_characters="\0"), max_size=13)
STAMP = st.fixed_dictionaries(
    {"sec": st.integers(-(2**31), 2**31 - 1), "nanosec": st.integers(0, 999_999_999)}
)
HEADER = st.fixed_dictionaries({"stamp": STAMP, "frame_id": FRAME})
VEC = st.fixed_dictionaries({"x": FINITE, "y": FINITE, "z": FINITE})
QUAT = st.fixed_dictionaries({"x": FINITE, "y": FINITE, "z": FINITE, "w": FINITE})
COV36 = st.lists(FINITE, min_size=36, max_size=36)

INPUT_STRATEGIES = {
    "std_msgs/msg/Float64": st.fixed_dictionaries({"data": FINITE}),
    "std_msgs/msg/Float32": st.fixed_dictionaries({"data": st.floats(width=32, allow_nan=False)}),
    "std_msgs/msg/Bool": st.fixed_dictionaries({"data": st.booleans()}),
    "geometry_msgs/msg/Vector3Stamped": st.fixed_dictionaries({"header": HEADER, "vector": VEC}),
    "geometry_msgs/msg/TwistStamped": st.fixed_dictionaries(
        {"header": HEADER, "twist": st.fixed_dictionaries({"linear": VEC, "angular": VEC})}
    ),
    "geometry_msgs/msg/WrenchStamped": st.fixed_dictionaries(
        {"header": HEADER, "wrench": st.fixed_dictionaries({"force": VEC, "torque": VEC})}
    ),
    "nav_msgs/msg/Odometry": st.fixed_dictionaries(
        {
            "header": HEADER,
            "child_frame_id": FRAME,
            "pose": st.fixed_dictionaries(
                {
                    "pose": st.fixed_dictionaries({"position": VEC, "orientation": QUAT}),
                    "covariance": COV36,
                }
            ),
            "twist": st.fixed_dictionaries(
                {
                    "twist": st.fixed_dictionaries({"linear": VEC, "angular": VEC}),
                    "covariance": COV36,
                }
            ),
        }
    ),
    "sensor_msgs/msg/NavSatFix": st.fixed_dictionaries(
        {
            "header": HEADER,
            "status": st.fixed_dictionaries(
                {"status": st.integers(-128, 127), "service": st.integers(0, 65535)}
            ),
            "latitude": FINITE,
            "longitude": FINITE,
            "altitude": FINITE,
            "position_covariance": st.lists(FINITE, min_size=9, max_size=9),
            "position_covariance_type": st.integers(0, 255),
        }
    ),
}
KV = st.fixed_dictionaries({"key": FRAME, "value": FRAME})
OUTPUT_STRATEGIES = dict(
    INPUT_STRATEGIES,
    **{
        "std_msgs/msg/String": st.fixed_dictionaries({"data": FRAME}),
        "std_msgs/msg/Float64MultiArray": st.fixed_dictionaries(
            {
                "layout": st.fixed_dictionaries(
                    {
                        "dim": st.lists(
                            st.fixed_dictionaries(
                                {
                                    "label": FRAME,
                                    "size": st.integers(0, 2**32 - 1),
                                    "stride": st.integers(0, 2**32 - 1),
                                }
                            ),
                            max_size=3,
                        ),
                        "data_offset": st.integers(0, 2**32 - 1),
                    }
                ),
                "data": st.lists(FINITE, max_size=20),
            }
        ),
        "std_msgs/msg/Float32MultiArray": st.fixed_dictionaries(
            {  # microphone audio
                "layout": st.fixed_dictionaries(
                    {"dim": st.just([]), "data_offset": st.integers(0, 2**32 - 1)}
                ),
                "data": st.lists(st.floats(-1.0, 1.0, width=32), max_size=20),
            }
        ),
        "std_msgs/msg/Int16MultiArray": st.fixed_dictionaries(
            {
                "layout": st.fixed_dictionaries(
                    {"dim": st.just([]), "data_offset": st.integers(0, 2**32 - 1)}
                ),
                "data": st.lists(st.integers(-32768, 32767), max_size=20),
            }
        ),
        "diagnostic_msgs/msg/DiagnosticArray": st.fixed_dictionaries(
            {
                "header": HEADER,
                "status": st.lists(
                    st.fixed_dictionaries(
                        {
                            "level": st.integers(0, 3),
                            "name": FRAME,
                            "message": FRAME,
                            "hardware_id": FRAME,
                            "values": st.lists(KV, max_size=3),
                        }
                    ),
                    max_size=3,
                ),
            }
        ),
    },
)


def ref_encoder(type_name):
    return serialize_dynamic(type_name, M.schema_text(type_name))[type_name]


def ref_decoder(type_name):
    return generate_dynamic(type_name, M.schema_text(type_name))[type_name]


def pick(msg, path):
    for part in path.split("."):
        msg = msg[part]
    return msg


# ------------------------------------------------------------------ definitions and schema text
def test_every_definition_is_verbatim_jazzy_text_and_parses():
    assert set(M.SUPPORTED_INPUT_TYPES) < set(M.SUPPORTED_OUTPUT_TYPES)
    for name in MSG_FILES:
        assert M.definition(name), name
    assert [f.name for f in M.definition("std_msgs/msg/Header")] == ["stamp", "frame_id"]
    cov = M.definition("geometry_msgs/msg/PoseWithCovariance")[1]
    assert (cov.type, cov.name, cov.array) == ("float64", "covariance", 36)
    status = M.definition("diagnostic_msgs/msg/DiagnosticArray")[1]
    assert (status.type, status.array) == ("diagnostic_msgs/msg/DiagnosticStatus", -1)
    assert [f.name for f in M.definition("sensor_msgs/msg/NavSatFix")][
        -1
    ] == "position_covariance_type"
    assert M.definition("geometry_msgs/msg/Quaternion")[3].default == "1"


def test_schema_text_has_no_blocks_for_primitive_only_types():
    for name in (
        "std_msgs/msg/Float64",
        "std_msgs/msg/Float32",
        "std_msgs/msg/Bool",
        "std_msgs/msg/String",
    ):
        assert M.schema_text(name) == MSG_FILES[name]


@pytest.mark.parametrize(
    "type_name, deps",
    [
        (
            "nav_msgs/msg/Odometry",
            [
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
                "std_msgs/Header",
                "builtin_interfaces/Time",
            ],
        ),
        (
            "diagnostic_msgs/msg/DiagnosticArray",
            [
                "diagnostic_msgs/DiagnosticStatus",
                "diagnostic_msgs/KeyValue",
                "std_msgs/Header",
                "builtin_interfaces/Time",
            ],
        ),
        (
            "std_msgs/msg/Float64MultiArray",
            ["std_msgs/MultiArrayLayout", "std_msgs/MultiArrayDimension"],
        ),
        (
            "sensor_msgs/msg/NavSatFix",
            ["sensor_msgs/NavSatStatus", "std_msgs/Header", "builtin_interfaces/Time"],
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            [
                "geometry_msgs/Wrench",
                "geometry_msgs/Vector3",
                "std_msgs/Header",
                "builtin_interfaces/Time",
            ],
        ),
    ],
)
def test_schema_text_follows_rosbag2_layout(type_name, deps):
    # rosbag2 LocalMessageDefinitionSource: root text, then for each dependency (sorted, depth
    # first, once) "\n" + 80 '=' + "\nMSG: pkg/Type\n" + its .msg text
    blocks = M.schema_text(type_name).split(DELIM)
    assert blocks[0] == MSG_FILES[type_name]
    assert [b.split("\n", 1)[0] for b in blocks[1:]] == deps
    for block in blocks[1:]:
        head, body = block.split("\n", 1)
        assert body == MSG_FILES[M.normalize_type(head)]


@pytest.mark.parametrize("type_name", M.SUPPORTED_OUTPUT_TYPES)
def test_schema_text_parses_with_mcap_ros2_and_matches_itself(type_name):
    assert type_name in generate_dynamic(type_name, M.schema_text(type_name))
    assert M.schema_mismatch(type_name, M.schema_text(type_name)) is None
    assert M.schema_mismatch(type_name, "") is None


def test_schema_mismatch_explains_the_difference():
    why = M.schema_mismatch("std_msgs/msg/Float64", "float32 data\n")
    assert "float32 data" in why and "float64 data" in why and "\n" not in why
    odd = M.schema_text("geometry_msgs/msg/Vector3Stamped").replace("float64 z", "float32 z")
    assert "geometry_msgs/msg/Vector3" in M.schema_mismatch(
        "geometry_msgs/msg/Vector3Stamped", odd
    )
    assert (
        M.schema_mismatch("std_msgs/msg/Float64", "# just a comment\nfloat64 data  # value\n")
        is None
    )


def test_normalize_type():
    assert M.normalize_type("std_msgs/Float64") == "std_msgs/msg/Float64"
    assert M.normalize_type("std_msgs/msg/Float64") == "std_msgs/msg/Float64"
    with pytest.raises(ValueError):
        M.normalize_type("Float64")


# ------------------------------------------------------------------ field paths
def test_numeric_field_paths():
    assert M.numeric_field_paths("std_msgs/msg/Float64") == ["data"]
    assert M.numeric_field_paths("std_msgs/msg/Bool") == ["data"]
    assert M.numeric_field_paths("geometry_msgs/msg/Vector3Stamped") == [
        "vector.x",
        "vector.y",
        "vector.z",
    ]
    assert M.numeric_field_paths("geometry_msgs/msg/TwistStamped")[0] == "twist.linear.x"
    assert "wrench.torque.z" in M.numeric_field_paths("geometry_msgs/msg/WrenchStamped")
    odom = M.numeric_field_paths("nav_msgs/msg/Odometry")
    assert odom[:3] == ["pose.pose.position.x", "pose.pose.position.y", "pose.pose.position.z"]
    assert (
        "pose.pose.orientation.w" in odom and "twist.twist.angular.z" in odom and len(odom) == 13
    )
    assert M.numeric_field_paths("sensor_msgs/msg/NavSatFix") == [
        "status.status",
        "status.service",
        "latitude",
        "longitude",
        "altitude",
        "position_covariance_type",
    ]
    for t in M.SUPPORTED_INPUT_TYPES:
        assert not any(p.startswith("header") for p in M.numeric_field_paths(t))


@pytest.mark.parametrize(
    "path",
    [
        "",
        "vector",
        "vector.w",
        "header.frame_id",
        "vector.x.y",
        "__class__",
        "vector.__dict__",
        "vector .x",
        "header.stamp.sec",
        "vector[0]",
    ],
)
def test_bad_field_paths_give_one_line_value_error_listing_valid_fields(path):
    with pytest.raises(ValueError) as err:
        M.validate_field_path("geometry_msgs/msg/Vector3Stamped", path)
    msg = str(err.value)
    assert "\n" not in msg and "vector.x, vector.y, vector.z" in msg


def test_unsupported_input_type_is_a_value_error():
    with pytest.raises(ValueError, match="supported"):
        M.numeric_field_paths("sensor_msgs/msg/Imu")
    with pytest.raises(ValueError, match="supported"):
        M.field_decoder("std_msgs/msg/String", "data")


# ------------------------------------------------------------------ encoding
@pytest.mark.parametrize("type_name", M.SUPPORTED_OUTPUT_TYPES)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_encode_is_byte_identical_to_mcap_ros2(type_name, data):
    msg = data.draw(OUTPUT_STRATEGIES[type_name])
    assert M.encode(type_name, msg) == ref_encoder(type_name)(msg)


def test_encode_shorthands_and_defaults():
    assert M.encode("std_msgs/msg/Float64", 1.5) == M.CDR_HEADER + struct.pack("<d", 1.5)
    assert M.encode("std_msgs/msg/Float64", {"data": 1.5}) == M.encode("std_msgs/msg/Float64", 1.5)
    assert M.encode("std_msgs/msg/String", "hi") == M.CDR_HEADER + struct.pack("<I", 3) + b"hi\0"
    arr = M.encode("std_msgs/msg/Float64MultiArray", np.array([1.0, 2.0]))
    assert ref_decoder("std_msgs/msg/Float64MultiArray")(arr).data == [1.0, 2.0]
    odom = ref_decoder("nav_msgs/msg/Odometry")(
        M.encode(
            "nav_msgs/msg/Odometry",
            {"header": {"stamp": 1_700_000_000_250_000_001, "frame_id": "odom"}},
        )
    )
    assert (odom.header.stamp.sec, odom.header.stamp.nanosec) == (1_700_000_000, 250_000_001)
    assert odom.pose.pose.orientation.w == 1.0  # .msg default
    fix = ref_decoder("sensor_msgs/msg/NavSatFix")(M.encode("sensor_msgs/msg/NavSatFix", {}))
    assert fix.status.status == -2  # NavSatStatus default
    with pytest.raises(ValueError):
        M.encode("sensor_msgs/msg/NavSatFix", {"position_covariance": [1.0]})


def test_encode_takes_objects_none_and_numpy_values_like_mappings():
    status = {
        "level": np.uint8(1),
        "name": "squeal",
        "message": "curve",
        "hardware_id": "hw",
        "values": [{"key": f"k{i}", "value": "v" * i} for i in range(6)],
    }
    as_dict = {
        "header": {"stamp": {"sec": 5, "nanosec": 6}, "frame_id": "abc"},
        "status": [status, {}],
    }
    as_objects = SimpleNamespace(
        header=SimpleNamespace(stamp=5_000_000_006, frame_id="abc"),
        status=(
            SimpleNamespace(
                **dict(status, values=[SimpleNamespace(**kv) for kv in status["values"]])
            ),
            SimpleNamespace(),
        ),
    )
    expected = ref_encoder("diagnostic_msgs/msg/DiagnosticArray")(
        dict(
            as_dict,
            status=[
                dict(status, level=1),
                {"level": 0, "name": "", "message": "", "hardware_id": "", "values": []},
            ],
        )
    )
    assert M.encode("diagnostic_msgs/msg/DiagnosticArray", as_dict) == expected
    assert M.encode("diagnostic_msgs/msg/DiagnosticArray", as_objects) == expected
    assert M.encode("nav_msgs/msg/Odometry", None) == M.encode("nav_msgs/msg/Odometry", {})
    assert M.encode("std_msgs/msg/Float64", np.float32(0.5)) == M.CDR_HEADER + struct.pack(
        "<d", 0.5
    )


def test_fixed_layout():
    assert M.fixed_layout("std_msgs/msg/Float64").itemsize == 12
    assert M.fixed_layout("std_msgs/msg/Bool").itemsize == 5
    assert M.fixed_layout("std_msgs/msg/String") is None
    assert M.fixed_layout("geometry_msgs/msg/Vector3Stamped") is None


# ------------------------------------------------------------------ field decoding
@pytest.mark.parametrize("type_name", M.SUPPORTED_INPUT_TYPES)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_field_decoder_reads_every_field_of_mcap_ros2_payloads(type_name, data):
    """Both ways of reading: one payload (decode) and a column of payloads (decode_many)."""
    msg = data.draw(INPUT_STRATEGIES[type_name])
    payload = ref_encoder(type_name)(msg)
    for path in M.numeric_field_paths(type_name):
        decoder = M.field_decoder(type_name, path)
        expected = float(pick(msg, path))
        s = msg["header"]["stamp"] if "header" in msg else None
        for stamp, value in (decoder.decode(payload), decode_as_column(decoder, payload)):
            assert value == expected or (math.isnan(value) and math.isnan(expected)), path
            assert stamp == (None if s is None else s["sec"] * 1_000_000_000 + s["nanosec"])


def decode_as_column(decoder, payload):
    """decode_many of ``payload`` alone: (stamp, value), or None where it is not decoded."""
    buf = np.frombuffer(payload + bytes(16), np.uint8)
    stamp, values, n_ok = decoder.decode_many(buf, np.zeros(1, np.int64), np.array([len(payload)]))
    if n_ok < 1:
        return None
    return (None if stamp is None else int(stamp[0])), float(values[0])


@settings(max_examples=300, deadline=None)
@given(
    type_name=st.sampled_from(M.SUPPORTED_INPUT_TYPES),
    kind=st.sampled_from([0x0000, 0x0001, 0x0006, 0x0007, 0x0003]),
    body=st.binary(max_size=160),
    data=st.data(),
)
def test_one_payload_and_a_column_decode_any_bytes_alike(type_name, kind, body, data):
    """Same values, same stamps, same payloads rejected, whatever the bytes."""
    decoder = M.field_decoder(
        type_name, data.draw(st.sampled_from(M.numeric_field_paths(type_name)))
    )
    payload = kind.to_bytes(2, "big") + b"\0\0" + body
    try:
        one = decoder.decode(payload)
    except ValueError:
        one = None
    assert repr(one) == repr(decode_as_column(decoder, payload))  # repr: NaN and -0.0 exactly


def test_decode_many_is_vectorised_and_reports_the_first_malformed_payload():
    dec = M.field_decoder("geometry_msgs/msg/Vector3Stamped", "vector.z")
    enc = ref_encoder("geometry_msgs/msg/Vector3Stamped")
    payloads = [
        enc(
            {
                "header": {"stamp": {"sec": i, "nanosec": 7}, "frame_id": "f" * i},
                "vector": {"x": 0.0, "y": 0.0, "z": i / 4},
            }
        )
        for i in range(9)
    ]
    payloads[6] = payloads[6][:-3]  # cut short
    buf = np.frombuffer(b"".join(payloads), np.uint8)
    size = np.array([len(p) for p in payloads])
    start = np.cumsum(size) - size
    stamp, value, n_ok = dec.decode_many(buf, start, size)
    assert n_ok == 6
    assert value[:6].tolist() == [i / 4 for i in range(6)]
    assert stamp[:6].tolist() == [i * 1_000_000_000 + 7 for i in range(6)]


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\x00\x01",
        b"\x00\x00\x00\x00" + bytes(7),  # big-endian, short
        b"\x00\x01\x00\x00" + bytes(7),
    ],
)
def test_decode_rejects_malformed_payloads(payload):
    with pytest.raises(ValueError):
        M.field_decoder("std_msgs/msg/Float64", "data").decode(payload)


def test_bool_decodes_as_zero_or_one():
    dec = M.field_decoder("std_msgs/msg/Bool", "data")
    assert dec.decode(M.CDR_HEADER + b"\x01")[1] == 1.0
    assert dec.decode(M.CDR_HEADER + b"\x00")[1] == 0.0
    assert dec.decode(M.CDR_HEADER + b"\x07")[1] == 1.0


def vector3_stamped(kind: int, big: bool, max_align: int, frame: bytes = b"abcd") -> bytes:
    """A Vector3Stamped payload (stamp 7 s + 9 ns, x, y, z = 1.5, -2.25, 3.0) built by hand for one
    encapsulation."""
    order = ">" if big else "<"
    body = struct.pack(order + "iII", 7, 9, len(frame) + 1) + frame + b"\0"
    body += bytes(-len(body) % max_align)  # a float64 aligns to min(8, max_align)
    return kind.to_bytes(2, "big") + b"\0\0" + body + struct.pack(order + "3d", 1.5, -2.25, 3.0)


@pytest.mark.parametrize(
    "kind, big, max_align",
    [(0x0000, True, 8), (0x0001, False, 8), (0x0006, True, 4), (0x0007, False, 4)],
)
def test_big_endian_cdr_and_plain_xcdr2_decode(kind, big, max_align):
    payload = vector3_stamped(kind, big, max_align)
    assert (
        len(payload) == 4 + (24 if max_align == 8 else 20) + 24
    )  # XCDR2 aligns the doubles to 4: 4 bytes less
    for path, value in (("vector.x", 1.5), ("vector.y", -2.25), ("vector.z", 3.0)):
        assert M.field_decoder("geometry_msgs/msg/Vector3Stamped", path).decode(payload) == (
            7_000_000_009,
            value,
        )
    assert M.field_decoder("std_msgs/msg/Float64", "data").decode(
        kind.to_bytes(2, "big") + bytes(2) + struct.pack(">d" if big else "<d", 0.125)
    ) == (None, 0.125)


def test_a_mix_of_encapsulations_decodes_in_one_call():
    payloads = [
        vector3_stamped(kind, big, align)
        for kind, big, align in ((1, False, 8), (0, True, 8), (7, False, 4))
    ]
    buf = np.frombuffer(b"".join(payloads) + bytes(8), np.uint8)
    sizes = np.array([len(p) for p in payloads])
    stamp, value, n_ok = M.field_decoder(
        "geometry_msgs/msg/Vector3Stamped", "vector.z"
    ).decode_many(buf, np.cumsum(sizes) - sizes, sizes)
    assert n_ok == 3 and value.tolist() == [3.0] * 3 and stamp.tolist() == [7_000_000_009] * 3


@pytest.mark.parametrize(
    "kind, name",
    [(0x0003, "PL_CDR_LE"), (0x0009, "D_CDR2_LE"), (0x000B, "PL_CDR2_LE"), (0x0101, "unknown")],
)
def test_other_encapsulations_are_named_in_one_line(kind, name):
    with pytest.raises(ValueError) as error:
        M.field_decoder("std_msgs/msg/Float64", "data").decode(kind.to_bytes(2, "big") + bytes(10))
    assert f"uses CDR encapsulation 0x{kind:04x} ({name}), which is not decoded" in str(
        error.value
    )
    assert "0x0000 CDR_BE" in str(error.value) and "\n" not in str(error.value)
