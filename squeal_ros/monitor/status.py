"""Assessment status with hysteresis, so that it does not chatter around alpha_c."""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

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

    def level(self, current: Status, risk: float) -> Status:
        """The level a risk calls for, given the current status (STALE starts afresh)."""
        if risk >= (self.error_off if current is Status.ERROR else self.error_on):
            return Status.ERROR
        if risk >= (self.warn_off if current in (Status.WARN, Status.ERROR) else self.warn_on):
            return Status.WARN
        return Status.OK


class StatusLatch:
    """The current status and when it was entered (s, monitor time).

    Risk-driven changes (:meth:`follow`) wait until the status has been held ``hold_s``,
    except the first one after STALE; statuses the inputs impose (:meth:`force`: STALE,
    OK when stationary, ERROR outside the model) apply at once.
    """

    __slots__ = ("status", "since_s")

    def __init__(self):
        self.status = Status.STALE
        self.since_s = -math.inf

    def force(self, status: Status, now_s: float) -> Status:
        if status is not self.status:
            self.status, self.since_s = status, now_s
        return self.status

    def follow(self, risk: float, now_s: float, thresholds: Thresholds, hold_s: float) -> Status:
        target = thresholds.level(self.status, risk)
        if target is not self.status and (self.status is Status.STALE or now_s - self.since_s >= hold_s):
            self.status, self.since_s = target, now_s
        return self.status
