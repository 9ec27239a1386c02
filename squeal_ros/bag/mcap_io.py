"""Minimal MCAP record layer (https://mcap.dev/spec) shared by the reader and the writer."""

from __future__ import annotations

import struct

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = (
    0x01,
    0x02,
    0x03,
    0x04,
    0x05,
    0x06,
)
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 0x07, 0x08, 0x09, 0x0A
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = (
    0x0B,
    0x0C,
    0x0D,
    0x0E,
    0x0F,
)
OP_NAMES = {
    1: "Header",
    2: "Footer",
    3: "Schema",
    4: "Channel",
    5: "Message",
    6: "Chunk",
    7: "MessageIndex",
    8: "ChunkIndex",
    9: "Attachment",
    10: "AttachmentIndex",
    11: "Statistics",
    12: "Metadata",
    13: "MetadataIndex",
    14: "SummaryOffset",
    15: "DataEnd",
}

RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # + channel_id, sequence, log_time, publish_time
CHUNK_HEAD = struct.Struct("<QQQI")  # start, end, uncompressed_size, uncompressed_crc
FOOTER = struct.Struct("<QQI")
U16, U32, U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


def op_name(op: int) -> str:
    return OP_NAMES.get(op, f"opcode 0x{op:02x}")


# ---------------------------------------------------------------- encoding
def record(op: int, content: bytes) -> bytes:
    return RECORD_HEAD.pack(op, len(content)) + content


def s(text: str) -> bytes:
    data = text.encode("utf-8")
    return U32.pack(len(data)) + data


def b32(data: bytes) -> bytes:
    return U32.pack(len(data)) + data


def str_map(m: dict[str, str]) -> bytes:
    return b32(b"".join(s(k) + s(v) for k, v in sorted(m.items())))


def u16_u64_map(m: dict[int, int]) -> bytes:
    return b32(b"".join(struct.pack("<HQ", k, v) for k, v in sorted(m.items())))


def schema_record(sid: int, name: str, encoding: str, data: bytes) -> bytes:
    return record(OP_SCHEMA, U16.pack(sid) + s(name) + s(encoding) + b32(data))


def channel_record(
    cid: int, sid: int, topic: str, encoding: str, metadata: dict[str, str]
) -> bytes:
    return record(
        OP_CHANNEL, struct.pack("<HH", cid, sid) + s(topic) + s(encoding) + str_map(metadata)
    )


# ---------------------------------------------------------------- decoding
class Cursor:
    """Reads MCAP primitives from ``buf[pos:end]``; raises ValueError past ``end``."""

    def __init__(self, buf, pos: int = 0, end: int | None = None):
        self.buf, self.pos, self.end = buf, pos, len(buf) if end is None else end

    def take(self, n: int):
        if n < 0 or self.pos + n > self.end:
            raise ValueError("field runs past the end of its record")
        p = self.pos
        self.pos = p + n
        return self.buf[p : p + n]

    def u16(self) -> int:
        return U16.unpack(self.take(2))[0]

    def u32(self) -> int:
        return U32.unpack(self.take(4))[0]

    def u64(self) -> int:
        return U64.unpack(self.take(8))[0]

    def str(self) -> str:
        return bytes(self.take(self.u32())).decode("utf-8")

    def bytes32(self) -> bytes:
        return bytes(self.take(self.u32()))

    def str_map(self) -> dict[str, str]:
        n = self.u32()
        sub = Cursor(self.buf, self.pos, self.pos + n)
        if sub.end > self.end:
            raise ValueError("map runs past the end of its record")
        out = {}
        while sub.pos < sub.end:
            k = sub.str()
            out[k] = sub.str()
        self.pos = sub.end
        return out

    def u16_u64_map(self) -> dict[int, int]:
        data = self.take(self.u32())
        if len(data) % 10:
            raise ValueError("malformed uint16->uint64 map")
        return {k: v for k, v in struct.iter_unpack("<HQ", data)}


def parse_schema(content) -> tuple[int, str, str, bytes]:
    c = Cursor(content)
    return c.u16(), c.str(), c.str(), c.bytes32()


def parse_channel(content) -> tuple[int, int, str, str, dict[str, str]]:
    c = Cursor(content)
    return c.u16(), c.u16(), c.str(), c.str(), c.str_map()


# ---------------------------------------------------------------- chunk compression
def compressor(name: str, level: int | None = None):
    """bytes -> bytes for the well-known MCAP chunk compressions ('' , 'zstd', 'lz4')."""
    if name == "":
        return bytes
    if name == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=1 if level is None else level).compress
    if name == "lz4":
        import lz4.frame

        return lambda data: lz4.frame.compress(data, compression_level=level or 0)
    raise ValueError(f"unsupported chunk compression {name!r} (use 'zstd', 'lz4' or '')")


def decompress(name: str, data, size: int, partial: bool = False) -> bytes:
    """Decompress a chunk's records.  With ``partial`` (truncated chunk) return what decodes."""
    if name == "":
        return bytes(data)
    if name == "zstd":
        import zstandard

        if partial:
            try:
                return zstandard.ZstdDecompressor().decompressobj().decompress(bytes(data))
            except zstandard.ZstdError:
                return b""
        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if name == "lz4":
        import lz4.frame

        if partial:
            dec = lz4.frame.LZ4FrameDecompressor()
            try:
                return dec.decompress(bytes(data))
            except RuntimeError:
                return b""
        return lz4.frame.decompress(bytes(data))
    raise ValueError(f"unsupported chunk compression {name!r}")


def decompress_whole(name: str, data) -> bytes:
    """One standalone zstd/lz4 frame of unknown size (rosbag2 message compression); ValueError if
    cut short."""
    if name == "zstd":
        import zstandard

        decompressor = zstandard.ZstdDecompressor().decompressobj()
        out = decompressor.decompress(bytes(data))
        if not decompressor.eof:
            raise ValueError("the zstd frame ends early")
        return out
    if name == "lz4":
        import lz4.frame

        return lz4.frame.decompress(bytes(data))
    raise ValueError(f"unsupported compression {name!r}")


def decompress_file(name: str, source, target) -> str | None:
    """Copy the zstd-compressed file object ``source`` decompressed into ``target`` (rosbag2 file
    compression), block by block; why it stopped early (damage), else None."""
    if name != "zstd":
        return f"unsupported file compression {name!r} (rosbag2 writes 'zstd')"
    import zstandard

    decompressor, in_frame, read = zstandard.ZstdDecompressor().decompressobj(), False, 0
    try:
        while block := source.read(1 << 20):
            read += len(block)
            while block:
                target.write(decompressor.decompress(block))
                in_frame, block = not decompressor.eof, b""
                if decompressor.eof:  # the next frame, if any, starts in what is left
                    block = decompressor.unused_data
                    decompressor = zstandard.ZstdDecompressor().decompressobj()
    except zstandard.ZstdError as error:
        return f"zstd data does not decompress after {read} compressed bytes ({error})"
    if read == 0:
        return "the compressed file is empty (0 bytes)"
    if in_frame:
        return f"the zstd data ends inside a frame after {read} bytes (truncated)"
    return None
