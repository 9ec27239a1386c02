"""One monitor input: validation of its samples, the last good value and its counters."""
from __future__ import annotations

import math

__all__ = ["InputChannel"]


def _as_float(value) -> float:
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

    def offer(self, stamp_s, value, low: float, high: float) -> bool:
        """Take a sample if it is valid; True when its stamp is in order (time advanced)."""
        stamp_s, value = _as_float(stamp_s), _as_float(value)
        if not math.isfinite(stamp_s):
            self.rejected += 1
            return False
        if stamp_s < self.latest_stamp_s:
            self.out_of_order += 1
            return False
        self.latest_stamp_s = stamp_s
        if math.isfinite(value) and low <= value <= high:
            self.value, self.stamp_s = value, stamp_s
        else:
            self.rejected += 1
        return True

    def age_s(self, now_s: float) -> float:
        """Age of the last good value at ``now_s`` (s); inf when there is none."""
        return math.inf if self.stamp_s is None else now_s - self.stamp_s
