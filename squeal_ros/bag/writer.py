"""Fast MCAP writer for result bags (and sample input bags), readable by any rosbag2 reader.

Files follow the MCAP ``ros2`` profile like rosbag2_storage_mcap writes them: ros2msg schemas
(rosbag2's exact text), cdr channels with ``offered_qos_profiles``/``topic_type_hash``
metadata, chunks with message indexes, a full summary (schemas, channels, statistics, chunk
and metadata indexes, summary offsets) and a ``rosbag2`` metadata record.

Output goes through :class:`~squeal_ros.bag.atomic.AtomicFile`: ``path`` appears only on a
successful :meth:`ResultsWriter.close`, never as a partial bag.

Why our own writer and not ``mcap.Writer``: the replay writes a results message per assessment,
and ``mcap.Writer.add_message`` takes 100 000–160 000 messages/s against 400 000–760 000 here one
at a time and 1.7–2.7 million in batches (the same payloads), which keeps the replay faster than
merely reading its bag (README, Performance).
"""

from __future__ import annotations

import os
import shutil
import struct
import tempfile
import zlib
from array import array
from collections.abc import Iterator, Mapping
from functools import partial
from typing import NamedTuple

import numpy as np
import yaml

from . import mcap_io as mc
from .atomic import AtomicFile, apply_default_mode, signals_deferred
from .errors import BagError
from .messages import (
    CDR_HEADER,
    SUPPORTED_OUTPUT_TYPES,
    encode,
    fixed_layout,
    gather,
    normalize_type,
    schema_text,
)

