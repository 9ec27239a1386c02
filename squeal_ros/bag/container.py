"""MCAP container parsing shared by every reader of squeal_ros.bag: structure scan and chunk
loading.

:func:`scan_file` walks the top-level records of one .mcap file with seeks only (chunk
payloads are skipped) and returns its segments -- chunks, plus runs of records lying outside
chunks -- with their start times and message-index locations, the summary if it is sound,
and the first damage found.  :func:`load_segment` reads and decompresses one segment,
salvaging the readable prefix of a truncated chunk.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from . import mcap_io as mc
from .errors import BagCorruptError, BagEmptyError, BagNotMcapError

_LOOSE_MAX = 1 << 20  # bytes of out-of-chunk records grouped into one segment


@dataclass(slots=True)
class Segment:
    offset: int  # file offset of the (first) record
    start_time: int  # earliest log time (chunk header / out-of-chunk messages)
    data_offset: int  # where the records (compressed for chunks) start
    data_len: int  # bytes available from data_offset
    chunk: bool = True
    compression: str = ""
    uncompressed_size: int = 0
    crc: int = 0
    truncated: bool = False  # chunk cut by the end of the file
    index: dict[int, tuple[int, int]] = field(default_factory=dict)  # channel -> (offset, len)
    index_complete: bool = False  # the run of MessageIndex records after the chunk ended intact

    @property
    def where(self) -> str:
        """The segment in messages: ``chunk at offset N`` or ``records at offset N``."""
        return (
            f"chunk at offset {self.offset}" if self.chunk else f"records at offset {self.offset}"
        )

    @property
    def indexed(self) -> bool:
        """True if the message indexes can be trusted to list every message of the chunk."""
        return bool(self.index) and self.index_complete and not self.truncated


@dataclass
class FileScan:
    path: str  # the file as named in messages
    size: int
    data_path: str = ""  # the file read ("" = path; a decompressed copy for file compression)
    message_compression: str = ""  # rosbag2 compression_mode MESSAGE: each payload compressed
    segments: list[Segment] = field(default_factory=list)
    schemas: dict[int, tuple[str, str, bytes]] = field(
        default_factory=dict
    )  # id -> name, enc, data
    channels: dict[int, tuple[str, int, str]] = field(
        default_factory=dict
    )  # id -> topic, schema, enc
    counts: dict[int, int] | None = None  # from a sound Statistics record
    time_range: tuple[int, int] | None = None
    damage: tuple[int, str] | None = None  # (offset, what) of the first damage
    note: tuple[int, str] | None = None  # damage reported last: no data lost on its account


class Damage(Exception):
    def __init__(self, offset: int, what: str):
        super().__init__(what)
        self.offset, self.what = offset, what


def scan_file(path: str, data_path: str = "") -> FileScan:
    """The structure of the MCAP file ``data_path`` (default ``path``), named ``path`` in
    messages."""
    with open(data_path or path, "rb") as f:
        f.seek(0, 2)
        size = f.tell()
        f.seek(0)
        magic = f.read(8)
        if size == 0:
            raise BagEmptyError(f"{path} is empty (0 bytes)")
        if magic != mc.MAGIC:
            if mc.MAGIC.startswith(magic):
                raise BagCorruptError(
                    f"{path}: truncated after {size} bytes, inside the MCAP magic", path, size
                )
            raise BagNotMcapError(f"{path} is not an MCAP file (it starts with {magic!r})")
        scan = FileScan(path, size, data_path or path)
        try:
            _walk_top_level(f, scan)
        except Damage as d:
            scan.damage = (d.offset, d.what)
        return scan


def _walk_top_level(f, scan: FileScan) -> None:
    size, pos, prev_op = scan.size, 8, 0
    loose: Segment | None = None
    in_summary, summary = False, {"schemas": {}, "channels": {}, "stats": None, "chunks": {}}
    while True:
        if pos == size:
            raise Damage(pos, f"file ends at offset {pos} without a footer (truncated)")
        f.seek(pos)
        head = f.read(9)
        if len(head) < 9:
            raise Damage(pos, f"file ends inside the record header at offset {pos} (truncated)")
        op, length = mc.RECORD_HEAD.unpack(head)
        end = pos + 9 + length
        if op == 0:
            raise Damage(pos, f"invalid record opcode 0x00 at offset {pos} (garbage bytes?)")
        if (
            end <= size
            and op != mc.OP_MESSAGE_INDEX
            and prev_op in (mc.OP_CHUNK, mc.OP_MESSAGE_INDEX)
            and scan.segments
            and scan.segments[-1].chunk
        ):
            scan.segments[-1].index_complete = True
        if end > size:
            if op == mc.OP_CHUNK and not in_summary:
                seg = _chunk_segment(f, pos, size, size)
                if seg is not None:
                    seg.truncated = True
                    scan.segments.append(seg)
            raise Damage(
                pos,
                f"{mc.op_name(op)} record at offset {pos} claims {length} bytes but the "
                f"file ends {size - pos - 9} bytes later (truncated or garbage)",
            )
        if op in (mc.OP_SCHEMA, mc.OP_CHANNEL, mc.OP_MESSAGE) and not in_summary:
            if loose is None or pos - loose.offset > _LOOSE_MAX:
                loose = Segment(pos, 2**63 - 1, pos, 0, chunk=False)
                scan.segments.append(loose)
            loose.data_len = end - loose.offset
            if op == mc.OP_MESSAGE:
                if length < 22:
                    raise Damage(
                        pos, f"Message record at offset {pos} is only {length} bytes long"
                    )
                loose.start_time = min(loose.start_time, mc.U64.unpack(f.read(8 + 6)[6:])[0])
        else:
            loose = None
        if op == mc.OP_CHUNK and not in_summary:
            seg = _chunk_segment(f, pos, end, size)
            if seg is None:
                raise Damage(pos, f"Chunk record at offset {pos} has a malformed header")
            scan.segments.append(seg)
        elif (
            op == mc.OP_MESSAGE_INDEX
            and prev_op in (mc.OP_CHUNK, mc.OP_MESSAGE_INDEX)
            and length >= 6
        ):
            if scan.segments and scan.segments[-1].chunk:
                cid = mc.U16.unpack(f.read(2))[0]
                scan.segments[-1].index[cid] = (pos, 9 + length)
        elif op == mc.OP_DATA_END:
            in_summary = True
            if length >= 4:
                _check_data_crc(f, scan, pos, mc.U32.unpack(f.read(4))[0])
        elif op == mc.OP_ATTACHMENT and not in_summary:
            _check_attachment(f, scan, pos, length)
        elif (
            in_summary
            and op in (mc.OP_SCHEMA, mc.OP_CHANNEL, mc.OP_STATISTICS, mc.OP_CHUNK_INDEX)
            and length < 1 << 24
        ):
            _summary_record(op, f.read(length), summary, pos)
        elif op == mc.OP_FOOTER:
            _footer(f, scan, pos, end, summary)
            return
        prev_op, pos = op, end


def _record_damage(scan: FileScan, offset: int, what: str) -> None:
    """A CRC mismatch: damage without a known place in the records, reported after everything
    readable was read unless more precise damage is found (the first is kept)."""
    scan.note = scan.note or (offset, what)


def _check_data_crc(f, scan: FileScan, pos: int, stored: int) -> None:
    """The DataEnd record's CRC of every byte before it (0: none stored)."""
    if not stored:
        return
    f.seek(0)
    crc, left = 0, pos
    while left:
        block = f.read(min(left, 1 << 16))
        crc, left = zlib.crc32(block, crc), left - len(block)
    if crc != stored:
        _record_damage(
            scan,
            pos,
            f"the data section fails its CRC check (DataEnd at offset {pos}: stored "
            f"0x{stored:08x}, computed 0x{crc:08x})",
        )


