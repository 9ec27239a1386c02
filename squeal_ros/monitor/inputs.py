"""The monitor's inputs: validation of their samples, the last good values and the counters."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["InputChannels", "as_float"]


def as_float(value) -> float:
    """``float(value)``, NaN (an invalid sample) when it has none."""
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return math.nan


class InputChannels:
    """Samples of C inputs (SI value, stamp in s): per input the last good one is kept until it goes stale.

    A sample is dropped as out of order when its stamp is earlier than the last stamp seen
    on its input (equal stamps are accepted: sim time advances in steps), and rejected
    when its stamp or value is not finite or the value is outside the input's [low, high].
    The state is arrays over the inputs, so that samples of all inputs are taken together.
    """

    __slots__ = ("value", "stamp_s", "latest_stamp_s", "counts")

    def __init__(self, count: int):
        self.value = np.full(count, np.nan)  # last good value per input (SI), NaN: none yet
        self.stamp_s = np.full(count, np.nan)  # its stamp (s)
        self.latest_stamp_s = np.full(count, -np.inf)  # last in-order stamp, good value or not (s)
        self.counts = np.zeros((2, count), dtype=np.int64)  # rejected (non-finite stamp or invalid value), out of order

    def offer(self, stamps_s: np.ndarray, index: np.ndarray, values: np.ndarray, low: np.ndarray, high: np.ndarray):
        """Take P samples in arrival order (float arrays: stamp s, SI value; ``index`` their input).

        ``low``, ``high``: the valid range per input (finite). Returns whether each sample is in order
        (its stamp not earlier than any before it on its input) (P,); the inputs' values and
        stamps before these samples followed by the samples' own (C + P,) each; and, before the
        samples (row 0) and after each (row k + 1), per input: the index into those of its
        last good value (P + 1, C) and the rejected and out-of-order counts (2, P + 1, C).
        The state is then that after the last sample.
        """
        count, inputs = len(stamps_s), len(self.value)
        order = np.arange(count)
        own = (order + 1) * inputs + index  # flat index of each sample's input in the row after it
        finite = np.isfinite(stamps_s)
        latest = np.full((count + 1, inputs), -np.inf)
        latest[0] = self.latest_stamp_s
        latest.put(own, np.where(finite, stamps_s, -np.inf))
        np.maximum.accumulate(latest, axis=0, out=latest)
        in_order = finite & (stamps_s >= latest.take(own - inputs))
        good = in_order & (values >= low[index]) & (values <= high[index])  # finite bounds: NaN and ±inf fail
        out_of_order = finite & ~in_order
        counts = np.zeros((2, count + 1, inputs), dtype=np.int64)
        counts[:, 0] = self.counts
        counts[0].put(own, ~(good | out_of_order))  # rejected: the rest
        counts[1].put(own, out_of_order)
        counts.cumsum(axis=1, out=counts)
        last_good = np.zeros((count + 1, inputs), dtype=np.intp)
        last_good[0] = np.arange(inputs)
        last_good.put(own, np.where(good, inputs + order, 0))
        np.maximum.accumulate(last_good, axis=0, out=last_good)
        held_values, held_stamps = np.concatenate((self.value, values)), np.concatenate((self.stamp_s, stamps_s))
        self.value, self.stamp_s = held_values[last_good[-1]], held_stamps[last_good[-1]]
        self.latest_stamp_s, self.counts = latest[-1].copy(), counts[:, -1].copy()
        return in_order, held_values, held_stamps, last_good, counts
