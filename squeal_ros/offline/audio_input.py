"""Microphone audio for the replay, from a bag topic or a WAV file beside the bag, through the
squeal detector.

**In a bag**: ``validation.audio.topic`` (matched like every topic), of a type of
:data:`squeal_ros.bag.audio.AUDIO_MESSAGE_TYPES` (the fields read are listed there). A frame's
log time is the time of its last sample; frames follow each other unless the log times say
otherwise (:meth:`SquealDetector.push`: a gap is a gap, never stretched).

**Beside a bag**: ``--audio FILE.wav`` (PCM 8/16/24/32-bit or float, any rate, the first
channel; :func:`scipy.io.wavfile.read`), its first sample at ``--audio-start`` (ISO 8601; UTC
when no zone is given) or ``--audio-offset`` seconds after the bag's first message (default 0).

**Bad audio** — empty frames, NaN or infinite samples, a declared rate other than the configured
one, undecodable messages — is dropped and counted by name, clipped frames are kept and counted,
frames before the previous one are dropped and counted (:mod:`squeal_ros.acoustic.frames`); none
stops the replay. Damage of the bag ends the audio where it is and is reported like any damage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np

from ..acoustic import AudioCheck, DetectorSettings, FrameResults, SquealDetector, check_frame
from ..acoustic.detector import AcousticEpisode
from ..bag import BagCorruptError, BagInfo
from ..bag.audio import iter_audio_frames
from .validation import EpisodeTracker

__all__ = ["HeardSqueal", "listen_bag", "listen_wav", "read_wav", "wav_start_s"]

_FRAMES_PER_PUSH = 50  # frames analysed together (one spectrogram per stretch)
RATE_TOLERANCE = (
    0.05  # relative difference of the implied and the configured rate that is a mismatch
)
_WAV_FRAME_S = 0.1  # WAV samples checked as one frame


@dataclass
class HeardSqueal:
    """What the microphone heard: episodes, per-frame results (for the plot) and the audio's
    faults."""

    source: str  # the bag topic or the WAV path
    settings: DetectorSettings
    check: AudioCheck = field(default_factory=AudioCheck)
    episodes: list[AcousticEpisode] = field(default_factory=list)
    frames: FrameResults | None = None
    first_s: float | None = None  # time of the first and last analysed sample (s)
    last_s: float | None = None
    gaps: int = 0
    error: str | None = None  # damage of the bag that ended the audio
    implied_rate_hz: float | None = (
        None  # samples after the first good frame / the log time they span
    )

    @property
    def rate_mismatch(self) -> bool:
        """The log times imply a rate more than RATE_TOLERANCE off the configured one (a wrong
        sample_rate_hz)."""
        return (
            self.implied_rate_hz is not None
            and abs(self.implied_rate_hz / self.settings.sample_rate_hz - 1) > RATE_TOLERANCE
        )

    def track(self) -> EpisodeTracker:
        """The heard squeal as an observed-squeal record (active inside an episode), for the
        validation."""
        tracker = EpisodeTracker()
        if self.first_s is None:
            return tracker
        stamps = (
            [self.first_s]
            + [t for e in self.episodes for t in (e.start_s, e.end_s)]
            + [self.last_s]
        )
        active = [False] + [True, False] * len(self.episodes) + [False]
        tracker.add(np.maximum.accumulate(np.array(stamps)), np.array(active))
        return tracker

    def record(self) -> tuple[float, float] | None:
        return None if self.first_s is None else (self.first_s, self.last_s)

    def summary(self) -> dict:
        """The ``audio`` part of ``validation.acoustic``: source, rate, span, frames and faults."""
        return {
            "source": self.source,
            "sample_rate_hz": self.settings.sample_rate_hz,
            "level_unit": self.settings.level_unit,
            "duration_s": None if self.first_s is None else self.last_s - self.first_s,
            **self.check.to_dict(),
            "gaps": self.gaps,
            "implied_sample_rate_hz": self.implied_rate_hz,
            "rate_mismatch": self.rate_mismatch,
            "error": self.error,
        }


def _detect(source: str, settings: DetectorSettings, frames) -> HeardSqueal:
    """Check each ``(end time s, samples or None, declared rate or None)`` frame and run the good
    ones through the detector, ``_FRAMES_PER_PUSH`` at a time; bag damage ends the audio."""
    heard, detector = HeardSqueal(source, settings), SquealDetector(settings)
    parts, chunks, ends = [], [], []
    first = None  # (end time s, samples counted before it) of the first good frame
    try:
        for end_s, samples, rate in frames:
            problems = (
                ["undecodable"]
                if samples is None
                else check_frame(samples, 1.0, rate, settings.sample_rate_hz)
            )
            if heard.check.note(problems, end_s):
                first = first or (end_s, heard.check.samples + len(samples))
                if end_s > first[0]:
                    heard.implied_rate_hz = (heard.check.samples + len(samples) - first[1]) / (
                        end_s - first[0]
                    )
                heard.check.samples += len(samples)
                chunks.append(samples)
                ends.append(end_s)
            if len(chunks) >= _FRAMES_PER_PUSH:
                parts.append(detector.push_many(chunks, ends))
                chunks, ends = [], []
    except BagCorruptError as damage:
        heard.error = str(damage)
    parts.append(detector.push_many(chunks, ends))
    heard.episodes = detector.finish()
    heard.gaps = detector.gaps
    heard.check.counts["out_of_order"] += detector.out_of_order
    parts = [part for part in parts if len(part)]
    if parts:
        heard.frames = FrameResults(
            *(
                np.concatenate([getattr(p, name) for p in parts])
                for name in FrameResults.__dataclass_fields__
            )
        )
        half_window = 0.5 * detector.window / settings.sample_rate_hz
        heard.first_s = float(heard.frames.time_s[0] - half_window)
        heard.last_s = float(heard.frames.time_s[-1] + half_window)
    return heard


def listen_bag(info: BagInfo, topic: str, values: dict) -> HeardSqueal:
    """Run the detector over the audio topic of a bag (module rules)."""
    frames = (
        (1e-9 * f.log_time_ns, f.samples, f.sample_rate_hz) for f in iter_audio_frames(info, topic)
    )
    return _detect(topic, DetectorSettings.from_parameters(values), frames)


def read_wav(path: str) -> tuple[float, np.ndarray]:
    """(sample rate in Hz, the first channel at full scale 1.0) of a WAV file; ValueError naming
    what is wrong."""
    from scipy.io import wavfile  # on use: scipy stays off the import of every command

    try:
        rate, data = wavfile.read(path, mmap=False)
    except (OSError, ValueError) as error:
        raise ValueError(f"not a readable WAV file ({error})") from None
    if data.ndim > 1:
        data = data[:, 0]
    if data.dtype.kind == "f":
        samples = data.astype(float)
    elif data.dtype == np.uint8:
        samples = (data.astype(float) - 128.0) / 128.0
    else:  # int16, int32 and 24-bit (read left-justified into int32)
        samples = data.astype(float) / float(-np.iinfo(data.dtype).min)
    return float(rate), samples


def wav_start_s(start_iso: str | None, offset_s: float | None, bag_start_ns: int | None) -> float:
    """Time (s since the epoch) of a WAV's first sample (module rules); ValueError naming the
    option."""
    if start_iso is not None:
        try:
            moment = datetime.fromisoformat(start_iso.replace("Z", "+00:00"))
        except ValueError:
            raise ValueError(
                f"--audio-start {start_iso!r} is not an ISO 8601 time (e.g. 2026-06-01T08:00:00Z)"
            ) from None
        if moment.tzinfo is None:
            moment = moment.replace(tzinfo=timezone.utc)
        return moment.timestamp()
    offset = 0.0 if offset_s is None else offset_s
    if not math.isfinite(offset):
        raise ValueError(f"--audio-offset {offset_s!r} must be a finite number of seconds")
    return 1e-9 * (bag_start_ns or 0) + offset


def listen_wav(path: str, start_s: float, values: dict) -> HeardSqueal:
    """Run the detector over a WAV file whose first sample is at ``start_s`` (s), at the file's own
    rate, checked in frames of ``_WAV_FRAME_S``."""
    rate, samples = read_wav(path)
    size = max(1, int(_WAV_FRAME_S * rate))
    frames = (
        (
            start_s + (min(begin + size, len(samples)) - 1) / rate,
            samples[begin : begin + size],
            None,
        )
        for begin in range(0, max(len(samples), 1), size)
    )
    return _detect(path, DetectorSettings.from_parameters(values, sample_rate_hz=rate), frames)
