"""One monitor input: validation of its samples, the last good value and its counters."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["InputChannel", "as_float"]


def as_float(value) -> float:
    """``float(value)``, NaN (an invalid sample) when it has none."""
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return math.nan


class InputChannel:
    """Samples of one input (SI value, stamp in s): the last good one is kept until it goes stale.

    A sample is dropped as out of order when its stamp is earlier than the last stamp seen
    on this input (equal stamps are accepted: sim time advances in steps), and rejected
    when its stamp or value is not finite or the value is outside [low, high].
    """

    __slots__ = ("value", "stamp_s", "latest_stamp_s", "rejected", "out_of_order")

    def __init__(self):
        self.value: float | None = None  # last good value (SI)
        self.stamp_s: float | None = None  # its stamp (s)
        self.latest_stamp_s = -math.inf  # last in-order stamp, good value or not (s)
        self.rejected = 0  # samples with a non-finite stamp or an invalid value
        self.out_of_order = 0  # samples older than the last one seen

    def offer(self, stamps_s: np.ndarray, values: np.ndarray, low: float, high: float) -> tuple[np.ndarray, ...]:
        """Take samples in arrival order (float arrays: stamp s, SI value).

        Returns boolean arrays, one entry per sample: in order (the stamp is not earlier than
        any before it), good (kept as the value), rejected, out of order. The state is then
        that after the last sample.
        """
        finite = np.isfinite(stamps_s)
        latest = np.maximum.accumulate(np.where(finite, stamps_s, -np.inf))
        previous = np.maximum(np.concatenate(([-np.inf], latest[:-1])), self.latest_stamp_s)
        in_order = finite & (stamps_s >= previous)
        good = in_order & np.isfinite(values) & (values >= low) & (values <= high)
        rejected = ~good & (in_order | ~finite)
        out_of_order = finite & ~in_order
        if len(stamps_s):
            self.latest_stamp_s = max(self.latest_stamp_s, float(latest[-1]))
            self.rejected += int(np.count_nonzero(rejected))
            self.out_of_order += int(np.count_nonzero(out_of_order))
            kept = np.flatnonzero(good)
            if kept.size:
                self.value, self.stamp_s = float(values[kept[-1]]), float(stamps_s[kept[-1]])
        return in_order, good, rejected, out_of_order
