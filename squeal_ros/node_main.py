"""The ``squeal_monitor`` executable: quiet on SIGINT / SIGTERM from its first instant.

Importing rclpy, numpy and the model takes about half a second; the signal handlers are
installed before that, then :func:`squeal_ros.node.main` runs (which imports no ROS here).
"""
import signal
import sys


def _exit_quietly(_signum, _frame):
    """Leave by SystemExit(0) from wherever the main thread is (no traceback)."""
    raise SystemExit(0)


def handle_signals_quietly() -> None:
    """SIGINT and SIGTERM exit 0 without a traceback (rclpy's handlers, installed by rclpy.init, chain to these)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _exit_quietly)


def main() -> int:
    handle_signals_quietly()
    from .node import main as run_node

    return run_node()


if __name__ == "__main__":
    sys.exit(main())
