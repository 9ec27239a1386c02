"""squeal_ros, squeal_ros.monitor and squeal_ros.cli work without ROS: importing them never
imports rclpy."""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MODULES = ["squeal_ros", "squeal_ros.monitor", "squeal_ros.cli"]


def test_importing_the_ros_free_modules_never_imports_rclpy():
    present = [m for m in MODULES if m == "squeal_ros" or importlib.util.find_spec(m) is not None]
    assert "squeal_ros.monitor" in present
    code = (
        "import importlib, json, sys\n"
        f"for name in {present!r}: importlib.import_module(name)\n"
        "print(json.dumps(sorted(m for m in sys.modules"
        " if m.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'std_msgs'))))\n"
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
    assert json.loads(result.stdout.strip().splitlines()[-1]) == []
