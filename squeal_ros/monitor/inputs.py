"""The monitor's inputs: validation of their samples, the last good values and the counters."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["COUNTS", "FUTURE", "OUT_OF_ORDER", "REJECTED", "UNSET", "InputChannels", "as_float"]


def as_float(value) -> float:
    """``float(value)``, NaN (an invalid sample) when it has none."""
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return math.nan


# Per-input counters, rows of InputChannels.counts (and of the counts offer gives).
COUNTS = REJECTED, OUT_OF_ORDER, FUTURE, UNSET = range(4)


class InputChannels:
    """Samples of C inputs (SI value, stamp in s): per input the last good one is kept until it
    goes stale.

    A sample's stamp is judged first: it is rejected when it is not finite, unset (0) or
    further than ``max_future_s`` ahead of the sample's reference time (when it has one);
    such a stamp is never taken as the input's latest. Otherwise the sample is dropped as
    out of order when its stamp is earlier than the latest stamp seen on its input (equal
    stamps are accepted: sim time advances in steps), and rejected when its value is not
    finite or outside the input's [low, high]. The state is arrays over the inputs, so
    that samples of all inputs are taken together; the counts survive :meth:`clear`.
    """

    __slots__ = ("value", "stamp_s", "latest_stamp_s", "counts", "_counted")

    def __init__(self, count: int):
        self.counts = np.zeros(
            (len(COUNTS), count), dtype=np.int64
        )  # per row of COUNTS, per input
        self._counted = None, None  # (names, counts as lists) and the dicts when last asked for
        self.clear()

    def clear(self) -> None:
        """Forget the held values and stamps (a reset of the monitor's time); keep the counts."""
        count = self.counts.shape[1]
        self.value = np.full(count, np.nan)  # last good value per input (SI), NaN: none yet
        self.stamp_s = np.full(count, np.nan)  # its stamp (s)
        self.latest_stamp_s = np.full(
            count, -np.inf
        )  # latest valid stamp, in order, good value or not (s)

    def take(
        self,
        stamp_s: float,
        input_: int,
        value: float,
        low: float,
        high: float,
        reference_s: float | None,
        max_future_s: float,
    ) -> bool:
        """Take one sample (the rules of :meth:`offer` without numpy): whether it is in order."""
        unset = stamp_s == 0.0
        future = reference_s is not None and stamp_s - reference_s > max_future_s
        valid = math.isfinite(stamp_s) and not unset and not future
        latest = self.latest_stamp_s.item(input_)
        in_order = valid and stamp_s >= latest
        good = in_order and low <= value <= high
        out_of_order = valid and not in_order
        if not good:  # a good sample counts nowhere (the usual case: no numpy element writes)
            counts = self.counts
            counts[REJECTED, input_] += not out_of_order
            counts[OUT_OF_ORDER, input_] += out_of_order
            counts[FUTURE, input_] += future
            counts[UNSET, input_] += unset
        if in_order:
            self.latest_stamp_s[input_] = stamp_s
        if good:
            self.value[input_], self.stamp_s[input_] = value, stamp_s
        return in_order

    def count_dicts(self, names) -> list[dict[str, int]]:
        """The counts as one new dict (input name → count) per row of :data:`COUNTS` (made from
        the dicts of the last call while the counts stay the same: they mostly do)."""
        key = names, self.counts.tolist()
        if key != self._counted[0]:
            self._counted = key, [dict(zip(names, row)) for row in key[1]]
        return [counts.copy() for counts in self._counted[1]]

    @staticmethod
    def valid_stamps(
        stamps_s: np.ndarray, reference_s: np.ndarray | None, max_future_s: float
    ) -> tuple[np.ndarray, ...]:
        """Per sample: whether its stamp is valid, unset (0), and too far ahead of its reference
        (P,) each."""
        unset = stamps_s == 0.0
        # non-finite stamps (inf - inf) and hostile ones (1e308 - -1e308 = inf): as in floats
        with np.errstate(invalid="ignore", over="ignore"):
            future = (
                np.zeros(len(stamps_s), dtype=bool)
                if reference_s is None
                else stamps_s - reference_s > max_future_s
            )
        return np.isfinite(stamps_s) & ~unset & ~future, unset, future

    def latest_before(
        self, stamps_s: np.ndarray, index: np.ndarray, valid: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(latest valid stamp of each sample's input before it (P,), the same per input after
        each sample (P + 1, C))."""
        count, inputs = len(stamps_s), len(self.value)
        # flat index of each sample's input in the row after it
        own = (np.arange(count) + 1) * inputs + index
        latest = np.full((count + 1, inputs), -np.inf)
        latest[0] = self.latest_stamp_s
        latest.put(own, np.where(valid, stamps_s, -np.inf))
        np.maximum.accumulate(latest, axis=0, out=latest)
        return latest.take(own - inputs), latest

    def offer(
        self,
        stamps_s: np.ndarray,
        index: np.ndarray,
        values: np.ndarray,
        low: np.ndarray,
        high: np.ndarray,
        reference_s: np.ndarray | None = None,
        max_future_s: float = np.inf,
    ):
        """Take P samples in arrival order (float arrays: stamp s, SI value; ``index`` their input;
        ``reference_s`` their reference times, s, or None).

        ``low``, ``high``: the valid range per input (finite). Returns whether each sample is in
        order (its stamp valid and not earlier than any before it on its input) (P,); the inputs'
        values and stamps before these samples followed by the samples' own (C + P,) each; and,
        before the samples (row 0) and after each (row k + 1), per input: the index into those of
        its last good value (P + 1, C) and the counts of :data:`COUNTS` (4, P + 1, C).
        The state is then that after the last sample.
        """
        count, inputs = len(stamps_s), len(self.value)
        order = np.arange(count)
        own = (order + 1) * inputs + index  # flat index of each sample's input in the row after it
        valid, unset, future = self.valid_stamps(stamps_s, reference_s, max_future_s)
        before, latest = self.latest_before(stamps_s, index, valid)
        in_order = valid & (stamps_s >= before)
        good = (
            in_order & (values >= low[index]) & (values <= high[index])
        )  # finite bounds: NaN and ±inf fail
        out_of_order = valid & ~in_order
        counts = np.zeros((len(COUNTS), count + 1, inputs), dtype=np.int64)
        counts[:, 0] = self.counts
        counts[REJECTED].put(own, ~(good | out_of_order))  # rejected: the rest
        counts[OUT_OF_ORDER].put(own, out_of_order)
        counts[FUTURE].put(own, future)
        counts[UNSET].put(own, unset)
        counts.cumsum(axis=1, out=counts)
        last_good = np.zeros((count + 1, inputs), dtype=np.intp)
        last_good[0] = np.arange(inputs)
        last_good.put(own, np.where(good, inputs + order, 0))
        np.maximum.accumulate(last_good, axis=0, out=last_good)
        held_values, held_stamps = (
            np.concatenate((self.value, values)),
            np.concatenate((self.stamp_s, stamps_s)),
        )
        self.value, self.stamp_s = held_values[last_good[-1]], held_stamps[last_good[-1]]
        self.latest_stamp_s, self.counts = latest[-1].copy(), counts[:, -1].copy()
        return in_order, held_values, held_stamps, last_good, counts
