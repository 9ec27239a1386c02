"""Streaming reader of numeric samples from ROS 2 MCAP bags (``ros2 bag record`` output).

>>> info = open_bag("run42/")                       # rosbag2 directory or bare .mcap
>>> sel = {"speed": ("/odom", "nav_msgs/msg/Odometry", "twist.twist.linear.x")}
>>> for s in iter_samples(info, sel):              # log-time order across topics
...     s.input_name, s.log_time_ns, s.stamp_ns, s.value
>>> for b in iter_sample_batches(info, sel):       # same data as numpy arrays, per chunk
...     b.log_time_ns, b.value

Chunks are read one at a time in file order and merged by log time with a buffer holding
only samples later than the start of some unread chunk, so memory stays flat however long the
bag.  Damage (truncation, garbage, CRC mismatch, malformed or mis-declared messages) ends the
iteration with :class:`BagCorruptError` *after* everything readable before it was yielded.
"""

from __future__ import annotations

import glob
import os
import tempfile
import weakref
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from itertools import chain, repeat
from typing import NamedTuple

import numpy as np
import yaml

from . import mcap_io as mc
from .container import Damage, FileScan, decompress_messages, load_segment, scan_file, walk_records
from .errors import (
    BagCorruptError,
    BagEmptyError,
    BagError,
    BagNotFoundError,
    BagNotMcapError,
    BagTopicError,
)
from .messages import (
    SUPPORTED_INPUT_TYPES,
    FieldDecoder,
    encapsulation_problem,
    field_decoder,
    gather,
    normalize_type,
    schema_mismatch,
)

NO_STAMP = np.iinfo(np.int64).min  # SampleBatch.stamp_ns for types without a header
_OTHER_FILES_READ = "; the bag's other files were read"  # ends the damage of a file of a split bag
_KEY_SHIFT = 1 << 40  # order key = segment number * _KEY_SHIFT + record position


class Sample(NamedTuple):
    input_name: str
    log_time_ns: int
    stamp_ns: int | None
    value: float


class TopicInfo(NamedTuple):
    name: str
    type: str
    message_count: int
    message_encoding: str
    schema_encoding: str


@dataclass(frozen=True)
class BagInfo:
    """What :func:`open_bag` found; pass it to the iterators to avoid scanning twice."""

    path: str
    files: tuple[str, ...]
    topics: dict[str, TopicInfo]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    problem: str | None  # first damage known at open time (iteration will raise there)
    _scans: tuple[FileScan, ...] = field(repr=False, compare=False, default=())

    def describe_topics(self) -> str:
        return ", ".join(f"{t.name} [{t.type}]" for t in self.topics.values()) or "no topics"


@dataclass
class SampleBatch:
    """Samples of one stretch of the bag, in log-time order; arrays of equal length."""

    names: tuple[str, ...]  # input names; input_index points into this
    input_index: np.ndarray  # int32
    log_time_ns: np.ndarray  # int64
    stamp_ns: np.ndarray  # int64, NO_STAMP where the type has no header
    value: np.ndarray  # float64

    def __len__(self) -> int:
        return len(self.log_time_ns)

    def samples(self) -> Iterator[Sample]:
        names = np.array(self.names, dtype=object)[self.input_index].tolist()
        stamp = self.stamp_ns
        missing = stamp == NO_STAMP
        if missing.all():
            stamps = [None] * len(stamp)
        elif not missing.any():
            stamps = stamp.tolist()
        else:
            obj = stamp.astype(object)
            obj[missing] = None
            stamps = obj.tolist()
        # tuple.__new__ skips NamedTuple's Python-level __new__: 2.5x faster per sample
        return map(
            tuple.__new__,
            repeat(Sample),
            zip(names, self.log_time_ns.tolist(), stamps, self.value.tolist()),
        )


# ---------------------------------------------------------------- opening
@dataclass(frozen=True)
class _Layout:
    """The files of a bag and how rosbag2 compressed them (metadata.yaml
    compression_mode/format)."""

    files: tuple[str, ...]
    directory: bool
    file_compression: str = ""  # compression_mode FILE: each file compressed whole
    message_compression: str = ""  # compression_mode MESSAGE: each payload compressed


