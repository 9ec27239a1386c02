"""ROS 2 message definitions, field paths and CDR coding for the types squeal_ros uses.

CDR here is what ROS 2 Jazzy puts in bags: plain (XCDR1) little-endian CDR behind the
encapsulation header ``00 01 00 00``; primitives aligned to their size relative to the end
of that header; strings as uint32 length (incl. NUL), bytes, NUL; sequences as uint32 count
then elements.  The decoders also read big-endian CDR and plain XCDR2 (8-byte primitives
aligned to 4), see :data:`ENCAPSULATIONS`.  Pure Python + numpy, no ROS needed.

Why our own encoder and not ``mcap_ros2``'s ``serialize_dynamic`` (the same bytes): the replay
encodes a results message per assessment and a DiagnosticArray per period, and ours takes
about a third of the time (DiagnosticArray 29–43 against 109–126 µs, Float64MultiArray 6–8
against 14–19 µs); ``mcap_ros2`` is a test dependency only, and its serialiser is a private
module (``mcap_ros2._dynamic``).
"""

from __future__ import annotations

import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache, cached_property, partial
from numbers import Number

import numpy as np

from .msgdefs import MSG_FILES

CDR_HEADER = b"\x00\x01\x00\x00"
SUPPORTED_INPUT_TYPES = (
    "std_msgs/msg/Float64",
    "std_msgs/msg/Float32",
    "std_msgs/msg/Bool",
    "geometry_msgs/msg/Vector3Stamped",
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/WrenchStamped",
    "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/NavSatFix",
)
SUPPORTED_OUTPUT_TYPES = SUPPORTED_INPUT_TYPES + (
    "std_msgs/msg/String",
    "std_msgs/msg/Float64MultiArray",
    "diagnostic_msgs/msg/DiagnosticArray",
    "std_msgs/msg/Float32MultiArray",
    "std_msgs/msg/Int16MultiArray",  # microphone audio (make-bag --audio)
)
# name -> (size, struct code, numpy dtype)
PRIMITIVES = {
    "bool": (1, "?", "u1"),
    "byte": (1, "B", "u1"),
    "char": (1, "B", "u1"),
    "int8": (1, "b", "i1"),
    "uint8": (1, "B", "u1"),
    "int16": (2, "h", "<i2"),
    "uint16": (2, "H", "<u2"),
    "int32": (4, "i", "<i4"),
    "uint32": (4, "I", "<u4"),
    "int64": (8, "q", "<i8"),
    "uint64": (8, "Q", "<u8"),
    "float32": (4, "f", "<f4"),
    "float64": (8, "d", "<f8"),
}
_STRINGS = ("string", "wstring")
_DELIMITER = "=" * 80 + "\n"


@dataclass(frozen=True)
class Field:
    type: str  # a PRIMITIVES key, "string", or a full message name "pkg/msg/Type"
    name: str
    array: int | None  # None: scalar, N: fixed array, -1: sequence (bounded or not)
    default: str | None = None


def normalize_type(name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    parts = name.strip().split("/")
    if len(parts) == 2:
        parts.insert(1, "msg")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"not a ROS message type name: {name!r}")
    return "/".join(parts)


def _strip_comment(line: str) -> str:
    quote = None
    for i, c in enumerate(line):
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c == "#":
            return line[:i]
    return line


def parse_msg(text: str, package: str) -> tuple[Field, ...]:
    """Fields (constants dropped) of one ``.msg`` text whose own package is ``package``."""
    fields = []
    for raw in text.splitlines():
        line = _strip_comment(raw).strip()
        if not line:
            continue
        ftype, _, rest = line.partition(" ")
        rest = rest.strip()
        if re.match(r"^\w+\s*=", rest):
            continue  # constant
        name, _, default = rest.partition(" ")
        array = None
        m = re.fullmatch(r"(.+?)\[(<=)?(\d*)\]", ftype)
        if m:
            ftype, array = m.group(1), (int(m.group(3)) if m.group(3) and not m.group(2) else -1)
        ftype = re.sub(r"<=\d+$", "", ftype)  # bounded string
        if ftype not in PRIMITIVES and ftype not in _STRINGS:
            if ftype == "Header":
                ftype = "std_msgs/Header"
            ftype = normalize_type(ftype if "/" in ftype else f"{package}/{ftype}")
        fields.append(Field(ftype, name, array, default.strip() or None))
    return tuple(fields)


