"""Audio frames from ROS 2 MCAP bags: whole messages of one topic, decoded by the bag's own schema.

Supported types and the fields read (PCM samples are returned as floats, full scale ±1.0):

* ``std_msgs/msg/Int16MultiArray``: ``data`` / 32768; ``std_msgs/msg/Float32MultiArray``: ``data``
  (mono; the layout is not read). The rate is ``validation.audio.sample_rate_hz``.
* ``audio_common_msgs/msg/AudioData`` and ``AudioDataStamped`` (``audio.*``), in either
  layout of that package: ``uint8[] data`` (ros-drivers/audio_common: the raw stream of
  ``audio_capture`` with ``format: wave``, read as signed 16-bit little-endian mono PCM at
  ``validation.audio.sample_rate_hz``), or the typed arrays ``float32_data``, ``int32_data``,
  ``int16_data``, ``int8_data``, ``uint8_data`` (the first non-empty one; unsigned 8-bit PCM is
  offset by 128).
* ``audio_common_msgs/msg/AudioStamped`` (``header``, ``audio.audio_data.*`` as above,
  ``audio.info.channels`` and ``audio.info.rate``): interleaved channels, the first is read;
  ``info.rate`` is the frame's declared rate (a frame at another rate than configured is
  counted as ``wrong_rate``).

The layout comes from the ros2msg schema text the bag carries (rosbag2 writes the full
definition with its dependencies), so no ROS installation is needed; ``header`` is not read
(a frame's time is its log time). CDR as in :mod:`.messages`: little-endian, alignment
relative to the end of the 4-byte encapsulation header.

Why our own decoder and not ``mcap_ros2``'s: a 1600-sample Int16MultiArray frame takes 8–16 µs
here against 570–625 µs there (the same values), which alone would cap the acoustic replay near
160× real time against its goal of 200× (README, Performance).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from .errors import BagTopicError
from .messages import CDR_HEADER, PRIMITIVES, Field, normalize_type, parse_msg
from .reader import BagInfo, iter_messages

__all__ = [
    "AUDIO_MESSAGE_TYPES",
    "AudioFrame",
    "decode_cdr",
    "iter_audio_frames",
    "schema_definitions",
]

AUDIO_MESSAGE_TYPES = (
    "std_msgs/msg/Int16MultiArray",
    "std_msgs/msg/Float32MultiArray",
    "audio_common_msgs/msg/AudioData",
    "audio_common_msgs/msg/AudioStamped",
    "audio_common_msgs/msg/AudioDataStamped",
)
_TYPED_ARRAYS = (
    ("float32_data", 1.0, 0.0),
    ("int32_data", 2.0**31, 0.0),
    ("int16_data", 32768.0, 0.0),
    ("int8_data", 128.0, 0.0),
    ("uint8_data", 128.0, 128.0),
)  # field, full scale, offset
_SECTION = re.compile(r"^={10,}\s*\nMSG: *(\S+)\s*\n", re.MULTILINE)


class AudioFrame(NamedTuple):
    """One message: ``log_time_ns``, ``samples`` (float64, full scale 1.0; None when undecodable)
    and ``sample_rate_hz`` when the message declares one."""

    log_time_ns: int
    samples: np.ndarray | None
    sample_rate_hz: float | None


def schema_definitions(type_name: str, text: str) -> dict[str, tuple[Field, ...]]:
    """Every message definition in a ros2msg schema text
    (the main type first, then each ``MSG:`` section)."""
    parts = _SECTION.split(text)
    names = [normalize_type(type_name)] + [normalize_type(name) for name in parts[1::2]]
    return {name: parse_msg(body, name.split("/")[0]) for name, body in zip(names, parts[0::2])}


def decode_cdr(payload: bytes, type_name: str, definitions: dict[str, tuple[Field, ...]]) -> dict:
    """A CDR message as nested dicts; sequences of primitives as numpy arrays
    (ValueError when malformed)."""
    if payload[:2] != CDR_HEADER[:2]:
        raise ValueError("not little-endian plain CDR")
    buffer = memoryview(payload)[4:]
    value, _ = _decode(buffer, 0, normalize_type(type_name), definitions)
    return value


def _align(position: int, size: int) -> int:
    return position + (-position % size)


def _decode(buffer, position: int, type_name: str, definitions) -> tuple[dict, int]:
    if type_name == "builtin_interfaces/msg/Time" and type_name not in definitions:
        definitions = {
            **definitions,
            type_name: (Field("int32", "sec", None), Field("uint32", "nanosec", None)),
        }
    try:
        fields = definitions[type_name]
    except KeyError:
        raise ValueError(f"the schema lacks {type_name}") from None
    message = {}
    for f in fields:
        count = 1 if f.array is None else f.array
        if f.array == -1:
            position = _align(position, 4)
            count = (
                int(np.frombuffer(buffer, "<u4", 1, position)[0])
                if position + 4 <= len(buffer)
                else -1
            )
            if count < 0:
                raise ValueError("message cut short")
            position += 4
        if f.type in PRIMITIVES:
            size, _code, dtype = PRIMITIVES[f.type]
            position = _align(position, size)
            if position + size * count > len(buffer):
                raise ValueError("message cut short")
            values = np.frombuffer(buffer, dtype, count, position)
            position += size * count
            message[f.name] = values if f.array is not None else values[0].item()
        elif f.type in ("string", "wstring"):
            texts = []
            for _ in range(count):
                position = _align(position, 4)
                length = (
                    int(np.frombuffer(buffer, "<u4", 1, position)[0])
                    if position + 4 <= len(buffer)
                    else -1
                )
                if length < 0 or position + 4 + length > len(buffer):
                    raise ValueError("message cut short")
                texts.append(
                    bytes(buffer[position + 4 : position + 4 + max(length - 1, 0)]).decode(
                        "utf-8", "replace"
                    )
                )
                position += 4 + length
            message[f.name] = texts if f.array is not None else texts[0]
        else:
            items = []
            for _ in range(count):
                item, position = _decode(buffer, position, f.type, definitions)
                items.append(item)
            message[f.name] = items if f.array is not None else items[0]
    return message, position


def _pcm(audio_data: dict) -> np.ndarray:
    """Samples (full scale 1.0) of an audio_common_msgs AudioData (either layout)."""
    if "data" in audio_data:
        raw = np.asarray(audio_data["data"], np.uint8)
        return np.frombuffer(raw[: len(raw) // 2 * 2].tobytes(), "<i2") / 32768.0
    for name, full_scale, offset in _TYPED_ARRAYS:
        values = audio_data.get(name)
        if values is not None and len(values):
            return (np.asarray(values, float) - offset) / full_scale
    return np.zeros(0)


def audio_samples(message: dict, type_name: str) -> tuple[np.ndarray, float | None]:
    """(samples at full scale 1.0, declared rate in Hz or None) of a decoded audio message
    (module rules)."""
    if type_name == "std_msgs/msg/Int16MultiArray":
        return np.asarray(message["data"], float) / 32768.0, None
    if type_name == "std_msgs/msg/Float32MultiArray":
        return np.asarray(message["data"], float), None
    if type_name == "audio_common_msgs/msg/AudioData":
        return _pcm(message), None
    if type_name == "audio_common_msgs/msg/AudioDataStamped":
        return _pcm(message["audio"]), None
    audio = message["audio"]
    channels = max(int(audio["info"]["channels"]), 1)
    return _pcm(audio["audio_data"])[::channels], float(audio["info"]["rate"])


def iter_audio_frames(info: BagInfo, topic: str) -> Iterator[AudioFrame]:
    """Every message of ``topic`` as an :class:`AudioFrame`, in file order
    (:func:`.reader.iter_messages`);
    BagCorruptError after the last readable frame of a damaged bag.

    BagTopicError before anything is read when the topic is missing or not an audio type."""
    found = info.topics.get(topic)
    if found is None or found.type not in AUDIO_MESSAGE_TYPES:
        raise BagTopicError(
            f"audio topic {topic} is {'missing' if found is None else f'of type {found.type}'}; "
            f"supported audio types: {', '.join(AUDIO_MESSAGE_TYPES)}"
        )
    return _frames(info, topic, found.type)


def _frames(info: BagInfo, topic: str, type_name: str) -> Iterator[AudioFrame]:
    definitions = None  # from the first ros2msg schema of the topic's type in the bag
    for scan in info._scans:
        for name, schema_id, _encoding in scan.channels.values():
            schema, encoding, text = scan.schemas.get(schema_id, ("", "", b""))
            if (
                definitions is None
                and name == topic
                and schema == type_name
                and encoding == "ros2msg"
            ):
                definitions = schema_definitions(type_name, text.decode("utf-8", "replace"))
    for message in iter_messages(info.path):
        if message.topic != topic:
            continue
        samples, rate = None, None
        if definitions is not None:
            try:
                samples, rate = audio_samples(
                    decode_cdr(message.data, type_name, definitions), type_name
                )
            except (ValueError, KeyError, TypeError, IndexError):
                samples = None
        yield AudioFrame(message.log_time_ns, samples, rate)
