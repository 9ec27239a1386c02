"""Bags as other writers make them: the mcap package's Writer in its option combinations,
mcap_ros2, rosbag2 directories written by hand (file and message compression), big-endian CDR,
XCDR2 -- and the CRC checks."""

import io
import struct

import pytest
import yaml
import zstandard
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2._cdr import CdrWriter, EncapsulationKind
from mcap_ros2.writer import Writer as Ros2Writer

from squeal_ros.bag import BagCorruptError, iter_messages, iter_samples, open_bag
from squeal_ros.bag.messages import encode, schema_text

F64 = "std_msgs/msg/Float64"
T0 = 1_780_300_800_000_000_000
COUNT = 60


def value(k):
    return 0.25 * k - 3.0


def payloads(kind=EncapsulationKind.CDR_LE):
    """Float64 CDR payloads written by mcap_ros2's CDR writer (an implementation independent of
    ours)."""
    out = []
    for k in range(COUNT):
        buffer = io.BytesIO()
        CdrWriter(buffer, kind=kind).write_float64(value(k))
        out.append(buffer.getvalue())
    return out


def mcap_file(path, data=None, topic="/x", **options):
    """COUNT Float64 messages on ``topic`` written by the mcap package's Writer with
    ``options``."""
    with open(path, "wb") as f:
        writer = McapWriter(f, chunk_size=256, **options)
        writer.start("ros2", "test")
        schema = writer.register_schema(F64, "ros2msg", schema_text(F64).encode())
        channel = writer.register_channel(topic, "cdr", schema)
        for k, payload in enumerate(data or payloads()):
            writer.add_message(channel, T0 + k * 1000, payload, T0 + k * 1000 - 7, sequence=k)
        writer.finish()
    return path


def values_read(bag, topic="/x"):
    return [(s.log_time_ns, s.value) for s in iter_samples(bag, {"x": (topic, F64, "data")})]


EXPECTED = [(T0 + k * 1000, value(k)) for k in range(COUNT)]


@pytest.mark.parametrize(
    "compression", [CompressionType.NONE, CompressionType.LZ4, CompressionType.ZSTD]
)
@pytest.mark.parametrize("chunked", [True, False])
@pytest.mark.parametrize("repeat_schemas", [True, False])
def test_every_mcap_writer_option_combination_reads(
    tmp_path, compression, chunked, repeat_schemas
):
    bag = mcap_file(
        tmp_path / "x.mcap",
        compression=compression,
        use_chunking=chunked,
        repeat_schemas=repeat_schemas,
        enable_data_crcs=True,
    )
    assert (
        open_bag(bag).topics["/x"].type == F64
    )  # a summary without schemas: taken from the data section
    assert values_read(bag) == EXPECTED
    messages = list(iter_messages(bag))
    assert [(m.topic, m.sequence, m.log_time_ns, m.publish_time_ns, m.data) for m in messages] == [
        ("/x", k, T0 + k * 1000, T0 + k * 1000 - 7, p) for k, p in enumerate(payloads())
    ]


@pytest.mark.parametrize(
    "options",
    [
        {"repeat_channels": False},
        {"use_statistics": False},
        {"use_summary_offsets": False},
        {"index_types": IndexType.NONE},
        {"repeat_schemas": False, "repeat_channels": False},
    ],
)
def test_summaries_of_every_shape_read(tmp_path, options):
    assert values_read(mcap_file(tmp_path / "x.mcap", **options)) == EXPECTED


def test_mcap_ros2_writer(tmp_path):
    with open(tmp_path / "r.mcap", "wb") as f:
        writer = Ros2Writer(f, chunk_size=512)
        schema = writer.register_msgdef(F64, "float64 data")
        for k in range(COUNT):
            writer.write_message(
                "/x",
                schema,
                {"data": value(k)},
                log_time=T0 + k * 1000,
                publish_time=T0 + k * 1000,
            )
        writer.finish()
    assert values_read(tmp_path / "r.mcap") == EXPECTED


def test_topics_without_a_leading_slash_read_under_their_name(tmp_path):
    bag = mcap_file(tmp_path / "x.mcap", topic="angle_of_attack")
    assert (
        list(open_bag(bag).topics) == ["angle_of_attack"]
        and values_read(bag, "angle_of_attack") == EXPECTED
    )


def test_big_endian_cdr_decodes(tmp_path):
    bag = mcap_file(tmp_path / "be.mcap", payloads(EncapsulationKind.CDR_BE))
    assert values_read(bag) == EXPECTED


def test_parameter_list_cdr_is_named_in_one_line(tmp_path):
    data = [b"\x00\x0b\x00\x00" + struct.pack("<d", value(k)) for k in range(COUNT)]  # PL_CDR2_LE
    bag = mcap_file(tmp_path / "pl.mcap", data)
    with pytest.raises(BagCorruptError) as error:
        values_read(bag)
    message = str(error.value)
    assert (
        "(/x) uses CDR encapsulation 0x000b (PL_CDR2_LE), which is not decoded" in message
        and "\n" not in message
    )


def rosbag2_dir(path, files, mode="", compression=""):
    path.mkdir()
    (path / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "version": 9,
                    "storage_identifier": "mcap",
                    "relative_file_paths": files,
                    "compression_mode": mode,
                    "compression_format": compression,
                }
            }
        )
    )
    return path