_INF = {"sec": 9223372036, "nsec": 854775807}
# What `ros2 bag record` stores for a default (reliable, volatile) publisher in Jazzy.
DEFAULT_QOS = [
    {
        "history": "unknown",
        "depth": 0,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": _INF,
        "lifespan": _INF,
        "liveliness": "automatic",
        "liveliness_lease_duration": _INF,
        "avoid_ros_namespace_conventions": False,
    }
]
_MESSAGE_HEAD = np.dtype(
    [("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("lt", "<u8"), ("pt", "<u8")]
)
_HEAD = _MESSAGE_HEAD.itemsize  # bytes of a Message record before its CDR payload
_NO_TIME = 2**63 - 1
# records of rows built at a time (bytes): fewer, larger numpy calls, bounded memory
_BLOCK_BYTES = 1 << 19
# mean length (rows) of the runs of rows of one record layout from which runs are copied whole
_RUN_ROWS = 32


class _Topic:
    __slots__ = ("cid", "type", "pack", "layout", "qos")

    def __init__(self, cid: int, type_name: str, qos: list):
        self.cid, self.type, self.qos = cid, type_name, qos
        self.layout = fixed_layout(
            type_name
        )  # the CDR payload's dtype of Float64/Float32/Bool, else None
        # pack(log_time, publish_time, CDR_HEADER, value) -> whole Message record
        self.pack = partial(_pack_generic, type_name, cid)
        if self.layout is not None:  # a single struct.pack per message
            code = {"f8": "d", "f4": "f", "u1": "?"}[self.layout["value"].str[1:]]
            st = struct.Struct("<BQHIQQ4s" + code)
            self.pack = partial(st.pack, mc.OP_MESSAGE, st.size - 9, cid, 0)


class _RowLayout:
    """One row of Message records (channel ids, payload widths in bytes): their heads (times 0),
    sizes and starts in the row (bytes)."""

    __slots__ = ("heads", "widths", "starts", "width")

    def __init__(self, cids: list[int], payload_widths: list[int]):
        self.widths = _HEAD + np.array(payload_widths, np.int64)
        self.starts = np.cumsum(self.widths) - self.widths
        self.width = int(self.widths.sum())
        self.heads = np.zeros(len(cids), _MESSAGE_HEAD)  # sequence 0
        self.heads["op"], self.heads["len"], self.heads["ch"] = (
            mc.OP_MESSAGE,
            self.widths - 9,
            cids,
        )


def _pack_generic(
    type_name: str, cid: int, log_time: int, publish_time: int, _hdr, value
) -> bytes:
    data = encode(type_name, value)
    return (
        mc.MESSAGE_HEAD.pack(mc.OP_MESSAGE, 22 + len(data), cid, 0, log_time, publish_time) + data
    )


def _fixed_payloads(layout: np.dtype, values: np.ndarray) -> np.ndarray:
    """(N, layout.itemsize) uint8 CDR payloads (header, value) of a fixed-layout type."""
    payloads = np.empty(len(values), layout)
    payloads["cdr"], payloads["value"] = CDR_HEADER, values
    return payloads.view(np.uint8).reshape(len(values), layout.itemsize)


def fixed_payloads(type_name: str, values) -> np.ndarray:
    """(N, width) uint8 CDR payloads of Float64/Float32/Bool messages holding ``values`` (for
    :meth:`ResultsWriter.write_rows`)."""
    layout = fixed_layout(normalize_type(type_name))
    if layout is None:
        raise ValueError(f"{type_name} has no fixed CDR layout (only one-primitive types do)")
    return _fixed_payloads(layout, np.asarray(values).reshape(-1))


class PayloadChoices:
    """The CDR payloads of a few distinct messages (e.g. String labels), picked row by row for
    :meth:`ResultsWriter.write_rows`: ``payloads, lengths = choices.pick(index)``."""

    def __init__(self, type_name: str, values):
        encoded = [encode(type_name, value) for value in values]
        self.lengths = np.array([len(payload) for payload in encoded], np.int64)
        width = int(self.lengths.max())
        self.payloads = np.array(
            [np.frombuffer(payload.ljust(width, b"\0"), np.uint8) for payload in encoded]
        )

    def pick(self, index) -> tuple[np.ndarray, np.ndarray]:
        """(R, width) payloads and (R,) their lengths (bytes) of the messages at ``index``."""
        return self.payloads[index], self.lengths[index]


class TailPayloads:
    """CDR payloads of ``type_name`` messages equal to ``template`` but for their last
    ``tail_bytes`` bytes (e.g. the float64[] data of a Float64MultiArray of a fixed layout)."""

    def __init__(self, type_name: str, template, tail_bytes: int):
        payload = encode(type_name, template)
        self.prefix = np.frombuffer(payload[: len(payload) - tail_bytes], np.uint8)
        self.tail_bytes = tail_bytes

    def __call__(self, tails: np.ndarray) -> np.ndarray:
        """(R, prefix + tail_bytes) payloads from (R, tail_bytes) uint8 tails."""
        return np.concatenate(
            [np.broadcast_to(self.prefix, (len(tails), self.prefix.size)), tails], axis=1
        )


def _spans(buf: np.ndarray, size: int) -> np.ndarray:
    """Every ``size``-byte span of the uint8 array ``buf`` as one void item (item i starts at
    byte i)."""
    return np.ndarray((len(buf) - size + 1,), f"V{size}", buffer=buf, strides=(1,))


def _copy_spans(
    dst: np.ndarray,
    dst_starts: np.ndarray,
    src: np.ndarray,
    src_starts: np.ndarray,
    sizes: np.ndarray,
) -> None:
    """``dst[dst_starts[i]:][:sizes[i]] = src[src_starts[i]:][:sizes[i]]`` for every i (uint8
    arrays), one vectorised copy of void items per distinct size; spans of size 0 are skipped."""
    ordered = np.sort(sizes)
    if ordered[0] == ordered[-1]:
        groups = [(int(ordered[0]), slice(None))]
    else:  # (np.unique is many times slower than this)
        groups = [
            (size, sizes == size)
            for size in ordered[np.flatnonzero(np.diff(ordered, prepend=-1))].tolist()
        ]
    for size, pick in groups:
        if size:
            _spans(dst, size)[dst_starts[pick]] = _spans(src, size)[src_starts[pick]]


class _Column(NamedTuple):
    """One topic's messages over R rows, for :meth:`ResultsWriter._write_columns`."""

    channel: int | np.ndarray  # channel id, or (R,) uint16 ids row by row
    present: np.ndarray | None  # (R,) bool: the row holds this message; None: every row does
    payloads: np.ndarray  # (R, L) uint8 CDR payloads with their header
    lengths: np.ndarray | None  # (R,) int64 used bytes of each payload; None: all L

    @property
    def head_channel(self) -> int:
        """The channel id in the column's template head (0 when ids vary row by row)."""
        return 0 if isinstance(self.channel, np.ndarray) else self.channel

    @property
    def complete(self) -> bool:
        """Every row holds a record of the full width (the record sizes never change)."""
        return self.present is None and self.lengths is None

    def rows(self, rows: slice) -> _Column:
        """The column's rows ``rows``."""
        return _Column(*(x[rows] if isinstance(x, np.ndarray) else x for x in self))


class _Interleaved(NamedTuple):
    """A message written as by :meth:`ResultsWriter.write` just before row ``row``."""

    row: int
    topic: str
    log_time_ns: int
    value: object


class _Records(NamedTuple):
    """The Message records of R rows, laid out one after the other in ``data``."""

    data: np.ndarray  # uint8 bytes of the records
    offsets: np.ndarray  # int64 start of every record in data
    log_times: np.ndarray  # int64 log time (ns) of every record
    channels: np.ndarray  # uint16 channel id of every record
    row_firsts: np.ndarray  # (R + 1,) index of the first record of every row, and the end


def _message_records(
    layout: _RowLayout, lt: np.ndarray, pt: np.ndarray, columns: list[_Column]
) -> _Records:
    """The Message records of rows of ``columns`` logged at ``lt`` and published at ``pt``.

    Rows whose record sizes stay the same for long runs are copied run by run
    (:func:`_fill_by_runs`); when the sizes change every few rows, spans of one matrix of
    all rows are copied instead (:func:`_fill_by_spans`).
    """
    heads = _record_heads(layout, lt, pt, columns)
    sizes, changes = _record_sizes(layout, columns)
    ends = np.cumsum(sizes.reshape(-1))
    offsets = ends - sizes.reshape(-1)  # of every (row, column) record, absent ones too
    data = np.empty(int(ends[-1]), np.uint8)
    runs = [0, *(np.flatnonzero(changes) + 1).tolist(), len(lt)]
    if (len(runs) - 1) * _RUN_ROWS <= len(lt):
        _fill_by_runs(data, offsets, heads, sizes, columns, runs)
    else:
        _fill_by_spans(data, offsets, heads, sizes, columns, layout)
    return _present_records(data, offsets, lt, heads, sizes, columns)


def _record_heads(
    layout: _RowLayout, lt: np.ndarray, pt: np.ndarray, columns: list[_Column]
) -> np.ndarray:
    """(R, K * _HEAD) uint8: the head of every (row, column) Message record, present or not."""
    head_bytes = np.repeat(layout.heads.view(np.uint8)[None, :], len(lt), axis=0)
    heads = head_bytes.view(_MESSAGE_HEAD)
    heads["lt"], heads["pt"] = lt[:, None], pt[:, None]
    for k, column in enumerate(columns):
        if isinstance(column.channel, np.ndarray):
            heads["ch"][:, k] = column.channel
        if column.lengths is not None:
            heads["len"][:, k] = 22 + column.lengths
    return head_bytes


def _record_sizes(layout: _RowLayout, columns: list[_Column]) -> tuple[np.ndarray, np.ndarray]:
    """(R, K) int64 size (bytes) of every record, 0 where absent, and (R - 1,) bool: the sizes
    change from one row to the next."""
    rows = len(columns[0].payloads)
    sizes = np.repeat(layout.widths[None, :], rows, axis=0)
    changes = np.zeros(max(rows - 1, 0), bool)
    for k, column in enumerate(columns):
        if column.lengths is not None:
            sizes[:, k] = _HEAD + column.lengths
        if column.present is not None:
            sizes[:, k] *= column.present
        if not column.complete:
            changes |= sizes[1:, k] != sizes[:-1, k]
    return sizes, changes


def _head_column(heads: np.ndarray, k: int) -> np.ndarray:
    """(R, _HEAD) uint8 heads of column ``k`` of the (R, K * _HEAD) ``heads``."""
    return heads[:, _HEAD * k : _HEAD * (k + 1)]


def _fill_by_runs(
    data: np.ndarray,
    offsets: np.ndarray,
    heads: np.ndarray,
    sizes: np.ndarray,
    columns: list[_Column],
    runs: list[int],
) -> None:
    """Write the records into ``data`` run by run (rows ``runs[i]`` up to ``runs[i + 1]`` have
    records of the same sizes): each run is a matrix, one concatenation of heads and payloads
    cut to size."""
    count = len(columns)
    for first, stop in zip(runs, runs[1:]):
        row = sizes[first].tolist()
        blocks = [
            part
            for k, size in enumerate(row)
            if size
            for part in (
                _head_column(heads[first:stop], k),
                columns[k].payloads[first:stop, : size - _HEAD],
            )
        ]
        if blocks:
            start = int(offsets[first * count])
            run = data[start : start + (stop - first) * sum(row)]
            np.concatenate(blocks, axis=1, out=run.reshape(stop - first, -1))


def _fill_by_spans(
    data: np.ndarray,
    offsets: np.ndarray,
    heads: np.ndarray,
    sizes: np.ndarray,
    columns: list[_Column],
    layout: _RowLayout,
) -> None:
    """Write the records into ``data`` from one matrix of every row's heads and whole payloads:
    per row one span for each incomplete column together with the complete columns before
    it, one vectorised copy per distinct span size."""
    matrix = np.concatenate(
        [
            part
            for k, column in enumerate(columns)
            for part in (_head_column(heads, k), column.payloads)
        ],
        axis=1,
    ).reshape(-1)
    record_starts = offsets.reshape(len(sizes), -1)
    row_starts = np.arange(0, matrix.size, layout.width)
    first = 0
    for k, column in enumerate(columns):
        if not column.complete or k == len(columns) - 1:  # columns first..k: one span per row
            _copy_spans(
                data,
                record_starts[:, first],
                matrix,
                row_starts + layout.starts[first],
                sizes[:, first : k + 1].sum(axis=1),
            )
            first = k + 1


def _present_records(
    data: np.ndarray,
    offsets: np.ndarray,
    lt: np.ndarray,
    heads: np.ndarray,
    sizes: np.ndarray,
    columns: list[_Column],
) -> _Records:
    """The index of the records in ``data``, leaving out those of absent messages."""
    count = len(columns)
    log_times = np.repeat(lt, count)
    channels = np.ascontiguousarray(heads.view(_MESSAGE_HEAD)["ch"]).reshape(-1)
    if all(column.present is None for column in columns):
        return _Records(
            data, offsets, log_times, channels, np.arange(0, (len(lt) + 1) * count, count)
        )
    kept = sizes > 0
    flat = kept.reshape(-1)
    row_firsts = np.concatenate([[0], np.cumsum(kept.sum(axis=1))])
    return _Records(data, offsets[flat], log_times[flat], channels[flat], row_firsts)


class ResultsWriter:
    """Context manager writing one MCAP file.

    >>> with ResultsWriter("out.mcap") as w:
    ...     w.add_topic("/squeal/level", "std_msgs/msg/Float64")
    ...     w.write("/squeal/level", t_ns, 3.5)
    ...     w.write_batch("/squeal/level", t_ns_array, values_array)
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
        chunk_crc: bool = True,
        fsync: bool = True,
        library: str = "squeal_ros.bag",
    ):
        self.path = os.fspath(path)
        self._compress = mc.compressor(compression)
        self._compression, self._chunk_size, self._chunk_crc = compression, chunk_size, chunk_crc
        self._out = AtomicFile(self.path, "results bag", binary=True, fsync=fsync)
        self._pos, self._crc, self._closed = 0, 0, False
        self._topics: dict[str, _Topic] = {}
        self._row_layouts: dict[tuple, _RowLayout] = {}
        self._counts: dict[int, int] = {}
        self._schemas: dict[str, int] = {}
        self._summary_schemas: list[bytes] = []
        self._summary_channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._start, self._end, self._chunks = _NO_TIME, 0, 0
        self._new_chunk()
        self._emit(mc.MAGIC + mc.record(mc.OP_HEADER, mc.s("ros2") + mc.s(library)))

    # ------------------------------------------------------------ public API
    def add_topic(self, topic: str, type_name: str, *, qos_profiles: list | None = None) -> None:
        """Register ``topic`` with message type ``type_name`` (idempotent for the same type)."""
        type_name = normalize_type(type_name)
        known = self._topics.get(topic)
        if known is not None:
            if known.type != type_name:
                raise BagError(
                    f"topic {topic} already registered as {known.type}, not {type_name}"
                )
            return
        if type_name not in SUPPORTED_OUTPUT_TYPES:
            raise ValueError(
                f"cannot write {type_name}; supported: {', '.join(SUPPORTED_OUTPUT_TYPES)}"
            )
        sid = self._schemas.get(type_name)
        if sid is None:
            sid = self._schemas[type_name] = len(self._schemas) + 1
            rec = mc.schema_record(sid, type_name, "ros2msg", schema_text(type_name).encode())
            self._summary_schemas.append(rec)
            self._prefix += rec
        t = _Topic(len(self._topics) + 1, type_name, qos_profiles or DEFAULT_QOS)
        meta = {
            "offered_qos_profiles": yaml.safe_dump(t.qos, sort_keys=False).rstrip("\n"),
            "topic_type_hash": "",
        }
        rec = mc.channel_record(t.cid, sid, topic, "cdr", meta)
        self._summary_channels.append(rec)
        self._prefix += rec
        self._topics[topic] = t
        self._counts[t.cid] = 0

    def write(
        self, topic: str, log_time_ns: int, value, publish_time_ns: int | None = None
    ) -> None:
        """Write one message; ``value`` as accepted by :func:`squeal_ros.bag.messages.encode`."""
        try:
            t = self._topics[topic]
        except KeyError:
            raise BagError(f"topic {topic} is not registered; call add_topic() first") from None
        pt = log_time_ns if publish_time_ns is None else publish_time_ns
        pack = t.pack
        if isinstance(
            value, Mapping
        ):  # {"data": x}: the generic path (struct would take a dict as True)
            pack = partial(_pack_generic, t.type, t.cid)
        try:
            rec = pack(log_time_ns, pt, CDR_HEADER, value)
        except (
            struct.error
        ):  # e.g. a string for a Float64 topic: the generic path says what is wrong
            try:
                rec = _pack_generic(t.type, t.cid, log_time_ns, pt, None, value)
            except struct.error as exc:
                raise ValueError(
                    f"cannot write to {topic} at log time {log_time_ns!r}: {exc}"
                ) from None
        buf = self._buf
        self._off_append(len(buf))
        buf += rec
        if len(buf) >= self._chunk_size:
            self._flush_chunk()

    def write_batch(self, topic: str, log_times_ns, values, publish_times_ns=None) -> None:
        """Write many messages of one topic; bulk-encoded for Float64/Float32/Bool topics."""
        cols = self._columns(topic, log_times_ns, values, publish_times_ns)
        if cols is not None:
            t, lt, pt, vals = cols
            self._write_columns(
                lt, pt, [_Column(t.cid, None, _fixed_payloads(t.layout, vals), None)]
            )

    def write_rows(self, log_times_ns, messages, interleaved=()) -> None:
        """Write R rows of messages in bulk: row r holds, in the order given, one message of each
        topic that is present in it, all logged at ``log_times_ns[r]``.

        ``messages``: (topic, present (R,) bool, payloads (R, L) uint8 CDR payloads with their
        header, lengths (R,) of the payloads' used bytes or None for all L). Rows in log-time
        order keep every chunk in order (nothing to sort when it is flushed).
        ``interleaved``: (row, topic, log_time_ns, value) messages, each written as by
        :meth:`write` just before row ``row`` (R: after the last row), in the order given.
        """
        lt = np.asarray(log_times_ns, dtype=np.int64).reshape(-1)
        if len(lt) and lt.min() < 0:
            raise ValueError("log times must be >= 0 ns")
        columns = []
        for topic, present, payloads, lengths in messages:
            t = self._topics.get(topic)
            if t is None:
                raise BagError(f"topic {topic} is not registered; call add_topic() first")
            payloads = np.asarray(payloads, dtype=np.uint8)
            if payloads.shape[:1] != lt.shape:
                raise ValueError(
                    f"{topic}: payloads must have one row per log time ({len(lt)}),"
                    f" got shape {payloads.shape}"
                )
            if lengths is not None and len(lt):
                lengths = np.asarray(lengths, np.int64)
                shortest, longest = int(lengths.min()), int(lengths.max())
                if shortest < 0 or longest > payloads.shape[1]:
                    raise ValueError(
                        f"{topic}: lengths must be between 0 and {payloads.shape[1]} bytes"
                        " (the payloads' width)"
                    )
                if shortest == longest:  # all of one length: cut the payloads to it
                    payloads, lengths = payloads[:, :shortest], None
            present = np.asarray(present, bool)
            columns.append(_Column(t.cid, None if present.all() else present, payloads, lengths))
        interleaved = [_Interleaved(*message) for message in interleaved]
        cuts = [row for row, *_ in interleaved]
        if cuts and (cuts != sorted(cuts) or cuts[0] < 0 or cuts[-1] > len(lt)):
            raise ValueError(
                f"interleaved messages must come at non-decreasing rows between 0 and {len(lt)}"
            )
        for _, topic, *_ in interleaved:
            if topic not in self._topics:
                raise BagError(f"topic {topic} is not registered; call add_topic() first")
        self._write_columns(lt, lt, columns, interleaved)

    def write_batches(self, batches: Mapping[str, tuple]) -> None:
        """Write ``{topic: (log_times_ns, values)}`` for several topics, merged in log-time order
        (so consecutive chunks do not overlap in time, as with one write() per message)."""
        cols = [
            c
            for topic, (lt, v) in batches.items()
            if (c := self._columns(topic, lt, v, None)) is not None
        ]
        if not cols:
            return
        if len({t.layout for t, *_ in cols}) > 1:  # payloads of different sizes: topic by topic
            for t, lt, pt, vals in cols:
                self._write_columns(
                    lt, pt, [_Column(t.cid, None, _fixed_payloads(t.layout, vals), None)]
                )
            return
        lt = np.concatenate([c[1] for c in cols])
        order = np.argsort(lt, kind="stable")
        ch = np.repeat([c[0].cid for c in cols], [len(c[1]) for c in cols])
        vals = np.concatenate([c[3] for c in cols])
        lt = lt[order]
        self._write_columns(
            lt,
            lt,
            [_Column(ch[order], None, _fixed_payloads(cols[0][0].layout, vals[order]), None)],
        )

    def _columns(self, topic: str, log_times_ns, values, publish_times_ns):
        """Validated ``(topic, log times, publish times, values)`` of a fixed-layout topic;
        other topics are written message by message right away (returns None)."""
        t = self._topics.get(topic)
        if t is None:
            raise BagError(f"topic {topic} is not registered; call add_topic() first")
        lt = np.asarray(log_times_ns, dtype=np.int64).reshape(-1)
        pt = lt if publish_times_ns is None else np.asarray(publish_times_ns, np.int64).reshape(-1)
        if t.layout is None:
            vals = list(values)
            if len(vals) != len(lt):
                raise ValueError(f"{len(lt)} log times but {len(vals)} values")
            for t_log, t_pub, v in zip(lt.tolist(), pt.tolist(), vals):
                self.write(topic, t_log, v, t_pub)
            return None
        vals = np.asarray(values).reshape(-1)
        if not len(vals) == len(lt) == len(pt):
            raise ValueError(f"{len(lt)} log times, {len(pt)} publish times, {len(vals)} values")
        if len(lt) and min(lt.min(), pt.min()) < 0:
            raise ValueError("log and publish times must be >= 0 ns")
        return t, lt, pt, vals

    def _write_columns(
        self, lt: np.ndarray, pt: np.ndarray, columns: list[_Column], interleaved: list = ()
    ) -> None:
        """Write R rows of Message records: row r holds, column by column, a record logged at
        ``lt[r]`` and published at ``pt[r]`` (int64 ns) wherever the column's message is present;
        the ``interleaved`` messages (:class:`_Interleaved`) go before their rows.

        Rows are built in blocks of about ``_BLOCK_BYTES`` to bound memory.
        """
        pending = iter(interleaved)
        message = next(pending, None)
        if columns:
            layout = self._row_layout(
                [column.head_channel for column in columns],
                [column.payloads.shape[1] for column in columns],
            )
            step = max(1, _BLOCK_BYTES // layout.width)
            for start in range(0, len(lt), step):
                rows = slice(start, start + step)
                records = _message_records(
                    layout, lt[rows], pt[rows], [column.rows(rows) for column in columns]
                )
                message = self._append_block(records, start, start + step, message, pending)
        while message is not None:
            self.write(message.topic, message.log_time_ns, message.value)
            message = next(pending, None)

    def _append_block(
        self,
        records: _Records,
        first_row: int,
        stop_row: int,
        message: _Interleaved | None,
        pending: Iterator[_Interleaved],
    ) -> _Interleaved | None:
        """Append the records of rows ``first_row`` up to ``stop_row``, writing each interleaved
        message (``message``, then those of ``pending``) before its row; returns the first
        message that comes after these rows (or None)."""
        done = 0
        while message is not None and message.row < stop_row:
            upto = int(records.row_firsts[message.row - first_row])
            self._append_records(records, done, upto)
            self.write(message.topic, message.log_time_ns, message.value)
            done, message = upto, next(pending, None)
        self._append_records(records, done, len(records.offsets))
        return message

    def _append_records(self, records: _Records, first: int, stop: int) -> None:
        """Append records ``first`` up to ``stop`` of ``records``."""
        end = records.offsets[stop] if stop < len(records.offsets) else len(records.data)
        self._append(
            records.data[:end],
            records.offsets[first:stop],
            records.log_times[first:stop],
            records.channels[first:stop],
        )

    def _row_layout(self, cids: list[int], payload_widths: list[int]) -> _RowLayout:
        key = (*cids, *payload_widths)
        layout = self._row_layouts.get(key)
        if layout is None:
            layout = self._row_layouts[key] = _RowLayout(cids, payload_widths)
        return layout

    def _append(
        self, data: np.ndarray, offsets: np.ndarray, log_times: np.ndarray, channels: np.ndarray
    ) -> None:
        """Append whole Message records, chunk by chunk: those starting at (int64) ``offsets`` of
        the uint8 ``data``, the last one ending with it; their log times (8-byte integers) and
        their uint16 channel ids."""
        done = 0
        while done < len(offsets):
            room = self._chunk_size - len(self._buf)
            end = max(done + 1, int(np.searchsorted(offsets, offsets[done] + room, side="left")))
            stop = offsets[end] if end < len(offsets) else len(data)
            self._seal_singles()
            self._parts.append(
                (
                    offsets[done:end] + (len(self._buf) - offsets[done]),
                    log_times[done:end].view(np.uint64),
                    channels[done:end],
                )
            )
            self._buf.extend(data[offsets[done] : stop])  # (+= would be numpy's elementwise add)
            done = end
            if len(self._buf) >= self._chunk_size:
                self._flush_chunk()

    @property
    def topics(self) -> dict[str, tuple[str, int]]:
        """topic -> (type, messages written so far)."""
        counts = dict(self._counts)
        singles = gather(
            np.frombuffer(self._buf, np.uint8), np.frombuffer(self._off, np.int64) + 9, "<u2"
        )
        pending = np.bincount(
            np.concatenate([singles, *(channels for _, _, channels in self._parts)])
        )
        for cid in np.flatnonzero(pending).tolist():
            counts[cid] += int(pending[cid])
        return {name: (t.type, counts[t.cid]) for name, t in self._topics.items()}

    def close(self) -> None:
        """Finish the file and move it onto ``path``."""
        if self._closed:
            return
        try:
            self._finish()
        except BaseException:
            self.abort()
            raise
        self._out.commit()
        self._closed = True

    def abort(self) -> None:
        """Drop everything written; ``path`` is left untouched."""
        self._closed = True
        self._out.abort()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # ------------------------------------------------------------ internals
    def _emit(self, data: bytes) -> None:
        self._out.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._pos += len(data)

    def _new_chunk(self) -> None:
        self._prefix = bytearray()  # schema/channel records, kept ahead of the messages
        self._buf = bytearray()  # message records
        # (offsets in _buf, log times (ns), channel ids) of its records, part by part
        self._parts = []
        self._start_singles()

    def _start_singles(self) -> None:
        self._off = array("q")  # offsets in _buf of the records of single writes (not yet a part)
        self._off_append = self._off.append

    def _seal_singles(self) -> None:
        """Make the records of the single writes so far a part of the chunk's records: their log
        times and channels read from them at once (cheaper than keeping them write by write)."""
        if self._off:
            offsets, records = (
                np.frombuffer(self._off, np.int64),
                np.frombuffer(self._buf, np.uint8),
            )
            self._parts.append(
                (
                    offsets,
                    gather(records, offsets + 15, "<u8").copy(),
                    gather(records, offsets + 9, "<u2").copy(),
                )
            )
            self._start_singles()

    def _flush_chunk(self) -> None:
        self._seal_singles()
        if not self._parts:
            return
        body = self._buf
        off, lt, ch = (np.concatenate(part) for part in zip(*self._parts))
        if (lt[1:] < lt[:-1]).any():  # keep every chunk in log-time order
            order = np.argsort(lt, kind="stable")
            sizes = np.diff(off, append=len(body))[order]
            new_off = np.cumsum(sizes) - sizes
            body = np.empty(len(body), np.uint8)
            _copy_spans(body, new_off, np.frombuffer(self._buf, np.uint8), off[order], sizes)
            lt, ch, off = lt[order], ch[order], new_off
        counts = np.bincount(ch)
        cids = np.flatnonzero(counts).tolist()
        for cid in cids:
            self._counts[cid] += int(counts[cid])
        records = b"".join((self._prefix, body)) if self._prefix else body
        start, end = int(lt[0]), int(lt[-1])
        data = self._compress(records)
        crc = zlib.crc32(records) if self._chunk_crc else 0
        content = (
            mc.CHUNK_HEAD.pack(start, end, len(records), crc)
            + mc.s(self._compression)
            + mc.U64.pack(len(data))
        )
        chunk_start = self._pos
        self._emit(mc.RECORD_HEAD.pack(mc.OP_CHUNK, len(content) + len(data)) + content)
        self._emit(data)
        chunk_len = self._pos - chunk_start
        entries = np.empty(
            (len(ch), 2), "<u8"
        )  # (log time, offset in the chunk's records) by channel
        by_channel = np.argsort(ch, kind="stable")
        entries[:, 0], entries[:, 1] = lt[by_channel], off[by_channel] + len(self._prefix)
        indexes, index_offsets, first = bytearray(), {}, 0
        for cid in cids:
            n = int(counts[cid])
            index_offsets[cid] = self._pos + len(indexes)
            indexes += (
                mc.RECORD_HEAD.pack(mc.OP_MESSAGE_INDEX, 6 + 16 * n)
                + mc.U16.pack(cid)
                + mc.U32.pack(16 * n)
            )
            indexes.extend(entries[first : first + n])
            first += n
        self._emit(indexes)
        self._chunk_indexes.append(
            mc.record(
                mc.OP_CHUNK_INDEX,
                struct.pack("<QQQQ", start, end, chunk_start, chunk_len)
                + mc.u16_u64_map(index_offsets)
                + mc.U64.pack(len(indexes))
                + mc.s(self._compression)
                + struct.pack("<QQ", len(data), len(records)),
            )
        )
        self._start, self._end = min(self._start, start), max(self._end, end)
        self._chunks += 1
        self._new_chunk()

    def _finish(self) -> None:
        self._flush_chunk()
        if self._prefix:  # topics that never got a message: keep their records in the data section
            self._emit(bytes(self._prefix))
        total = sum(self._counts.values())
        meta_yaml = yaml.safe_dump(
            rosbag2_metadata(
                [os.path.basename(self.path)], self._topic_list(), self._start, self._end, total
            ),
            sort_keys=False,
        )
        meta_offset = self._pos
        meta = mc.record(
            mc.OP_METADATA, mc.s("rosbag2") + mc.str_map({"serialized_metadata": meta_yaml})
        )
        self._emit(meta)
        self._emit(mc.record(mc.OP_DATA_END, mc.U32.pack(self._crc)))
        summary_start = self._pos
        counts = {cid: n for cid, n in self._counts.items() if n}
        stats = mc.record(
            mc.OP_STATISTICS,
            struct.pack(
                "<QHIIIIQQ",
                total,
                len(self._schemas),
                len(self._topics),
                0,
                1,
                self._chunks,
                self._start if total else 0,
                self._end,
            )
            + mc.u16_u64_map(counts),
        )
        meta_index = mc.record(
            mc.OP_METADATA_INDEX, struct.pack("<QQ", meta_offset, len(meta)) + mc.s("rosbag2")
        )
        groups = [
            (mc.OP_SCHEMA, b"".join(self._summary_schemas)),
            (mc.OP_CHANNEL, b"".join(self._summary_channels)),
            (mc.OP_STATISTICS, stats),
            (mc.OP_CHUNK_INDEX, b"".join(self._chunk_indexes)),
            (mc.OP_METADATA_INDEX, meta_index),
        ]
        summary, offsets, pos = bytearray(), bytearray(), summary_start
        for op, data in groups:
            if data:
                offsets += mc.record(mc.OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, pos, len(data)))
                summary += data
                pos += len(data)
        tail = (
            bytes(summary)
            + bytes(offsets)
            + mc.RECORD_HEAD.pack(mc.OP_FOOTER, 20)
            + struct.pack("<QQ", summary_start, summary_start + len(summary))
        )
        self._emit(tail + mc.U32.pack(zlib.crc32(tail)) + mc.MAGIC)

    def _topic_list(self) -> list[tuple[str, str, int, list]]:
        return [(name, t.type, self._counts[t.cid], t.qos) for name, t in self._topics.items()]


def rosbag2_metadata(
    files: list[str], topics: list[tuple[str, str, int, list]], start: int, end: int, count: int
) -> dict:
    """rosbag2 BagMetadata (version 9, Jazzy) as a plain dict, one file per entry of ``files``."""
    start = start if count else _NO_TIME
    duration = {"nanoseconds": max(0, end - start) if count else 0}
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": duration,
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": n,
                    "type": ty,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": q,
                    "type_description_hash": "",
                },
                "message_count": c,
            }
            for n, ty, c, q in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(files),
        "files": [
            {
                "path": f,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": duration,
                "message_count": count,
            }
            for f in files
        ],
        "custom_data": {},
        "ros_distro": "jazzy",
    }


class Rosbag2Writer(ResultsWriter):
    """Writes a rosbag2 directory ``path/`` (``metadata.yaml`` + ``<name>_0.mcap``) the way
    ``ros2 bag record -s mcap`` does: uncompressed 768 KiB chunks without chunk CRCs by default.
    The directory appears (atomically renamed) only on a successful close."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        compression: str = "",
        chunk_size: int = 768 * 1024,
        chunk_crc: bool = False,
        **kwargs,
    ):
        self.bag_dir = os.path.abspath(os.fspath(path))
        if os.path.exists(self.bag_dir):
            raise FileExistsError(f"bag directory {self.bag_dir} already exists")
        name = os.path.basename(self.bag_dir.rstrip(os.sep))
        self._tmp_dir = tempfile.mkdtemp(
            dir=os.path.dirname(self.bag_dir), prefix=f".{name}.", suffix=".tmp"
        )
        try:
            super().__init__(
                os.path.join(self._tmp_dir, f"{name}_0.mcap"),
                compression=compression,
                chunk_size=chunk_size,
                chunk_crc=chunk_crc,
                **kwargs,
            )
        except BaseException:
            shutil.rmtree(self._tmp_dir, ignore_errors=True)
            raise

    def close(self) -> None:
        if self._closed:
            return
        super().close()
        try:
            total = sum(self._counts.values())
            info = rosbag2_metadata(
                [os.path.basename(self.path)], self._topic_list(), self._start, self._end, total
            )
            with open(os.path.join(self._tmp_dir, "metadata.yaml"), "w") as f:
                yaml.safe_dump({"rosbag2_bagfile_information": info}, f, sort_keys=False)
            with signals_deferred():
                apply_default_mode(self._tmp_dir, directory=True)
                os.rename(self._tmp_dir, self.bag_dir)
        except BaseException:
            shutil.rmtree(self._tmp_dir, ignore_errors=True)
            raise
        self.path = os.path.join(self.bag_dir, os.path.basename(self.path))

    def abort(self) -> None:
        try:
            super().abort()
        finally:
            shutil.rmtree(self._tmp_dir, ignore_errors=True)
