"""A minimal progress bar on stderr, shown only when stderr is a terminal."""

from __future__ import annotations

import sys

__all__ = ["ProgressBar"]


class ProgressBar:
    """``bar(fraction)`` redraws ``label [#####.....]  42%``; ``bar.close()`` ends the line.

    Silent when ``enabled`` is False or stderr is not a terminal (pipes, CI, files).
    """

    def __init__(self, label: str, enabled: bool = True, width: int = 30, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled and self.stream.isatty()
        self.label, self.width, self._shown = label, width, -1

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        percent = int(100 * min(max(fraction, 0.0), 1.0))
        if percent != self._shown:
            filled = self.width * percent // 100
            self.stream.write(
                f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {percent:3d}%"
            )
            self.stream.flush()
            self._shown = percent

    def close(self) -> None:
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()
