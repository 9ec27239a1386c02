"""The squeal_monitor node with real rclpy (skipped where rclpy is not importable).

Each test has its own Context and SingleThreadedExecutor; discovery stays on this host
(loopback, no multicast), and every test uses its own namespace and wheel_id.
"""
import functools
import itertools
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

# Before rclpy initialises: discovery on this host only (setup.bash sets SUBNET, so that is overridden).
if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") not in ("LOCALHOST", "OFF"):
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault(
    "CYCLONEDDS_URI",
    "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<Peers><Peer address=\"localhost\"/></Peers></Discovery></Domain></CycloneDDS>",
)

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, String  # noqa: E402

from squeal_ros.model.reference import REFERENCE  # noqa: E402
from squeal_ros.node import INPUT_TYPES, SquealMonitorNode, _message_class  # noqa: E402
from squeal_ros.parameters import PARAMETERS, ParameterError  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
_namespaces = itertools.count()


class Harness:
    """One Context, one executor, a probe node for test traffic, and the monitors under test."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.namespace = f"/squeal_test_{os.getpid()}_{next(_namespaces)}"
        self.wheel_id = self.namespace.strip("/")
        self.probe = Node("probe", namespace=self.namespace, context=self.context)
        self.executor.add_node(self.probe)
        self.diagnostics = self.listen("/diagnostics", DiagnosticArray)

    def monitor(self, **overrides):
        """A monitor node; the probe publishes alpha in mrad (scale 1e-3)."""
        overrides = {
            "wheel_id": self.wheel_id, "risk.samples": 32, "diagnostics.period_s": 0.1, "inputs.alpha.scale": 1e-3,
            **overrides,
        }
        node = SquealMonitorNode(
            context=self.context,
            namespace=self.namespace,
            parameter_overrides=[Parameter(name, value=value) for name, value in overrides.items()],
        )
        self.executor.add_node(node)
        return node

    def listen(self, topic, message_type):
        received = []
        self.probe.create_subscription(message_type, topic, received.append, 100)
        return received

    def statuses(self):
        return [s for array in self.diagnostics for s in array.status if s.hardware_id == self.wheel_id]

    def spin_until(self, done, timeout_s=10.0, each=None):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if each:
                each()
            self.executor.spin_once(timeout_sec=0.02)
            if done():
                return True
        return False

    def close(self):
        self.executor.shutdown()
        for node in list(self.executor.get_nodes()):
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros():
    harness = Harness()
    yield harness
    harness.close()


def message(type_name, field, value, stamp):
    """A message of ``type_name`` with ``value`` at the dotted ``field`` (and the header stamp)."""
    msg = _message_class(type_name)()
    *path, last = field.split(".")
    setattr(functools.reduce(getattr, path, msg), last, value)
    if INPUT_TYPES[type_name]:
        msg.header.stamp = stamp
    return msg


class Inputs:
    """Publishers of the three required inputs in their configured types."""

    def __init__(self, ros, alpha_type="std_msgs/msg/Float64", alpha_field="data"):
        self.ros = ros
        self.types = {
            "angle_of_attack": (alpha_type, alpha_field),
            "odom": ("nav_msgs/msg/Odometry", "twist.twist.linear.x"),
            "wheel_load": ("geometry_msgs/msg/WrenchStamped", "wrench.force.z"),
        }
        self.publishers = {
            topic: ros.probe.create_publisher(_message_class(type_name), topic, 10)
            for topic, (type_name, _) in self.types.items()
        }

    def send(self, alpha_mrad, speed=REFERENCE.speed_m_s, load=REFERENCE.load_n):
        stamp = self.ros.probe.get_clock().now().to_msg()
        for topic, value in (("odom", speed), ("wheel_load", load), ("angle_of_attack", alpha_mrad)):
            type_name, field = self.types[topic]
            self.publishers[topic].publish(message(type_name, field, float(value), stamp))


ALPHA_FIELDS = {
    "std_msgs/msg/Float64": "data",
    "std_msgs/msg/Float32": "data",
    "geometry_msgs/msg/Vector3Stamped": "vector.z",
    "geometry_msgs/msg/TwistStamped": "twist.angular.z",
    "geometry_msgs/msg/WrenchStamped": "wrench.torque.y",
    "nav_msgs/msg/Odometry": "twist.twist.angular.z",
}


@pytest.mark.parametrize("type_name", sorted(INPUT_TYPES))
def test_outputs_for_each_input_type(ros, type_name):
    node = ros.monitor(**{"inputs.alpha.type": type_name, "inputs.alpha.field": ALPHA_FIELDS[type_name]})
    outputs = {
        name: ros.listen(f"squeal/{name}", kind)
        for name, kind in (
            ("risk", Float64), ("predicted_mode", String), ("predicted_frequency", Float64),
            ("max_growth_rate", Float64), ("critical_angle", Float64), ("growth_rates", Float64MultiArray),
        )
    }
    inputs = Inputs(ros, type_name, ALPHA_FIELDS[type_name])
    assert ros.spin_until(lambda: all(outputs.values()), each=lambda: inputs.send(25.0))  # 25 mrad > alpha_c
    names = node._monitor.wheel.names
    assert outputs["risk"][-1].data == 1.0
    assert outputs["predicted_mode"][-1].data in names
    assert outputs["predicted_frequency"][-1].data == pytest.approx(1154.0, rel=0.01)
    assert outputs["max_growth_rate"][-1].data > 0
    assert outputs["critical_angle"][-1].data == pytest.approx(0.0132, abs=2e-4)
    rates = outputs["growth_rates"][-1]
    assert [(d.label, d.size, d.stride) for d in rates.layout.dim] == [(",".join(names), 8, 8)]
    assert len(rates.data) == 8 and max(rates.data) == outputs["max_growth_rate"][-1].data


def test_diagnostics_levels_and_no_risk_while_stale(ros):
    ros.monitor(**{"monitor.stale_timeout_s": 0.3, "status.min_hold_s": 0.0})
    risks = ros.listen("squeal/risk", Float64)
    modes = ros.listen("squeal/predicted_mode", String)
    inputs = Inputs(ros)
    level = lambda: ros.statuses()[-1].level if ros.statuses() else None  # noqa: E731
    assert ros.spin_until(lambda: level() == DiagnosticStatus.STALE)
    assert "no valid alpha sample" in ros.statuses()[-1].message and not risks
    assert ros.spin_until(lambda: level() == DiagnosticStatus.OK, each=lambda: inputs.send(5.0))
    status = ros.statuses()[-1]
    values = {kv.key: kv.value for kv in status.values}
    assert float(values["risk"]) == 0.0 and float(values["alpha_c_rad"]) == pytest.approx(0.0132, abs=2e-4)
    assert {"margin_rad", "max_growth_rate_db_s", "growth_rate_db_s.0L3", "rejected.alpha", "speed_m_s"} <= values.keys()
    assert modes[-1].data == ""  # stable
    assert ros.spin_until(lambda: level() == DiagnosticStatus.ERROR, each=lambda: inputs.send(25.0))
    assert ros.spin_until(lambda: level() == DiagnosticStatus.STALE)  # inputs stop: stale by the node clock
    ros.spin_until(lambda: False, timeout_s=0.5)  # drain what is still queued
    published = len(risks)
    alpha_only = lambda: inputs.publishers["angle_of_attack"].publish(Float64(data=25.0))  # noqa: E731
    ros.spin_until(lambda: False, timeout_s=1.0, each=alpha_only)
    assert len(risks) == published  # speed and load stale: no risk
    assert all(math.isfinite(r.data) and 0.0 <= r.data <= 1.0 for r in risks)


def test_unstamped_inputs_take_the_node_clock_with_sim_time(ros):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    ros.monitor(use_sim_time=True)
    clock = ros.probe.create_publisher(Clock, "/clock", 10)
    inputs = Inputs(ros)
    sim = {"ns": 100 * 10**9}

    def tick():  # sim time from 100 s on; stamped inputs carry the same time
        sim["ns"] += 10**7
        now = Time(sec=sim["ns"] // 10**9, nanosec=sim["ns"] % 10**9)
        clock.publish(Clock(clock=now))
        for topic, value in (("odom", REFERENCE.speed_m_s), ("wheel_load", REFERENCE.load_n), ("angle_of_attack", 5.0)):
            type_name, field = inputs.types[topic]
            inputs.publishers[topic].publish(message(type_name, field, float(value), now))

    def assessed():
        values = [{kv.key: kv.value for kv in s.values} for s in ros.statuses()]
        return values and values[-1]["risk"] != ""

    assert ros.spin_until(assessed, each=tick)
    stamp = float({kv.key: kv.value for kv in ros.statuses()[-1].values}["stamp_s"])
    assert 100.0 < stamp <= sim["ns"] * 1e-9


def test_parameters_are_declared_with_descriptors(ros):
    node = ros.monitor()
    for spec in PARAMETERS:
        descriptor = node.describe_parameter(spec.name)
        assert descriptor.description == spec.description and descriptor.read_only == spec.read_only
    mu = node.describe_parameter("friction.mu_s").floating_point_range[0]
    assert (mu.from_value, mu.to_value) == (0.05, 1.0)
    assert node.describe_parameter("risk.samples").integer_range[0].to_value == 65536
    assert not node.describe_parameter("contact.rail_longitudinal_radius_m").floating_point_range  # unbounded
    assert node.get_parameter("contact.rail_longitudinal_radius_m").value == math.inf


def test_parameter_updates_at_run_time(ros):
    node = ros.monitor()
    for name, value, reason in (
        ("status.warn_off", 0.9, "status.warn_off must not exceed status.warn_on"),
        ("friction.mu_s", 2.0, "out of range"),
        ("risk.mu_s_range", [0.5, 0.3], "low must not exceed high"),
        ("risk.samples", 8, "read-only"),
    ):
        before = node.get_parameter(name).value
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and reason in result.reason
        assert node.get_parameter(name).value == before
        assert node._monitor.values[name] == (list(before) if name.endswith("range") else before)
    assert node.set_parameters([Parameter("risk.mu_s_range", value=[0.4, 0.4])])[0].successful
    assert node._monitor.values["risk.mu_s_range"] == [0.4, 0.4]
    assert node.set_parameters([Parameter("diagnostics.period_s", value=0.05)])[0].successful
    assert node._diagnostics_timer.timer_period_ns == 50_000_000
    # the same through the parameter service, as `ros2 param set` does
    client = AsyncParameterClient(ros.probe, node.get_fully_qualified_name())
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters([Parameter("status.error_off", value=0.8)])
    assert ros.spin_until(future.done)
    result = future.result().results[0]
    assert not result.successful and "status.error_off must not exceed status.error_on" in result.reason


@pytest.mark.parametrize(
    "overrides, error, match",
    [
        ({"inputs.alpha.field": "value"}, ParameterError, "std_msgs/msg/Float64 has no field 'value'"),
        ({"inputs.speed.field": "twist.twist.linear"}, ParameterError, "is geometry_msgs/Vector3, not a number"),
        ({"inputs.load.type": "std_msgs/msg/Int32"}, ParameterError, "not supported"),
        ({"inputs.alpha.topic": "bad topic"}, ParameterError, "inputs.alpha.topic"),
        ({"monitor.max_rate_hz": 10}, ParameterError, "expecting type 'DOUBLE'"),
        ({"status.warn_on": 0.9}, ParameterError, "status.warn_on must not exceed status.error_on"),
        ({"wheel_file": "no_such_wheel.yaml"}, FileNotFoundError, "no_such_wheel.yaml"),
    ],
)
def test_startup_errors(ros, overrides, error, match):
    with pytest.raises(error, match=match):
        ros.monitor(**overrides)


def run_node(*ros_args, **popen):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "squeal_ros.node", "--ros-args", *ros_args]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def test_main_exits_with_a_one_line_error():
    process = run_node("-p", "wheel_file:=no_such_wheel.yaml")
    out, err = process.communicate(timeout=60)
    assert process.returncode == 1
    lines = [line for line in (out + err).splitlines() if line.strip()]
    assert len(lines) == 1 and "cannot start: no_such_wheel.yaml" in lines[0]


def test_main_shuts_down_cleanly_on_ctrl_c():
    process = run_node("-r", f"__ns:=/squeal_test_{os.getpid()}_main")
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(process.stderr), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while not any("8 modes" in line for line in lines) and time.monotonic() < deadline:
            time.sleep(0.1)  # until it has started and spins
        process.send_signal(signal.SIGINT)
        process.wait(timeout=30)
    finally:
        process.kill()
    reader.join(timeout=10)
    assert process.returncode == 0, "".join(lines)
    assert any("wheel wheel: 8 modes" in line for line in lines)
    assert not any("Traceback" in line for line in lines)


def load_launch_file(name, monkeypatch, tmp_path):
    launch_ros = pytest.importorskip("launch_ros")
    import importlib.util

    import ament_index_python.packages

    monkeypatch.setattr(ament_index_python.packages, "get_package_share_directory", lambda package: str(tmp_path))
    spec = importlib.util.spec_from_file_location(name.replace(".", "_"), REPO / "launch" / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    arguments = [e.name for e in description.entities if type(e).__name__ == "DeclareLaunchArgument"]
    nodes = [e for e in description.entities if isinstance(e, launch_ros.actions.Node)]
    return arguments, nodes


def test_launch_files(monkeypatch, tmp_path):
    arguments, nodes = load_launch_file("squeal_monitor.launch.py", monkeypatch, tmp_path)
    assert arguments == ["params_file", "namespace"] and len(nodes) == 1
    arguments, nodes = load_launch_file("bogie.launch.py", monkeypatch, tmp_path)
    assert arguments == ["params_file", "bogie"] and len(nodes) == 4
    assert {(n.node_package, n.node_executable) for n in nodes} == {("squeal_ros", "squeal_monitor")}
