"""The ``squeal_monitor`` executable: quiet on SIGINT / SIGTERM from its first instant.

Importing rclpy, numpy and the model takes about half a second. A signal in that time is
noted (raising inside an import would turn into an ImportError with a traceback) and ends
the process with 0 once the imports are done; from then on :func:`squeal_ros.node.main` runs
the node and handles the signals itself.
"""

import signal
import sys

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _exit_quietly(_signum, _frame):
    raise SystemExit(0)


def exit_quietly_on_signals() -> None:
    """SIGINT and SIGTERM raise SystemExit(0) wherever the main thread is (no traceback)."""
    for signum in _SIGNALS:
        signal.signal(signum, _exit_quietly)


def note_signals() -> list[int]:
    """SIGINT and SIGTERM are appended to the returned list, nothing else happens."""
    noted: list[int] = []
    for signum in _SIGNALS:
        signal.signal(signum, lambda received, _frame: noted.append(received))
    return noted


def ignore_signals() -> None:
    """SIGINT and SIGTERM are ignored (a second Ctrl-C does not interrupt a clean-up)."""
    for signum in _SIGNALS:
        signal.signal(signum, signal.SIG_IGN)


def main() -> int:
    noted = note_signals()
    from .node import main as run_node

    exit_quietly_on_signals()  # before looking at noted: a signal in between is not lost
    return 0 if noted else run_node()


if __name__ == "__main__":
    sys.exit(main())