def _check_attachment(f, scan: FileScan, pos: int, length: int) -> None:
    """An Attachment record's CRC of its fields before it (0: none stored)."""
    content = f.read(length)
    try:
        c = mc.Cursor(content, 16)  # log and create time
        c.str(), c.str()  # name, media type
        c.take(c.u64())  # data
        fields, stored = c.pos, c.u32()
    except (ValueError, UnicodeDecodeError):
        _record_damage(scan, pos, f"malformed Attachment record at offset {pos}")
        return
    if stored and zlib.crc32(content[:fields]) != stored:
        _record_damage(
            scan,
            pos,
            f"the attachment at offset {pos} fails its CRC check (stored 0x{stored:08x}, "
            f"computed 0x{zlib.crc32(content[:fields]):08x})",
        )


def _chunk_segment(f, pos: int, end: int, size: int) -> Segment | None:
    f.seek(pos + 9)
    head = f.read(mc.CHUNK_HEAD.size + 4)
    if len(head) < mc.CHUNK_HEAD.size + 4:
        return None
    start, _end, usize, crc = mc.CHUNK_HEAD.unpack_from(head)
    clen = mc.U32.unpack_from(head, mc.CHUNK_HEAD.size)[0]
    if clen > 64:
        return None
    rest = f.read(clen + 8)
    if len(rest) < clen + 8:
        return None
    try:
        compression = rest[:clen].decode()
    except UnicodeDecodeError:
        return None
    data_len = mc.U64.unpack_from(rest, clen)[0]
    data_offset = pos + 9 + mc.CHUNK_HEAD.size + 4 + clen + 8
    if data_offset + data_len > end and end != size:
        return None
    return Segment(
        pos, start, data_offset, min(data_len, size - data_offset), True, compression, usize, crc
    )