@cache
def definition(type_name: str) -> tuple[Field, ...]:
    """Fields of a known message type (see :data:`SUPPORTED_OUTPUT_TYPES` and their parts)."""
    name = normalize_type(type_name)
    if name not in MSG_FILES:
        raise ValueError(
            f"unknown message type {type_name!r}; known: {', '.join(sorted(MSG_FILES))}"
        )
    return parse_msg(MSG_FILES[name], name.split("/")[0])


# ---------------------------------------------------------------- schema text (as rosbag2 writes)
_DEP_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIM_WORDS = set(PRIMITIVES) | {"string"}


def _text_deps(text: str, package: str) -> list[str]:
    deps = {
        t if "/" in t else f"{package}/{t}" for t in _DEP_RE.findall(text) if t not in _PRIM_WORDS
    }
    return sorted(deps)


@cache
def schema_text(type_name: str) -> str:
    """ros2msg schema text, byte-identical to rosbag2's LocalMessageDefinitionSource output."""
    seen: set[str] = set()

    def full(name: str) -> str:
        text = MSG_FILES[normalize_type(name)]
        out = text
        for dep in _text_deps(text, name.split("/")[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + _DELIMITER + "MSG: " + dep + "\n" + full(dep)
        return out

    return full(normalize_type(type_name))


def schema_mismatch(type_name: str, text: str) -> str | None:
    """Why a bag's ros2msg schema text contradicts our definition of ``type_name``, else None.

    An empty schema carries no information and is accepted.
    """
    if not text.strip():
        return None
    blocks = text.split(_DELIMITER)
    named = [(normalize_type(type_name), blocks[0])]
    for block in blocks[1:]:
        head, _, body = block.partition("\n")
        if not head.startswith("MSG: "):
            return f"schema block header {head[:40]!r} is not 'MSG: <type>'"
        named.append((normalize_type(head[5:]), body))
    for name, body in named:
        if name not in MSG_FILES:
            continue
        try:
            theirs = parse_msg(body, name.split("/")[0])
        except ValueError as exc:
            return f"schema for {name} does not parse ({exc})"
        ours = definition(name)
        if [(f.type, f.name, f.array) for f in theirs] != [
            (f.type, f.name, f.array) for f in ours
        ]:
            return (
                f"schema for {name} declares fields ({_fmt(theirs)}), Jazzy's are ({_fmt(ours)})"
            )
    return None


def _fmt(fields: tuple[Field, ...]) -> str:
    def one(f: Field) -> str:
        suffix = "" if f.array is None else ("[]" if f.array < 0 else f"[{f.array}]")
        return f"{f.type}{suffix} {f.name}"

    return ", ".join(one(f) for f in fields)


# ---------------------------------------------------------------- field paths
def _check_input_type(type_name: str) -> str:
    name = normalize_type(type_name)
    if name not in SUPPORTED_INPUT_TYPES:
        raise ValueError(
            f"unsupported input type {type_name!r}; supported: {', '.join(SUPPORTED_INPUT_TYPES)}"
        )
    return name


def numeric_field_paths(type_name: str) -> list[str]:
    """Dotted paths of the scalar numeric fields of an input type (header excluded)."""
    out: list[str] = []

    def walk(tname: str, prefix: str) -> None:
        for f in definition(tname):
            if f.array is not None or f.type in _STRINGS or (not prefix and f.name == "header"):
                continue
            if f.type in PRIMITIVES:
                out.append(prefix + f.name)
            else:
                walk(f.type, prefix + f.name + ".")

    walk(_check_input_type(type_name), "")
    return out


def validate_field_path(type_name: str, path: str) -> str:
    """Return ``path`` if it names a numeric scalar of ``type_name``; else ValueError (one
    line)."""
    name = _check_input_type(type_name)
    valid = numeric_field_paths(name)
    if path not in valid:
        raise ValueError(
            f"{path!r} is not a numeric field of {name}; valid fields: {', '.join(valid)}"
        )
    return path


# ---------------------------------------------------------------- vectorised field decoding
_AR = {k: np.arange(k, dtype=np.int64) for k in (1, 2, 4, 8)}


def gather(buf: np.ndarray, pos: np.ndarray, dtype: str) -> np.ndarray:
    """``dtype`` values at byte positions ``pos`` of the uint8 array ``buf``."""
    dt = np.dtype(dtype)
    n = len(pos)
    if n > 2:  # equally spaced records (fixed-size messages): a strided view, no index arrays
        first, step = int(pos[0]), int(pos[1] - pos[0])
        if (
            step > 0
            and first + step * (n - 1) + dt.itemsize <= len(buf)
            and (np.diff(pos) == step).all()
        ):
            return np.ndarray((n,), dt, buffer=buf, offset=first, strides=(step,))
    return buf[pos[:, None] + _AR[dt.itemsize]].view(dt).reshape(-1)


# representation identifier (first two bytes of a payload) -> (name, big-endian, largest
# alignment); the plain encodings of ROS 2's final structs.  ROS 2 Jazzy writes CDR_LE.
ENCAPSULATIONS = {
    0x0000: ("CDR_BE", True, 8),
    0x0001: ("CDR_LE", False, 8),
    0x0006: ("CDR2_BE", True, 4),
    0x0007: ("CDR2_LE", False, 4),
}
_OTHER_ENCAPSULATIONS = {
    0x0002: "PL_CDR_BE",
    0x0003: "PL_CDR_LE",
    0x0008: "D_CDR2_BE",
    0x0009: "D_CDR2_LE",
    0x000A: "PL_CDR2_BE",
    0x000B: "PL_CDR2_LE",
}


def encapsulation_problem(payload_head: bytes) -> str | None:
    """Why a payload starting with ``payload_head`` (its first 2+ bytes) is not decoded, or
    None."""
    if len(payload_head) < 4:
        return f"shorter than the 4-byte CDR encapsulation header ({len(payload_head)} bytes)"
    kind = int.from_bytes(payload_head[:2], "big")
    if kind in ENCAPSULATIONS:
        return None
    name = _OTHER_ENCAPSULATIONS.get(kind, "unknown")
    return (
        f"uses CDR encapsulation 0x{kind:04x} ({name}), which is not decoded "
        f"(decoded: {', '.join(f'0x{k:04x} {v[0]}' for k, v in ENCAPSULATIONS.items())})"
    )


@dataclass(frozen=True)
class FieldDecoder:
    """Decodes ``(header.stamp in ns or None, float(field))`` from CDR payloads of one type, in
    any encapsulation of :data:`ENCAPSULATIONS` (XCDR1 and plain XCDR2, either byte order).

    One layout (``steps``, ``align``), read two ways: :meth:`decode_many` with numpy over columns
    of payloads (bags), :meth:`decode` with a few struct reads of one payload (the node's raw
    subscriptions: a few us, some 60 times less than decode_many on one payload).
    """

    type_name: str
    field_path: str
    steps: tuple  # ("fix", align, nbytes) | ("str",) -- fields before the target
    align: int  # target alignment == size
    dtype: str  # target numpy dtype, little-endian
    code: str  # target struct code
    has_stamp: bool

    def decode_many(self, buf: np.ndarray, start: np.ndarray, size: np.ndarray):
        """Vectorised decode of payloads ``buf[start[i]:start[i]+size[i]]`` (uint8 buffer).

        Returns ``(stamp_ns int64 array or None, values float64, n_ok)``: the first ``n_ok``
        payloads decoded; payload ``n_ok`` (if any) is malformed or of an encapsulation not
        decoded (:func:`encapsulation_problem` says which).  ``buf`` must hold at least 8 bytes
        and every payload must lie inside it.
        """
        hdr = np.where(size >= 4, start, 0)
        kind = buf[hdr + 1]
        little = (buf[hdr] == 0) & (kind == 1)
        if little.all():  # what Jazzy writes: one pass
            stamp, values, ok = self._decode(buf, start, size, False, 8)
        else:
            kind = np.where(buf[hdr] == 0, kind.astype(np.int64), -1)
            ok = np.zeros(len(start), bool)
            values = np.zeros(len(start))
            stamp = np.zeros(len(start), np.int64) if self.has_stamp else None
            for code, (_name, big, max_align) in ENCAPSULATIONS.items():
                pick = np.flatnonzero(kind == code)
                if len(pick):
                    part_stamp, values[pick], ok[pick] = self._decode(
                        buf, start[pick], size[pick], big, max_align
                    )
                    if stamp is not None:
                        stamp[pick] = part_stamp
        ok &= size >= 4
        n_ok = len(start) if ok.all() else int(np.argmin(ok))
        return stamp, values, n_ok

    def _decode(
        self, buf: np.ndarray, start: np.ndarray, size: np.ndarray, big: bool, max_align: int
    ):
        """(stamps or None, values, ok) of payloads of one encapsulation (byte order, largest
        alignment)."""
        order = ">" if big else "<"
        limit = len(buf)
        body = start + 4
        bsize = size - 4
        ok = bsize >= 0
        off: int | np.ndarray = 0
        for step in self.steps:
            if step[0] == "fix":
                align = min(step[1], max_align)
                off = ((off + align - 1) & -align) + step[2]
            else:
                off = (off + 3) & -4
                ok &= off + 4 <= bsize
                length = gather(buf, np.where(ok, body + off, 0), order + "u4").astype(np.int64)
                off = off + 4 + length
        align = min(self.align, max_align)
        off = (off + align - 1) & -align
        ok &= off + self.align <= bsize
        ok &= body + off + self.align <= limit
        pos = np.where(ok, body + off, 0)
        values = gather(buf, pos, self.dtype.replace("<", order)).astype(np.float64)
        if self.dtype == "u1" and self.type_name == "std_msgs/msg/Bool":
            values = (values != 0).astype(np.float64)
        stamp = None
        if self.has_stamp:
            bpos = np.where(ok, body, 0)
            stamp = gather(buf, bpos, order + "i4").astype(np.int64) * 1_000_000_000 + gather(
                buf, bpos + 4, order + "u4"
            ).astype(np.int64)
        return stamp, values, ok

    @cached_property
    def _read_one(self):
        """decode's reader: per encapsulation, the steps (alignments capped), the length, value and
        stamp structs; then struct reads along the steps."""
        layouts = {}
        for kind, (_name, big, max_align) in ENCAPSULATIONS.items():
            order = ">" if big else "<"
            layouts[kind] = (
                tuple(
                    (min(step[1], max_align), step[2]) if step[0] == "fix" else None
                    for step in self.steps
                ),
                struct.Struct(order + "I"),
                min(self.align, max_align),
                struct.Struct(order + self.code),
                struct.Struct(order + "iI") if self.has_stamp else None,
            )

        def read(payload) -> tuple[int | None, float]:
            steps, length, align, value, stamp = layouts[payload[0] << 8 | payload[1]]
            offset = 0  # from the end of the encapsulation header
            for step in steps:
                if step is None:  # a string: uint32 length, then its bytes
                    offset = (offset + 3) & -4
                    offset += 4 + length.unpack_from(payload, 4 + offset)[0]
                else:
                    offset = ((offset + step[0] - 1) & -step[0]) + step[1]
            offset = (offset + align - 1) & -align
            number = float(value.unpack_from(payload, 4 + offset)[0])
            if stamp is None:
                return None, number
            seconds, nanoseconds = stamp.unpack_from(payload, 4)
            return seconds * 1_000_000_000 + nanoseconds, number

        return read

    def decode(self, payload: bytes) -> tuple[int | None, float]:
        """Decode one CDR payload (bytes-like); ValueError if it is malformed or of an
        encapsulation not decoded."""
        try:
            return self._read_one(payload)
        except (IndexError, KeyError, struct.error):
            why = encapsulation_problem(bytes(payload[:4])) or f"malformed ({len(payload)} bytes)"
            raise ValueError(f"{self.type_name} CDR payload {why}") from None


@cache
def field_decoder(type_name: str, field_path: str) -> FieldDecoder:
    """Compile the decoder of ``field_path`` (validated) for input type ``type_name``."""
    name = _check_input_type(type_name)
    validate_field_path(name, field_path)
    steps: list = []
    target = field_path.split(".")

    def walk(tname: str, path: list[str]) -> tuple[int, str, str] | None:
        for f in definition(tname):
            here = path and f.name == path[0]
            if f.type in PRIMITIVES:
                size, code, dt = PRIMITIVES[f.type]
                if here and len(path) == 1:
                    return size, code, dt
                steps.append(("fix", size, size * (f.array or 1)))
            elif f.type in _STRINGS and f.array is None:
                steps.append(("str",))
            elif f.array is None:
                found = walk(f.type, path[1:] if here else [])
                if found:
                    return found
            else:  # no input type has message arrays/sequences before its numeric fields
                raise NotImplementedError(f"{tname}.{f.name}")
        return None

    size, code, dt = walk(name, target)
    fused: list = []
    for s in steps:  # merge runs of same-alignment fixed fields
        if fused and s[0] == "fix" and fused[-1][0] == "fix" and fused[-1][1] == s[1]:
            fused[-1] = ("fix", s[1], fused[-1][2] + s[2])
        else:
            fused.append(s)
    return FieldDecoder(
        name, field_path, tuple(fused), size, dt, code, definition(name)[0].name == "header"
    )


# ---------------------------------------------------------------- encoding
_PAD = [b"\0" * i for i in range(8)]
_U32 = struct.Struct("<I")
_TIME = "builtin_interfaces/msg/Time"
_CASTS = {"bool": "bool", "float32": "float", "float64": "float"}  # other primitives: int


def _all_defaults(_name: str, default):
    return default


def _getter(value):
    """``get(field name, default)`` of a message given as a mapping, an object, or None (all
    defaults)."""
    if value is None:
        return _all_defaults
    if isinstance(value, Mapping):
        return value.get
    return partial(getattr, value)


def _literal(f: Field):
    if f.default is None:
        return None
    if f.type == "bool":
        return f.default.lower() in ("true", "1")
    return float(f.default) if f.type.startswith("float") else int(f.default, 0)


def _prim_encoder(tname: str, array: int | None):
    """Encoder of a fixed array (``array`` = N) or sequence (-1) of primitives."""
    size, _, dt = PRIMITIVES[tname]
    mask = size - 1

    def enc_array(out: bytearray, x) -> None:
        arr = np.asarray([] if x is None else x, dtype=dt).reshape(-1)
        if array >= 0:
            if x is None:
                arr = np.zeros(array, dt)
            elif len(arr) != array:
                raise ValueError(f"{tname}[{array}] needs {array} values, got {len(arr)}")
        else:
            out += _PAD[-(len(out) - 4) & 3]
            out += _U32.pack(len(arr))
        if len(arr):
            out += _PAD[-(len(out) - 4) & mask]
            out += arr.tobytes()

    return enc_array


def _string_encoder(array: int | None):
    """Encoder of a fixed array (``array`` = N) or sequence (-1) of strings."""

    def one(out: bytearray, x) -> None:
        data = ("" if x is None else str(x)).encode("utf-8")
        out += _PAD[-(len(out) - 4) & 3]
        out += _U32.pack(len(data) + 1)
        out += data
        out += b"\0"

    def many(out: bytearray, xs) -> None:
        xs = list(xs or ())
        if array < 0:
            out += _PAD[-(len(out) - 4) & 3]
            out += _U32.pack(len(xs))
        for x in xs:
            one(out, x)

    return many


class _EncoderSource:
    """Python source of one message type's encoder ``(out: bytearray, value) -> None``: every
    field a few statements, nested messages and message sequences inlined, constants by name."""

    def __init__(self):
        self.lines: list[str] = []
        self.names = {"_getter": _getter, "_is_plain": _is_plain, "_int_types": (int, np.integer)}
        self._count = 0

    def fresh(self, prefix: str) -> str:
        self._count += 1
        return f"{prefix}{self._count}"

    def constant(self, value) -> str:
        name = self.fresh("k")
        self.names[name] = value
        return name

    def line(self, depth: int, text: str) -> None:
        self.lines.append("    " * depth + text)

    def pack(self, size: int, code: str) -> str:
        """Expression of the struct ``pack`` of ``code`` behind the padding that aligns it to
        ``size`` bytes (counted after the 4-byte CDR header) in ``out``."""
        packs = self.constant([struct.Struct(f"<{pad}x{code}").pack for pad in range(size)])
        if size == 1:
            return f"{packs}[0]"
        # the header's 4 bytes do not change a 2- or 4-byte alignment
        return f"{packs}[{'-(len(out) - 4) & 7' if size == 8 else f'-len(out) & {size - 1}'}]"

    def message(self, type_name: str, var: str, depth: int) -> None:
        if type_name == _TIME:  # Time also accepts an int of nanoseconds
            pack = self.pack(4, "iI")
            self.line(depth, f"if {var} is None or isinstance({var}, _int_types):")
            self.line(depth + 1, f"out += {pack}(*divmod(int({var} or 0), 1_000_000_000))")
            self.line(depth, "else:")
            self.line(depth + 1, f"get = _getter({var})")
            self.line(depth + 1, f"out += {pack}(int(get('sec', 0)), int(get('nanosec', 0)))")
            return
        fields = definition(type_name)
        if any(
            f.name == "data" for f in fields
        ):  # e.g. a float for Float64, a list for *MultiArray
            self.line(depth, f"if _is_plain({var}):")
            self.line(depth + 1, f"{var} = {{'data': {var}}}")
        get = self.fresh("get")
        self.line(depth, f"{get} = {var}.get if type({var}) is dict else _getter({var})")
        for f in fields:
            x = self.fresh("x")
            default = _literal(f)
            self.line(
                depth,
                f"{x} = {get}({f.name!r}, "
                f"{'None' if default is None else self.constant(default)})",
            )
            self.field(f, x, depth)

    def field(self, f: Field, x: str, depth: int) -> None:
        if f.type in PRIMITIVES and f.array is None:
            size, code, _ = PRIMITIVES[f.type]
            self.line(
                depth,
                f"out += {self.pack(size, code)}"
                f"({_CASTS.get(f.type, 'int')}(0 if {x} is None else {x}))",
            )
        elif f.type in PRIMITIVES:
            self.line(depth, f"{self.constant(_prim_encoder(f.type, f.array))}(out, {x})")
        elif f.type in _STRINGS and f.array is None:
            data = self.fresh("s")
            self.line(depth, f"{data} = b'' if {x} is None else str({x}).encode()")
            self.line(depth, f"out += {self.pack(4, 'I')}(len({data}) + 1)")
            self.line(depth, f"out += {data}")
            self.line(depth, "out += b'\\0'")
        elif f.type in _STRINGS:
            self.line(depth, f"{self.constant(_string_encoder(f.array))}(out, {x})")
        elif f.array is None:
            self.message(f.type, x, depth)
        else:
            items, item = self.fresh("items"), self.fresh("item")
            self.line(depth, f"{items} = list({x} or ())")
            if f.array < 0:
                self.line(depth, f"out += {self.pack(4, 'I')}(len({items}))")
            else:
                self.line(depth, f"if len({items}) != {f.array}:")
                self.line(
                    depth + 1,
                    f"raise ValueError(f'{f.type}[{f.array}] needs {f.array} elements, "
                    f"got {{len({items})}}')",
                )
            self.line(depth, f"for {item} in {items}:")
            self.message(f.type, item, depth + 1)


@cache
def _message_encoder(type_name: str):
    """The compiled encoder ``(out: bytearray, value) -> None`` of ``type_name``."""
    source = _EncoderSource()
    source.message(type_name, "value", 1)
    name = "encode_" + type_name.replace("/", "_")
    exec(
        compile("\n".join([f"def {name}(out, value):", *source.lines]), f"<{name}>", "exec"),
        source.names,
    )
    return source.names[name]


def _is_plain(v) -> bool:
    """A bare value (number, string, sequence, array), not a message object or mapping."""
    return isinstance(
        v, (str, bytes, Number, np.ndarray, np.generic, list, tuple)
    ) and not hasattr(v, "_fields")


def encode(type_name: str, value) -> bytes:
    """CDR-encode ``value`` (mapping / attribute object / shorthand) as ``type_name``.

    Nested messages are mappings or objects; missing fields take their .msg default (or zero,
    "" and []).  Shorthands: a non-mapping value fills the ``data`` field (Float64 ``1.5``,
    String ``"hi"``, Float64MultiArray ``[1.0, 2.0]``); a ``builtin_interfaces/Time`` may be an
    int of nanoseconds (``{"header": {"stamp": 1_700_000_000_000_000_000}}``).
    """
    out = bytearray(CDR_HEADER)
    _message_encoder(normalize_type(type_name))(out, value)
    return bytes(out)


@cache
def fixed_layout(type_name: str) -> np.dtype | None:
    """Packed numpy dtype of the whole CDR payload if the type has one scalar primitive field
    (Float64, Float32, Bool), else None -- used for bulk encoding."""
    fields = definition(normalize_type(type_name))
    if len(fields) != 1 or fields[0].type not in PRIMITIVES or fields[0].array is not None:
        return None
    return np.dtype([("cdr", "V4"), ("value", PRIMITIVES[fields[0].type][2])])
