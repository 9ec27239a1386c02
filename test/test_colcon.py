"""`colcon build` of the package in a temporary workspace, and the installed layout ROS expects."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
IGNORED = shutil.ignore_patterns(
    ".git", "__pycache__", "*.egg-info", "build", "install", "log", ".hypothesis", "*.mcap", "bags"
)


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    colcon = shutil.which("colcon")
    if colcon is None:
        pytest.skip("colcon is not installed (pip install colcon-common-extensions)")
    workspace = tmp_path_factory.mktemp("ws")
    shutil.copytree(REPO, workspace / "src" / "squeal_ros", ignore=IGNORED)
    done = subprocess.run(
        [colcon, "build", "--event-handlers", "console_direct-"],
        cwd=workspace,
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"),
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return workspace / "install" / "squeal_ros"


def test_executables_where_ros2_run_looks(install):
    for name in ("squeal_monitor", "squeal-ros"):
        assert os.access(install / "lib" / "squeal_ros" / name, os.X_OK)


def test_share_holds_package_config_and_launch(install):
    share = install / "share" / "squeal_ros"
    assert (share / "package.xml").is_file()
    assert (share / "config" / "squeal_monitor.yaml").read_text() == (
        REPO / "config" / "squeal_monitor.yaml"
    ).read_text()
    assert (share / "config" / "wheels" / "metro_0p85.yaml").is_file()
    assert {p.name for p in (share / "launch").iterdir()} == {
        p.name for p in (REPO / "launch").glob("*.launch.py")
    }
    assert (
        install / "share" / "ament_index" / "resource_index" / "packages" / "squeal_ros"
    ).is_file()


def installed_env(install):
    site = next((install / "lib").glob("python3*/site-packages"))
    return dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])
    )


def test_installed_cli_runs_the_reference(install):
    done = subprocess.run(
        [str(install / "lib" / "squeal_ros" / "squeal-ros"), "stability", "--json"],
        capture_output=True,
        text=True,
        env=installed_env(install),
        cwd="/",
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert '"predicted_mode": "0L3"' in done.stdout


def test_installed_node_executable_starts_with_rclpy(install):
    """ros2 run's executable: with rclpy (sourced ROS or the ros extra) it parses its --ros-args
    and reports a bad wheel file in one line."""
    pytest.importorskip("rclpy")
    done = subprocess.run(
        [
            str(install / "lib" / "squeal_ros" / "squeal_monitor"),
            "--ros-args",
            "-p",
            "wheel_file:=no_such_wheel.yaml",
        ],
        capture_output=True,
        text=True,
        env=installed_env(install),
        cwd="/",
        timeout=120,
    )
    lines = [line for line in (done.stdout + done.stderr).splitlines() if line.strip()]
    assert (
        done.returncode == 2 and len(lines) == 1 and "cannot start: no_such_wheel.yaml" in lines[0]
    ), lines