def _summary_record(op: int, content: bytes, summary: dict, pos: int) -> None:
    try:
        if op == mc.OP_SCHEMA:
            sid, name, enc, data = mc.parse_schema(content)
            summary["schemas"][sid] = (name, enc, data)
        elif op == mc.OP_CHANNEL:
            cid, sid, topic, enc, _meta = mc.parse_channel(content)
            summary["channels"][cid] = (topic, sid, enc)
        elif op == mc.OP_CHUNK_INDEX:
            c = mc.Cursor(content, 16)  # skip message start/end time
            offset = c.u64()
            c.u64()  # chunk length
            summary["chunks"][offset] = c.u16_u64_map()
        else:
            c = mc.Cursor(content, 42)
            count, _s, _c, _a, _m, _ch, t0, t1 = struct.unpack_from("<QHIIIIQQ", content)
            summary["stats"] = (count, t0, t1, c.u16_u64_map())
    except (ValueError, struct.error, UnicodeDecodeError) as exc:
        raise Damage(
            pos, f"malformed {mc.op_name(op)} record in the summary at offset {pos} ({exc})"
        ) from exc


def _footer(f, scan: FileScan, pos: int, end: int, summary: dict) -> None:
    f.seek(pos + 9)
    summary_start, _offsets, crc = mc.FOOTER.unpack(f.read(mc.FOOTER.size))
    f.seek(end)
    if f.read(8) != mc.MAGIC:
        raise Damage(
            end, f"footer at offset {pos} is not followed by the closing magic (truncated?)"
        )
    if end + 8 != scan.size:
        raise Damage(end + 8, f"{scan.size - end - 8} unexpected bytes after the closing magic")
    if crc and summary_start:
        f.seek(summary_start)
        if zlib.crc32(f.read(pos + 9 + 16 - summary_start)) != crc:
            raise Damage(
                summary_start, f"summary section at offset {summary_start} fails its CRC check"
            )
    listed = summary["chunks"]  # the (CRC-checked) summary vouches for the chunks we found
    found = {seg.offset for seg in scan.segments if seg.chunk}
    if listed and set(listed) != found:
        missing = min(set(listed) ^ found)
        scan.segments = [seg for seg in scan.segments if seg.offset < missing]
        raise Damage(
            missing,
            f"the chunk at offset {missing} listed in the summary is damaged or "
            "missing (garbage bytes?)"
            if missing in listed
            else f"record at offset "
            f"{missing} looks like a chunk the summary does not list (garbage bytes?)",
        )
    for seg in scan.segments:
        mine = {c: loc[0] for c, loc in seg.index.items()}
        if seg.chunk and listed and listed[seg.offset] != mine:
            seg.index_complete = False
            scan.note = scan.note or (
                seg.offset,
                f"the message indexes after the chunk at offset "
                f"{seg.offset} disagree with the summary (the chunk itself was read)",
            )
    schemas_listed = all(
        sid == 0 or sid in summary["schemas"] for _t, sid, _e in summary["channels"].values()
    )
    if summary["stats"] is not None and summary["channels"] and schemas_listed:
        count, t0, t1, counts = summary["stats"]
        scan.schemas, scan.channels = summary["schemas"], summary["channels"]
        scan.counts = {cid: counts.get(cid, 0) for cid in scan.channels}
        scan.time_range = (t0, t1) if count else None


