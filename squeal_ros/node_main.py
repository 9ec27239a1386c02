"""The ``squeal_monitor`` executable: quiet on SIGINT / SIGTERM from its first instant.

Importing rclpy, numpy and the model takes about half a second. A signal in that time is
noted (raising inside an import would turn into an ImportError with a traceback) and ends
the process with 0 once the imports are done; from then on a signal raises SystemExit(0)
wherever the main thread is, and :func:`squeal_ros.node.main` runs the node.
"""

import signal
import sys

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _exit_quietly(_signum, _frame):
    raise SystemExit(0)


def handle_signals_quietly() -> None:
    """SIGINT and SIGTERM exit 0 without a traceback (rclpy's handlers, installed by rclpy.init,
    chain to these)."""
    for signum in _SIGNALS:
        signal.signal(signum, _exit_quietly)


def main() -> int:
    noted = []
    for signum in _SIGNALS:
        signal.signal(signum, lambda received, _frame: noted.append(received))
    from .node import main as run_node

    handle_signals_quietly()
    return 0 if noted else run_node()


if __name__ == "__main__":
    sys.exit(main())