def _regular_file(path: str) -> str:
    """``path`` if it is a regular file; a named pipe, socket or device is bad usage (it would
    block)."""
    if not os.path.isfile(path):
        raise BagError(
            f"{path} is not a regular file (a named pipe, socket or device?); give a .mcap file "
            "or a rosbag2 directory"
        )
    return path


def _metadata(meta: str) -> dict:
    """The rosbag2_bagfile_information of ``metadata.yaml``; BagError of one line when it is
    not."""
    try:
        with open(meta) as f:
            document = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = getattr(exc, "problem", None) or " ".join(str(exc).split())
        raise BagError(f"{meta}: {where}not valid YAML ({what})") from None
    info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    if not isinstance(info, dict) or "relative_file_paths" not in info:
        raise BagError(
            f"{meta} is not rosbag2 metadata (no rosbag2_bagfile_information.relative_file_paths)"
        )
    return info


def _resolve_files(path: str) -> _Layout:
    if not os.path.exists(path):
        raise BagNotFoundError(f"bag not found: {path}")
    if not os.path.isdir(path):
        return _Layout((_regular_file(path),), False)
    meta = os.path.join(path, "metadata.yaml")
    if os.path.exists(meta):
        info = _metadata(meta)
        storage = info.get("storage_identifier", "mcap")
        if storage != "mcap":
            raise BagError(
                f"{path} is a {storage} bag; only MCAP bags are supported "
                "(convert with `ros2 bag convert`)"
            )
        mode = str(info.get("compression_mode") or "").upper()
        compression = (
            str(info.get("compression_format") or "") if mode in ("FILE", "MESSAGE") else ""
        )
        files = []
        for rel in info["relative_file_paths"] or ():
            cand = [os.path.join(path, rel), os.path.join(path, os.path.basename(rel))]
            found = next((c for c in cand if os.path.exists(c)), None)
            if found is None:
                raise BagNotFoundError(f"{path}: metadata.yaml lists {rel}, which is missing")
            files.append(_regular_file(found))
        if files:
            return _Layout(
                tuple(files),
                True,
                compression if mode == "FILE" else "",
                compression if mode == "MESSAGE" else "",
            )
    files = sorted(glob.glob(os.path.join(path, "*.mcap")))
    if not files:
        raise BagNotFoundError(f"{path} is a directory without .mcap files")
    return _Layout(tuple(map(_regular_file, files)), True)


def _scan_one(path: str, layout: _Layout) -> FileScan:
    """The scan of one file of a bag.  In a rosbag2 directory a file that is empty, no MCAP or
    cut in its magic is a damaged file (the others are read); given alone, it is raised."""
    try:
        if layout.file_compression:
            scan = _scan_decompressed(path, layout.file_compression)
        else:
            scan = scan_file(path)
    except (BagEmptyError, BagNotMcapError, BagCorruptError) as error:
        if not layout.directory:
            raise
        why = str(error).removeprefix(f"{path}: ").removeprefix(f"{path} ")
        scan = FileScan(
            path, os.path.getsize(path), path, damage=(0, f"the file is damaged: {why}")
        )
    scan.message_compression = layout.message_compression
    return scan


def _scan_decompressed(path: str, compression: str) -> FileScan:
    """Scan of a file rosbag2 compressed whole (``x.mcap.zstd``), through a decompressed temporary
    copy (removed when the scan is dropped)."""
    copy = tempfile.NamedTemporaryFile(prefix="squeal_ros.", suffix=".mcap", delete=False)
    try:
        with open(path, "rb") as source, copy:
            problem = mc.decompress_file(compression, source, copy)
        if os.path.getsize(copy.name) == 0:
            raise BagCorruptError(
                f"{path}: {compression} file compression: {problem or 'decompresses to 0 bytes'}",
                path,
                0,
            )
        scan = scan_file(path, copy.name)
    except BaseException:
        os.remove(copy.name)
        raise
    weakref.finalize(scan, os.remove, copy.name)
    if problem:  # the damage of the compressed file comes first; what decompressed is read
        scan.damage = (0, f"{compression} file compression: {problem}")
    return scan


