"""Exit codes of ``squeal-ros`` and the errors that map to them, below every command.

0 success; 1 an output could not be written (:class:`OutputError`, e.g. a full disk); 2 bad
usage or configuration (:class:`UsageError`); 3 a recording was incomplete (damaged); 128 + N
stopped by signal N: 130 Ctrl-C (SIGINT), 143 SIGTERM (:class:`Terminated`).
"""

from __future__ import annotations

import signal

__all__ = [
    "EXIT_INCOMPLETE",
    "EXIT_INTERRUPTED",
    "EXIT_OUTPUT",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "OutputError",
    "Terminated",
    "UsageError",
    "exit_code_of_stop",
    "terminate_on_sigterm",
]

EXIT_OUTPUT = 1
EXIT_USAGE = 2
EXIT_INCOMPLETE = 3
EXIT_INTERRUPTED = 128 + signal.SIGINT
EXIT_TERMINATED = 128 + signal.SIGTERM


class UsageError(Exception):
    """Bad usage or configuration: reported as one line, exit code 2."""


class OutputError(OSError):
    """An output file could not be written: names the file and what was being written
    (exit code 1)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt so that the same clean-up runs
    (exit code 143)."""


def _raise_terminated(_signum, _frame):
    raise Terminated("terminated (SIGTERM)")


def terminate_on_sigterm() -> None:
    """Make SIGTERM raise :class:`Terminated` in the main thread
    (the default kills without clean-up)."""
    signal.signal(signal.SIGTERM, _raise_terminated)


def exit_code_of_stop(stop: KeyboardInterrupt) -> int:
    """130 for Ctrl-C, 143 for SIGTERM."""
    return EXIT_TERMINATED if isinstance(stop, Terminated) else EXIT_INTERRUPTED
