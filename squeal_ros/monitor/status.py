"""Assessment status with hysteresis, so that it does not chatter around alpha_c."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

__all__ = ["Status", "StatusLatch", "Thresholds"]


class Status(IntEnum):
    """Status of an assessment; the values are the diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


# The levels as plain ints, for numpy (which converts IntEnum members slowly).
_OK, _WARN, _ERROR = int(Status.OK), int(Status.WARN), int(Status.ERROR)


@dataclass(frozen=True)
class Thresholds:
    """Risk thresholds: a level is entered at or above ``*_on`` and left below ``*_off``."""

    warn_on: float
    warn_off: float
    error_on: float
    error_off: float

    def level(self, current: Status, risk):
        """The level a risk (a float, or an array of them) calls for, given the current status
        (STALE starts afresh)."""
        error_at = self.error_off if current is Status.ERROR else self.error_on
        warn_at = self.warn_off if current in (Status.WARN, Status.ERROR) else self.warn_on
        if not isinstance(risk, np.ndarray):
            return (
                Status.ERROR if risk >= error_at else Status.WARN if risk >= warn_at else Status.OK
            )
        return np.where(risk >= error_at, _ERROR, np.where(risk >= warn_at, _WARN, _OK))


class StatusLatch:
    """The current status and when it was entered (s, monitor time).

    Risk-driven changes wait until the status has been held ``hold_s``, except the first
    one after STALE; statuses the inputs impose (STALE, OK when stationary, ERROR outside
    the model) apply at once. :meth:`run` takes a whole sequence (one implementation for
    the live monitor, one assessment at a time, and the replay, many at once).
    """

    __slots__ = ("status", "since_s")

    def __init__(self):
        self.status = Status.STALE
        self.since_s = -math.inf

    def step(
        self, imposed: int, risk: float, stamp_s: float, thresholds: Thresholds, hold_s: float
    ) -> int:
        """The status of one assessment (the rule of :meth:`run` for a sequence of one, without
        numpy)."""
        status = self.status
        level = int(thresholds.level(status, risk)) if imposed < 0 else imposed
        if level != status and (
            imposed >= 0 or status is Status.STALE or stamp_s - self.since_s >= hold_s
        ):
            self.status, self.since_s = Status(level), stamp_s
        return int(self.status)

    def run(self, imposed, risks, stamps_s, thresholds: Thresholds, hold_s: float) -> np.ndarray:
        """Statuses (Status values, int8) of a sequence of assessments, in order.

        ``imposed``: the status the inputs impose per assessment, −1 where the risk decides;
        ``risks``: the risk there; ``stamps_s``: the monitor time of each (s). The work is
        in numpy between changes of status: from each change the next is searched for in
        windows that double in length.
        """
        imposed = np.asarray(imposed, dtype=np.int8)
        risks, stamps = np.asarray(risks, dtype=float), np.asarray(stamps_s, dtype=float)
        count = len(stamps)
        driven = imposed < 0
        # per status visited: the status each assessment calls for, and where that is another
        exits = {}

        def leaving(current: Status) -> tuple[np.ndarray, np.ndarray]:
            if current not in exits:
                level = np.where(driven, thresholds.level(current, risks), imposed)
                exits[current] = level, level != int(current)
            return exits[current]

        statuses = np.empty(count, dtype=np.int8)
        status, since, k = self.status, self.since_s, 0
        while k < count:
            level, other = leaving(status)
            j, window = k, 64
            while j < count:
                part = slice(j, min(count, j + window))
                leaves = other[part]
                if leaves.any():
                    if status is not Status.STALE:  # a risk-driven change waits for the hold time
                        leaves = leaves & (~driven[part] | (stamps[part] - since >= hold_s))
                    if leaves.any():
                        j += int(leaves.argmax())
                        break
                j, window = part.stop, 2 * window
            statuses[k:j] = int(status)
            if j < count:
                status, since = Status(int(level[j])), float(stamps[j])
                statuses[j] = int(status)
            k = j + 1
        self.status, self.since_s = status, since
        return statuses