def test_rosbag2_file_compression(tmp_path):
    """`ros2 bag record --compression-mode file --compression-format zstd`: x_0.mcap.zstd listed in
    metadata.yaml."""
    bag = rosbag2_dir(tmp_path / "run", ["run_0.mcap.zstd"], "FILE", "zstd")
    raw = mcap_file(tmp_path / "plain.mcap", compression=CompressionType.NONE).read_bytes()
    (bag / "run_0.mcap.zstd").write_bytes(zstandard.ZstdCompressor().compress(raw))
    assert values_read(bag) == EXPECTED and len(list(iter_messages(bag))) == COUNT


def test_rosbag2_file_compression_cut_short_reads_what_decompresses(tmp_path):
    bag = rosbag2_dir(tmp_path / "run", ["run_0.mcap.zstd"], "FILE", "zstd")
    many = payloads() * 60  # 3 600 messages, 155 kB: two zstd blocks
    raw = mcap_file(
        tmp_path / "plain.mcap", many, compression=CompressionType.NONE, use_chunking=False
    ).read_bytes()
    compressed = zstandard.ZstdCompressor().compress(raw)
    (bag / "run_0.mcap.zstd").write_bytes(compressed[:-50])  # inside the last block
    read = []
    with pytest.raises(
        BagCorruptError,
        match="run_0.mcap.zstd: zstd file compression: the zstd data ends inside a frame",
    ):
        read.extend(iter_messages(bag))
    assert 1000 < len(read) < len(many) and [m.data for m in read] == many[: len(read)]
    (bag / "run_0.mcap.zstd").write_bytes(compressed[:100])  # nothing decompresses
    with pytest.raises(
        BagCorruptError,
        match="the file is damaged: zstd file compression: the zstd data ends inside a frame",
    ):
        list(iter_messages(bag))


def test_rosbag2_message_compression(tmp_path):
    """`--compression-mode message`: every payload zstd-compressed, compression_mode MESSAGE in
    metadata.yaml."""
    bag = rosbag2_dir(tmp_path / "run", ["run_0.mcap"], "MESSAGE", "zstd")
    compress = zstandard.ZstdCompressor().compress
    mcap_file(bag / "run_0.mcap", [compress(p) for p in payloads()])
    assert values_read(bag) == EXPECTED
    assert [m.data for m in iter_messages(bag)] == payloads()  # yielded decompressed


def test_data_section_crc_mismatch_is_damage_with_its_offset(tmp_path):
    bag = mcap_file(tmp_path / "x.mcap", use_chunking=False, enable_data_crcs=True)
    raw = bytearray(bag.read_bytes())
    data_end = raw.rindex(b"\x0f\x04\x00\x00\x00\x00\x00\x00\x00")  # DataEnd, 4 bytes of content
    raw[data_end - 100] ^= 0x40  # inside the last message's payload
    bag.write_bytes(raw)
    with pytest.raises(
        BagCorruptError, match=f"data section fails its CRC check \\(DataEnd at offset {data_end}"
    ) as error:
        assert len(list(iter_messages(bag))) == COUNT  # everything is yielded first
    assert error.value.offset == data_end


def test_attachment_crc_mismatch_is_damage_with_its_offset(tmp_path):
    with open(tmp_path / "a.mcap", "wb") as f:
        writer = McapWriter(f)
        writer.start("ros2", "test")
        writer.add_attachment(T0, T0, "wheel.yaml", "text/yaml", b"modes: 12\n")
        writer.finish()
    raw = bytearray((tmp_path / "a.mcap").read_bytes())
    at = raw.index(b"modes: 12")
    raw[at] ^= 0x01
    (tmp_path / "a.mcap").write_bytes(raw)
    attachment = raw.index(b"\x09", 8)  # the first record after the Header
    with pytest.raises(
        BagCorruptError, match=f"the attachment at offset {attachment} fails its CRC check"
    ) as error:
        list(iter_messages(tmp_path / "a.mcap"))
    assert error.value.offset == attachment


def test_iter_messages_yields_up_to_the_damage(tmp_path):
    bag = mcap_file(tmp_path / "x.mcap", compression=CompressionType.NONE)
    raw = bag.read_bytes()
    bag.write_bytes(raw[: len(raw) // 2])
    read = []
    with pytest.raises(BagCorruptError, match="truncated"):
        read.extend(iter_messages(bag))
    assert 0 < len(read) < COUNT and [m.sequence for m in read] == list(range(len(read)))
    assert [m.data for m in read] == payloads()[: len(read)]


def test_iter_messages_of_a_bag_without_messages_yields_none(tmp_path):
    with open(tmp_path / "e.mcap", "wb") as f:
        writer = McapWriter(f)
        writer.start("ros2", "test")
        writer.finish()
    assert list(iter_messages(tmp_path / "e.mcap")) == []
    assert encode(F64, 1.0) == payloads()[0][:4] + struct.pack("<d", 1.0)  # our CDR is mcap_ros2's


def test_iter_messages_reads_the_other_files_of_a_split_bag_past_a_damaged_one(tmp_path):
    bag = rosbag2_dir(tmp_path / "run", ["run_0.mcap", "run_1.mcap"])
    (bag / "run_0.mcap").write_bytes(b"\x89MCA")
    mcap_file(bag / "run_1.mcap")
    read = []
    with pytest.raises(BagCorruptError) as error:
        read.extend(iter_messages(bag))
    assert [m.data for m in read] == payloads()
    assert str(error.value) == (
        f"{bag / 'run_0.mcap'}: the file is damaged: "
        "truncated after 4 bytes, inside the MCAP magic; "
        "the bag's other files were read"
    )