def _open_scans(path: str) -> tuple[FileScan, ...]:
    """The scans of every file of the bag at ``path`` (module rules of damage and usage)."""
    layout = _resolve_files(path)
    return tuple(_scan_one(file, layout) for file in layout.files)


def _catalog(scan: FileScan) -> None:
    """Count messages per channel by reading every segment (file without a sound summary)."""
    counts: dict[int, int] = {}
    t0, t1 = None, None
    with open(scan.data_path, "rb") as f:
        for seg in scan.segments:
            try:
                buf = load_segment(f, seg)
                pos, damage = walk_records(buf, scan, seg)
            except Damage as d:
                pos, damage = np.zeros(0, np.int64), d
            if len(pos):
                arr = np.frombuffer(buf, np.uint8)
                ch = gather(arr, pos + 9, "<u2")
                lt = gather(arr, pos + 15, "<i8")
                for cid, n in zip(*np.unique(ch, return_counts=True)):
                    counts[int(cid)] = counts.get(int(cid), 0) + int(n)
                t0 = int(lt.min()) if t0 is None else min(t0, int(lt.min()))
                t1 = int(lt.max()) if t1 is None else max(t1, int(lt.max()))
            if damage is not None and not seg.truncated:
                if scan.damage is None or damage.offset <= scan.damage[0]:
                    scan.damage = (damage.offset, damage.what)
                break
    scan.counts = {cid: counts.get(cid, 0) for cid in scan.channels}
    scan.time_range = None if t0 is None else (t0, t1)


def open_bag(path: str | os.PathLike) -> BagInfo:
    """Topics, types, counts and time range of a bag (rosbag2 directory or .mcap file)."""
    path = os.fspath(path)
    scans = _open_scans(path)
    topics: dict[str, TopicInfo] = {}
    times, problem = [], None
    for scan in scans:
        if scan.counts is None:
            _catalog(scan)
        if scan.damage is not None and problem is None:
            problem = f"{scan.path}: {scan.damage[1]}{_OTHER_FILES_READ if len(scans) > 1 else ''}"
        if scan.time_range:
            times.append(scan.time_range)
        for cid, (topic, sid, enc) in scan.channels.items():
            name, senc, _ = scan.schemas.get(sid, ("", "", b""))
            old = topics.get(topic)
            n = scan.counts.get(cid, 0) + (old.message_count if old else 0)
            topics[topic] = TopicInfo(topic, old.type if old else name, n, enc, senc)
    total = sum(t.message_count for t in topics.values())
    info = BagInfo(
        path,
        tuple(s.path for s in scans),
        topics,
        total,
        min(t[0] for t in times) if times else None,
        max(t[1] for t in times) if times else None,
        problem,
        scans,
    )
    if total == 0:
        if problem:
            raise BagCorruptError(f"no readable message; {problem}", path, None)
        raise BagEmptyError(f"{path} holds no messages ({info.describe_topics()})")
    return info


# ---------------------------------------------------------------- selections
@dataclass
class _Sel:
    index: int
    name: str
    topic: str
    decoder: FieldDecoder


def _resolve(info: BagInfo, selections: Mapping[str, tuple]) -> list[_Sel]:
    sels = []
    for name, spec in selections.items():
        topic, type_name, path = spec
        t = info.topics.get(topic)
        if t is None:
            raise BagTopicError(
                f"input {name!r}: topic {topic!r} is not in {info.path}; "
                f"the bag has: {info.describe_topics()}"
            )
        wanted = normalize_type(type_name) if type_name else t.type
        if t.type not in SUPPORTED_INPUT_TYPES or wanted != t.type:
            raise BagTopicError(
                f"input {name!r}: topic {topic} has type {t.type or '(none)'} in the "
                f"bag{'' if wanted == t.type else f', not {wanted}'}; supported input "
                f"types: {', '.join(SUPPORTED_INPUT_TYPES)}"
            )
        sels.append(_Sel(len(sels), name, topic, field_decoder(t.type, path)))
    return sels


