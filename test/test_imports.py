"""What importing the package loads: squeal_ros, squeal_ros.monitor and squeal_ros.cli work
without ROS (they never import rclpy), and no command's import loads scipy (it is imported where
it is used: scipy.signal and what it loads would triple the CLI's import time)."""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def modules_loaded_by(modules, roots):
    """The modules under ``roots`` (top-level names) loaded by importing ``modules`` in a fresh
    interpreter."""
    code = (
        "import importlib, json, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {roots!r})))\n"
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }
    result = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_importing_the_ros_free_modules_never_imports_rclpy():
    ros = ("rclpy", "rosidl_runtime_py", "std_msgs")
    assert modules_loaded_by(["squeal_ros", "squeal_ros.monitor", "squeal_ros.cli"], ros) == []


def test_no_command_imports_scipy_until_it_is_used():
    modules = ["squeal_ros.cli", "squeal_ros.offline.replay", "squeal_ros.offline.fleet"]
    node = ["squeal_ros.node"] if importlib.util.find_spec("rclpy") else []  # the ros extra
    assert modules_loaded_by(modules + node, ("scipy",)) == []
