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


@dataclass(frozen=True)
class Thresholds:
    """Risk thresholds: a level is entered at or above ``*_on`` and left below ``*_off``."""

    warn_on: float
    warn_off: float
    error_on: float
    error_off: float

    def level(self, current: Status, risk):
        """The level a risk (a float, or an array of them) calls for, given the current status (STALE starts afresh)."""
        error_at = self.error_off if current is Status.ERROR else self.error_on
        warn_at = self.warn_off if current in (Status.WARN, Status.ERROR) else self.warn_on
        if np.ndim(risk) == 0:
            return Status.ERROR if risk >= error_at else Status.WARN if risk >= warn_at else Status.OK
        return np.where(risk >= error_at, Status.ERROR, np.where(risk >= warn_at, Status.WARN, Status.OK))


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

    def run(self, forced, risks, stamps_s, thresholds: Thresholds | None, hold_s: float) -> list[int]:
        """Statuses (Status values) of a sequence of assessments, in order.

        ``forced``: the imposed status or None per assessment; ``risks``: the risk where
        none is imposed; ``stamps_s``: the monitor time of each (s).
        """
        status, since = self.status, self.since_s
        risks = np.asarray(risks, dtype=float)
        # the level from each status, for the whole sequence at once (one at a time when short)
        targets = [thresholds.level(current, risks).tolist() for current in Status] if thresholds and len(risks) > 8 else None
        statuses = []
        for k, (imposed, now) in enumerate(zip(forced, stamps_s)):
            if imposed is not None:
                if imposed != status:
                    status, since = imposed, now
            else:
                target = targets[status][k] if targets else thresholds.level(status, float(risks[k]))
                if target != status and (status == Status.STALE or now - since >= hold_s):
                    status, since = target, now
            statuses.append(status)
        self.status, self.since_s = Status(status), since
        return statuses