def load_segment(f, seg: Segment) -> bytes:
    """Records of ``seg`` (decompressed).  Raises Damage for a broken chunk; a truncated chunk
    returns its readable prefix (the caller reports the truncation)."""
    f.seek(seg.data_offset)
    data = f.read(seg.data_len)
    if not seg.chunk:
        return data
    where = seg.where
    try:
        records = mc.decompress(
            seg.compression, data, seg.uncompressed_size, partial=seg.truncated
        )
    except ValueError as exc:
        raise Damage(seg.offset, f"{where}: {exc}") from exc
    except Exception as exc:  # zstd/lz4 errors
        raise Damage(
            seg.offset, f"{where}: {seg.compression} data does not decompress ({exc})"
        ) from exc
    if seg.truncated:
        return records[: seg.uncompressed_size]
    if len(records) != seg.uncompressed_size:
        raise Damage(
            seg.offset,
            f"{where} decompresses to {len(records)} bytes, header says {seg.uncompressed_size}",
        )
    if seg.crc and zlib.crc32(records) != seg.crc:
        raise Damage(
            seg.offset,
            f"{where} fails its CRC check (stored 0x{seg.crc:08x}, "
            f"computed 0x{zlib.crc32(records):08x})",
        )
    return records


def walk_records(buf, scan: FileScan | None, seg: Segment):
    """Positions of all Message records in ``buf``, registering Schema/Channel records into
    ``scan``.  Returns ``(positions int64 array, damage or None)``; positions before the
    damage are sound."""
    unpack, positions, pos, end = mc.RECORD_HEAD.unpack_from, [], 0, len(buf)
    damage = None
    view = memoryview(buf)
    while pos < end:
        if end - pos < 9:
            damage = Damage(seg.offset, f"record cut short at byte {pos} of the {seg.where}")
            break
        op, length = unpack(buf, pos)
        nxt = pos + 9 + length
        if nxt > end or op == 0 or (op == mc.OP_MESSAGE and length < 22):
            damage = _malformed(op, pos, seg)
            break
        if op == mc.OP_MESSAGE:
            positions.append(pos)
        elif op in (mc.OP_SCHEMA, mc.OP_CHANNEL) and scan is not None:
            try:
                if op == mc.OP_SCHEMA:
                    sid, name, enc, data = mc.parse_schema(view[pos + 9 : nxt])
                    scan.schemas.setdefault(sid, (name, enc, data))
                else:
                    cid, sid, topic, enc, _ = mc.parse_channel(view[pos + 9 : nxt])
                    scan.channels.setdefault(cid, (topic, sid, enc))
            except (ValueError, struct.error, UnicodeDecodeError):
                damage = _malformed(op, pos, seg)
                break
        pos = nxt
    return np.array(positions, dtype=np.int64), damage


def _malformed(op: int, pos: int, seg: Segment) -> Damage:
    return Damage(
        seg.offset, f"malformed {mc.op_name(op)} record at byte {pos} of the {seg.where}"
    )


def decompress_messages(buf, compression: str, seg: Segment) -> tuple[bytes, Damage | None]:
    """The records of ``buf`` with every Message payload decompressed (rosbag2's compression_mode
    MESSAGE).  Returns ``(records, damage or None)``; the records before the damage are sound,
    a malformed record is left for :func:`walk_records` to report."""
    unpack, out, pos, end = mc.RECORD_HEAD.unpack_from, bytearray(), 0, len(buf)
    view = memoryview(buf)
    while end - pos >= 9:
        op, length = unpack(buf, pos)
        nxt = pos + 9 + length
        if nxt > end or op != mc.OP_MESSAGE or length < 22:
            out += view[pos : min(nxt, end)]
            pos = nxt
            continue
        try:
            data = mc.decompress_whole(compression, view[pos + 31 : nxt])
        except Exception as exc:  # zstd/lz4 errors, ValueError
            return bytes(out), Damage(
                seg.offset,
                f"message at byte {pos} of the {seg.where} does not decompress "
                f"as {compression} (rosbag2 message compression: {exc})",
            )
        out += mc.RECORD_HEAD.pack(op, 22 + len(data))
        out += view[pos + 9 : pos + 31]
        out += data
        pos = nxt
    out += view[pos:end]
    return bytes(out), None