def _channel_problem(scan: FileScan, cid: int, sel: _Sel) -> str | None:
    topic, sid, enc = scan.channels[cid]
    where = f"channel {cid} ({topic}) of {scan.path}"
    if enc != "cdr":
        return f"{where} uses message encoding {enc!r}, expected 'cdr'"
    if sid not in scan.schemas:
        return f"{where} refers to schema id {sid}, which the file lacks"
    name, senc, data = scan.schemas[sid]
    if name != sel.decoder.type_name:
        return f"{where} has schema {name!r}, expected {sel.decoder.type_name}"
    if senc not in ("ros2msg", "ros2idl", "", "unknown"):
        return f"{where} has schema encoding {senc!r}, expected 'ros2msg'"
    if senc == "ros2msg":
        why = schema_mismatch(name, data.decode("utf-8", "replace"))
        return f"{where}: wrong schema, {why}" if why else None
    return None


# ---------------------------------------------------------------- iteration
_EMPTY = tuple(np.zeros(0, dt) for dt in (np.int64, np.int64, np.int32, np.int64, np.float64))


def _indexed_positions(f, seg, arr: np.ndarray, wanted) -> dict[int, np.ndarray] | None:
    """Message positions per wanted channel from the chunk's message indexes (None: unusable)."""
    out = {}
    for cid in wanted:
        loc = seg.index.get(cid)
        if loc is None:
            continue
        f.seek(loc[0])
        rec = f.read(loc[1])
        nbytes = int.from_bytes(rec[11:15], "little") if len(rec) >= 15 else -1
        if nbytes < 0 or nbytes % 16 or 15 + nbytes > len(rec) or rec[0] != 7:
            return None
        pos = np.sort(np.frombuffer(rec, "<u8", nbytes // 8, 15)[1::2].astype(np.int64))
        if len(pos) == 0:
            continue
        if pos[0] < 0 or pos[-1] + 31 > len(arr):
            return None
        length = gather(arr, pos + 1, "<u8").astype(np.int64)
        if not (
            (arr[pos] == 5).all()
            and (gather(arr, pos + 9, "<u2") == cid).all()
            and (length >= 22).all()
            and (pos + 9 + length <= len(arr)).all()
        ):
            return None
        out[cid] = pos
    return out


def _decode_segment(f, scan: FileScan, seg, k: int, wanted: dict):
    """Decode the wanted channels of one segment -> (arrays, Damage or None, Damage or None).

    The second Damage is harmless to the data (a broken message index: the chunk is walked
    instead) and is reported after the last sample."""
    try:
        buf = load_segment(f, seg)
    except Damage as d:
        return _EMPTY, d, None
    damage = soft = None
    if scan.message_compression:
        buf, damage = decompress_messages(buf, scan.message_compression, seg)
    arr = np.frombuffer(buf, np.uint8)
    # a damaged file is walked record by record, and so are decompressed messages (the index is the
    # file's)
    use_index = seg.indexed and scan.damage is None and not scan.message_compression
    by_cid = _indexed_positions(f, seg, arr, wanted) if use_index else None
    if by_cid is None and use_index:
        soft = Damage(
            seg.offset,
            f"the message index of the chunk at offset {seg.offset} does not "
            "match the chunk (the chunk itself was read)",
        )
    if by_cid is None:
        pos, walk_damage = walk_records(buf, scan, seg)
        damage = damage or walk_damage
        if seg.truncated:
            damage = None  # reported from the scan once this segment is done
        ch = gather(arr, pos + 9, "<u2") if len(pos) else np.zeros(0, np.uint16)
        by_cid = {cid: pos[ch == cid] for cid in wanted}
    cut, cut_what, parts = None, None, []
    for cid, pos in by_cid.items():
        if not len(pos):
            continue
        length = gather(arr, pos + 1, "<u8").astype(np.int64)
        lt = gather(arr, pos + 15, "<i8")
        for sel, problem in wanted[cid]:
            if problem:
                bad, what = 0, problem
            else:
                stamp, value, bad = sel.decoder.decode_many(arr, pos + 31, length - 22)
                what = (
                    None
                    if bad == len(pos)
                    else _payload_problem(arr, int(pos[bad]), int(length[bad]), seg, sel)
                )
                parts.append(
                    (
                        lt,
                        k * _KEY_SHIFT + pos,
                        np.full(len(pos), sel.index, np.int32),
                        np.full(len(pos), NO_STAMP, np.int64) if stamp is None else stamp,
                        value,
                    )
                )
            if bad < len(pos) and (cut is None or pos[bad] < cut):
                cut, cut_what = int(pos[bad]), what
    if cut is not None:
        damage = Damage(seg.offset, cut_what)
        limit = k * _KEY_SHIFT + cut
        parts = [tuple(a[p[1] < limit] for a in p) for p in parts]
    if not parts:
        return _EMPTY, damage, soft
    return tuple(np.concatenate(c) for c in zip(*parts)), damage, soft


def _payload_problem(arr: np.ndarray, pos: int, length: int, seg, sel: _Sel) -> str:
    """Why the message record at ``pos`` of a segment's records gives no value."""
    payload_head = arr[pos + 31 : pos + 31 + min(4, length - 22)].tobytes()
    why = encapsulation_problem(payload_head) or (
        f"is not a valid {sel.decoder.type_name} CDR payload for {sel.decoder.field_path}"
    )
    return f"message at byte {pos} of the {seg.where} ({sel.topic}) {why}"


def iter_sample_batches(
    bag: str | os.PathLike | BagInfo, selections: Mapping[str, tuple]
) -> Iterator[SampleBatch]:
    """Like :func:`iter_samples`, but yields :class:`SampleBatch` arrays (about one per chunk)."""
    info = bag if isinstance(bag, BagInfo) else open_bag(bag)
    sels = _resolve(info, selections)  # errors in the selections surface here, not on next()
    return _batches(info, sels)


def _batches(info: BagInfo, sels: list[_Sel]) -> Iterator[SampleBatch]:
    names = tuple(s.name for s in sels)
    plan = []  # (scan, segment or None = end of that file, wanted)
    for scan in info._scans:
        wanted: dict[int, list] = {}
        for cid, (topic, _sid, _enc) in scan.channels.items():
            for sel in sels:
                if sel.topic == topic:
                    wanted.setdefault(cid, []).append((sel, _channel_problem(scan, cid, sel)))
        plan += [(scan, seg, wanted) for seg in scan.segments] + [(scan, None, wanted)]
    starts = np.array(
        [seg.start_time if seg and _may_hold(sc, seg, w) else 2**63 - 1 for sc, seg, w in plan]
        + [2**63 - 1],
        dtype=np.uint64,
    )
    horizon = np.minimum.accumulate(starts[::-1])[::-1]  # earliest start of any later segment
    pending, soft, first_damage, broken = _EMPTY, None, None, set()
    f, fpath = None, None
    try:
        for k, (scan, seg, wanted) in enumerate(plan):
            if (
                id(scan) in broken
            ):  # the rest of a damaged file; the bag's other files are still read
                continue
            if seg is None:  # end of a file: report damage found by the scan
                damage = Damage(*scan.damage) if scan.damage else None
                new = _EMPTY
                if scan.note and not soft:
                    soft = (scan.path, Damage(*scan.note))
            elif not _may_hold(scan, seg, wanted):
                continue
            else:
                if fpath != scan.data_path:
                    if f:
                        f.close()
                    f, fpath = open(scan.data_path, "rb"), scan.data_path
                new, damage, harmless = _decode_segment(f, scan, seg, k, wanted)
                if harmless and not soft:
                    soft = (scan.path, harmless)
            pending = _merge(pending, new)
            if damage is not None:
                broken.add(id(scan))
                first_damage = first_damage or (scan.path, damage)
            limit = int(horizon[k + 1])
            ready = (
                len(pending[0])
                if limit >= 2**63 - 1
                else int(np.searchsorted(pending[0], limit, side="right"))
            )
            if ready:
                out = tuple(a[:ready] for a in pending)
                pending = tuple(a[ready:] for a in pending)
                yield SampleBatch(names, out[2], out[0], out[3], out[4])
        if len(pending[0]):
            yield SampleBatch(names, pending[2], pending[0], pending[3], pending[4])
        if first_damage:
            path, damage = first_damage
            others = _OTHER_FILES_READ if len(info._scans) > 1 else ""
            raise BagCorruptError(f"{path}: {damage.what}{others}", path, damage.offset)
        if soft:
            raise BagCorruptError(f"{soft[0]}: {soft[1].what}", soft[0], soft[1].offset)
    finally:
        if f:
            f.close()


def _may_hold(scan: FileScan, seg, wanted: dict) -> bool:
    """False if the chunk's (trusted) message indexes show none of the wanted channels."""
    if not wanted:
        return False
    return not (seg.indexed and scan.damage is None) or not wanted.keys().isdisjoint(seg.index)


def _merge(pending: tuple, new: tuple) -> tuple:
    if not len(new[0]):
        return pending
    both = tuple(np.concatenate(p) for p in zip(pending, new)) if len(pending[0]) else new
    order = np.lexsort((both[2], both[1], both[0]))  # log time, then file position, then input
    return tuple(a[order] for a in both)


def iter_samples(
    bag: str | os.PathLike | BagInfo, selections: Mapping[str, tuple]
) -> Iterator[Sample]:
    """Yield :class:`Sample` ``(input_name, log_time_ns, stamp_ns, value)`` in log-time order.

    ``selections`` maps an input name to ``(topic, type, field_path)``; ``type`` may be None
    (take the bag's).  Ties in log time keep file order, then selection order.  Raises
    ValueError for a bad field path, BagTopicError for a missing/mistyped topic (before
    yielding anything: at the call) and BagCorruptError after the last readable sample of a
    damaged bag.
    """
    return chain.from_iterable(map(SampleBatch.samples, iter_sample_batches(bag, selections)))


# ---------------------------------------------------------------- raw messages
class Message(NamedTuple):
    """One Message record as stored: its channel's topic, and the record's fields."""

    topic: str
    sequence: int
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def iter_messages(path: str | os.PathLike) -> Iterator[Message]:
    """Yield every Message record of an MCAP file or rosbag2 directory as :class:`Message`, in file
    order (the bag's files in turn), whatever its channels' encodings and schemas.

    The container is parsed as for the samples (chunks in any compression, records outside chunks,
    chunk CRCs, the data-section CRC of DataEnd and attachment CRCs); payloads of a rosbag2 bag
    with ``compression_mode: MESSAGE`` are yielded decompressed.  Damage ends the file it is in
    with :class:`BagCorruptError` raised after every message readable in the bag was yielded
    (the other files of a rosbag2 directory are still read); a bag without messages yields none.
    """
    scans = _open_scans(os.fspath(path))
    first_damage = None
    for scan in scans:
        found = (
            (yield from _file_messages(scan))
            or (Damage(*scan.damage) if scan.damage else None)
            or (Damage(*scan.note) if scan.note else None)
        )
        if found is not None and first_damage is None:
            first_damage = (scan.path, found)
    if first_damage is not None:
        where, found = first_damage
        others = _OTHER_FILES_READ if len(scans) > 1 else ""
        raise BagCorruptError(f"{where}: {found.what}{others}", where, found.offset)


def _file_messages(scan: FileScan):
    """Generator of one file's messages; returns the damage that ended it (None: read to its
    end)."""
    with open(scan.data_path, "rb") as f:
        for seg in scan.segments:
            try:
                buf = load_segment(f, seg)
            except Damage as damage:
                return damage
            damage = None
            if scan.message_compression:
                buf, damage = decompress_messages(buf, scan.message_compression, seg)
            positions, walk_damage = walk_records(buf, scan, seg)
            for pos in positions.tolist():
                _op, length, cid, sequence, log_time, publish_time = mc.MESSAGE_HEAD.unpack_from(
                    buf, pos
                )
                channel = scan.channels.get(cid)
                if channel is None:
                    return Damage(
                        seg.offset,
                        f"message at byte {pos} of the {seg.where} refers to channel {cid}, "
                        "which the file does not define before it",
                    )
                yield Message(
                    channel[0],
                    sequence,
                    log_time,
                    publish_time,
                    bytes(buf[pos + 31 : pos + 9 + length]),
                )
            if damage or (walk_damage and not seg.truncated):
                return damage or walk_damage
    return None
