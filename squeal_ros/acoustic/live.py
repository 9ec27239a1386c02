"""The live side of the detector: one call per audio message, the latest verdict for topics and
/diagnostics.

The node (the only module importing rclpy) converts each audio message to samples at full
scale 1.0 — ``np.asarray(msg.data, float) / 32768`` for Int16MultiArray, ``np.asarray(msg.data)``
for Float32MultiArray — and calls :meth:`LiveListener.on_frame` with the message's time (the
time of its last sample, s); it publishes :attr:`LiveListener.observed` on ``squeal/observed``
(std_msgs/Bool) and :attr:`LiveListener.frequency_hz` on ``squeal/observed_frequency``
(std_msgs/Float64, Hz, 0 when none) when :meth:`on_frame` returns True, and adds
:meth:`LiveListener.diagnostics` to its /diagnostics status. One call costs one short-time
spectrum per half frame of audio (see ``bench/bench_acoustic.py``).
"""

from __future__ import annotations

import math

import numpy as np

from .detector import DetectorSettings, SquealDetector
from .frames import AudioCheck, check_frame

__all__ = ["LiveListener"]


class LiveListener:
    """Audio messages in, the current observed-squeal state out (no ROS)."""

    def __init__(self, settings: DetectorSettings):
        self.detector = SquealDetector(settings)
        self.check = AudioCheck()
        # observed: the latest frame ends a run of prominent-tone frames of at least min_duration_s
        self.observed = False
        self.frequency_hz = 0.0  # its tone's frequency while observed, else 0
        self.level_db = math.nan  # its tone's level (settings.level_unit) while observed
        self.frame_time_s: float | None = None  # centre of the latest analysed frame

    def on_frame(self, samples, end_time_s: float, sample_rate_hz: float | None = None) -> bool:
        """Take one message's samples (full scale 1.0) whose last sample is at ``end_time_s`` (s),
        and the rate it declares if any; True when a frame was analysed (the outputs are then to be
        published)."""
        samples = np.asarray(samples, dtype=float).ravel()
        problems = check_frame(samples, 1.0, sample_rate_hz, self.detector.settings.sample_rate_hz)
        if not self.check.note(problems, end_time_s):
            return False
        self.check.samples += len(samples)
        frames = self.detector.push(samples, end_time_s)
        if not len(frames):
            return False
        self.observed = bool(frames.squeal[-1])
        self.frequency_hz = float(frames.frequency_hz[-1]) if self.observed else 0.0
        self.level_db = float(frames.level_db[-1]) if self.observed else math.nan
        self.frame_time_s = float(frames.time_s[-1])
        return True

    def diagnostics(self) -> dict[str, str]:
        """KeyValue pairs for /diagnostics: the verdict, the heard episodes so far and the audio's
        faults."""
        values = {
            "observed_squeal": str(self.observed).lower(),
            "observed_frequency_hz": f"{self.frequency_hz:.2f}",
            "observed_level_db": "" if math.isnan(self.level_db) else f"{self.level_db:.1f}",
            "observed_episodes": str(len(self.detector.episodes)),
            "audio_frames": str(self.check.frames),
            "audio_gaps": str(self.detector.gaps),
        }
        counts = dict(
            self.check.counts,
            out_of_order=self.check.counts["out_of_order"] + self.detector.out_of_order,
        )
        values.update({f"audio_{name}": str(count) for name, count in counts.items()})
        return values
