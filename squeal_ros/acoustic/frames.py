"""Checks of incoming audio frames: what is wrong is counted and named, never fatal.

A frame (one message, or one block of a WAV file) is *dropped* when it is empty, holds a
NaN or infinity, comes at another sample rate than the configured one, or cannot be decoded;
the time it would have covered is then a gap for the detector. A frame that reaches full scale
is *clipped*: it is kept (a clipped squeal is still a tone) and counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["AudioCheck", "PROBLEMS", "check_frame"]

PROBLEMS = (
    "empty",
    "non_finite",
    "wrong_rate",
    "undecodable",
    "out_of_order",
    "clipped",
)  # names in the counts
DROPPED = frozenset(PROBLEMS) - {
    "clipped",
    "out_of_order",
}  # the detector drops out-of-order chunks itself


def check_frame(
    samples: np.ndarray,
    full_scale: float = 1.0,
    sample_rate_hz: float | None = None,
    expected_rate_hz: float | None = None,
) -> list[str]:
    """The problems of one frame (names from :data:`PROBLEMS`; empty list when it is good).

    ``samples`` in the message's own unit with ``full_scale`` its largest magnitude (1.0 for
    float PCM, 32768 for int16); ``sample_rate_hz`` is the rate the frame declares, when it does.
    """
    if (
        expected_rate_hz is not None
        and sample_rate_hz is not None
        and sample_rate_hz != expected_rate_hz
    ):
        return ["wrong_rate"]
    if not len(samples):
        return ["empty"]
    if not np.isfinite(samples).all():
        return ["non_finite"]
    peak = np.max(np.abs(samples))
    return ["clipped"] if peak >= full_scale * (1.0 - 1.0 / 32768.0) else []


@dataclass
class AudioCheck:
    """Counts of frames and of each problem, and the first of each problem's times (s) for the
    report."""

    frames: int = 0
    samples: int = 0
    counts: dict = field(default_factory=lambda: dict.fromkeys(PROBLEMS, 0))
    first_s: dict = field(default_factory=dict)

    def note(self, problems: list[str], time_s: float) -> bool:
        """Count one frame's problems; True when the frame is to be used."""
        self.frames += 1
        for problem in problems:
            self.counts[problem] += 1
            self.first_s.setdefault(problem, time_s)
        return not DROPPED.intersection(problems)

    def to_dict(self) -> dict:
        return {
            "frames": self.frames,
            "samples": self.samples,
            **self.counts,
            "first_problem_s": {
                name: self.first_s[name] for name in PROBLEMS if name in self.first_s
            },
        }
