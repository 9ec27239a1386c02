"""Shared fixtures: the paper's reference wheel and contact; DDS kept on this host for ROS tests.

Before anything imports rclpy: discovery on this host only (ROS_AUTOMATIC_DISCOVERY_RANGE
LOCALHOST unless the caller chose LOCALHOST or OFF) and a random ROS_DOMAIN_ID per test run
unless the caller set one, so that parallel runs never see each other's nodes. Subprocesses
(the node under test, colcon) inherit both.
"""

import os
import random

import pytest

if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") not in ("LOCALHOST", "OFF"):
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault(
    "ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100))
)  # 0-101 are safe on Linux

from squeal_ros.model.contact import ContactGeometry, ContactLaw  # noqa: E402
from squeal_ros.wheel_file import load_wheel  # noqa: E402


def pytest_report_header(config):
    try:
        from rclpy.utilities import get_rmw_implementation_identifier
    except ImportError:
        return "ROS: rclpy not importable (node tests skip)"
    import rclpy

    return (
        f"ROS: rclpy {os.path.dirname(rclpy.__file__)}, "
        f"RMW {get_rmw_implementation_identifier()}, "
        f"ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE {os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
    )


@pytest.fixture(scope="session")
def wheel():
    return load_wheel("metro_0p85.yaml")


@pytest.fixture(scope="session")
def contact():
    return ContactLaw.from_geometry(ContactGeometry())
