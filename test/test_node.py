"""The squeal_monitor node with real rclpy
(skipped where rclpy is not importable: pip install -e '.[ros]').

Each test has its own Context and SingleThreadedExecutor; conftest keeps discovery on this
host and picks a random ROS_DOMAIN_ID per run; every test uses its own namespace and wheel_id.
"""

import ast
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

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, String  # noqa: E402

from squeal_ros.model.reference import REFERENCE  # noqa: E402
from squeal_ros.monitor import Monitor  # noqa: E402
from squeal_ros.node import INPUT_TYPES, SquealMonitorNode, _message_class, field_reader  # noqa: E402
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
            "wheel_id": self.wheel_id,
            "risk.samples": 32,
            "diagnostics.period_s": 0.1,
            "inputs.alpha.scale": 1e-3,
            **overrides,
        }
        node = SquealMonitorNode(
            context=self.context,
            namespace=self.namespace,
            parameter_overrides=[
                Parameter(name, value=value) for name, value in overrides.items()
            ],
        )
        self.executor.add_node(node)
        return node

    def listen(self, topic, message_type):
        received = []
        self.probe.create_subscription(message_type, topic, received.append, 100)
        return received

    def statuses(self, part="squeal"):
        """This test's wheel's statuses of one part ("squeal" or "intake"), oldest first."""
        return [
            s
            for array in self.diagnostics
            for s in array.status
            if s.hardware_id == self.wheel_id and s.name.endswith(f": {part}")
        ]

    def values(self, part="squeal"):
        """The KeyValues of the latest status of that part as a dict ({} before the first)."""
        statuses = self.statuses(part)
        return {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}

    def spin_until(self, done, timeout_s=10.0, each=None, period_s=0.02):
        """Spin until done() (True) or the timeout (False), calling each() every period_s
        (spin_once runs one callback: it spins far more often than each() sends)."""
        deadline = time.monotonic() + timeout_s
        next_call = 0.0
        while time.monotonic() < deadline:
            if each and time.monotonic() >= next_call:
                each()
                next_call = time.monotonic() + period_s
            self.executor.spin_once(timeout_sec=0.005)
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
        for topic, value in (
            ("odom", speed),
            ("wheel_load", load),
            ("angle_of_attack", alpha_mrad),
        ):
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


@given(
    type_name=st.sampled_from(sorted(INPUT_TYPES)),
    data=st.data(),
    value=st.floats(-1e6, 1e6),
    frame_ids=st.tuples(st.text(max_size=9), st.text(max_size=9)),
    sec=st.integers(0, 2**31 - 1),
    nanosec=st.integers(0, 10**9 - 1),
)
@settings(max_examples=40, deadline=None)
def test_fields_are_read_from_the_serialised_message_as_from_the_message(
    type_name, data, value, frame_ids, sec, nanosec
):
    """The raw-subscription reader (the bag package's field decoder) against rclpy's own
    serialisation: any numeric field, strings of any length before it."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    from squeal_ros.bag.messages import numeric_field_paths

    field = data.draw(st.sampled_from(numeric_field_paths(type_name)))
    msg = message(type_name, field, value, Time(sec=sec, nanosec=nanosec))
    if INPUT_TYPES[type_name]:
        msg.header.frame_id = frame_ids[0]
    if hasattr(msg, "child_frame_id"):
        msg.child_frame_id = frame_ids[1]
    _, read = field_reader(type_name, field)
    expected = functools.reduce(getattr, field.split("."), msg)
    assert read(serialize_message(msg)) == (
        sec * 1_000_000_000 + nanosec if INPUT_TYPES[type_name] else None,
        float(np.float32(expected)) if type_name.endswith("Float32") else expected,
    )  # what the wire holds


@pytest.mark.parametrize("type_name", sorted(INPUT_TYPES))
def test_outputs_for_each_input_type(ros, type_name):
    node = ros.monitor(
        **{"inputs.alpha.type": type_name, "inputs.alpha.field": ALPHA_FIELDS[type_name]}
    )
    outputs = {
        name: ros.listen(f"squeal/{name}", kind)
        for name, kind in (
            ("risk", Float64),
            ("predicted_mode", String),
            ("predicted_frequency", Float64),
            ("max_growth_rate", Float64),
            ("critical_angle", Float64),
            ("growth_rates", Float64MultiArray),
        )
    }
    inputs = Inputs(ros, type_name, ALPHA_FIELDS[type_name])
    assert ros.spin_until(
        lambda: all(outputs.values()), each=lambda: inputs.send(25.0)
    )  # 25 mrad > alpha_c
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
    assert float(values["risk"]) == 0.0 and float(values["alpha_c_rad"]) == pytest.approx(
        0.0132, abs=2e-4
    )
    assert {
        "margin_rad",
        "max_growth_rate_db_s",
        "growth_rate_db_s.0L3",
        "rejected.alpha",
        "speed_m_s",
    } <= values.keys()
    assert modes[-1].data == ""  # stable
    assert ros.spin_until(
        lambda: level() == DiagnosticStatus.ERROR, each=lambda: inputs.send(25.0)
    )
    assert ros.spin_until(
        lambda: level() == DiagnosticStatus.STALE
    )  # inputs stop: stale by the node clock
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
        for topic, value in (
            ("odom", REFERENCE.speed_m_s),
            ("wheel_load", REFERENCE.load_n),
            ("angle_of_attack", 5.0),
        ):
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
        assert (
            descriptor.description == spec.description and descriptor.read_only == spec.read_only
        )
    mu = node.describe_parameter("friction.mu_s").floating_point_range[0]
    assert (mu.from_value, mu.to_value) == (0.05, 1.0)
    assert node.describe_parameter("risk.samples").integer_range[0].to_value == 65536
    assert not node.describe_parameter(
        "contact.rail_longitudinal_radius_m"
    ).floating_point_range  # unbounded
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
    assert (
        not result.successful
        and "status.error_off must not exceed status.error_on" in result.reason
    )


def test_unknown_names_from_arguments_and_overrides_warn_once(ros, capfd):
    """The names come from rclpy's private Node._parameter_overrides (no public getter): this
    pins that the installed rclpy keeps both the -p arguments and parameter_overrides there."""
    node = SquealMonitorNode(
        context=ros.context,
        namespace=ros.namespace,
        cli_args=["--ros-args", "-p", "monitor.stale_timeout:=1.0"],
        parameter_overrides=[
            Parameter("wheel_id", value=ros.wheel_id),
            Parameter("risk.samples", value=32),
            Parameter("inputs.alpha.topc", value="aoa"),
            Parameter("zzz", value=1),
        ],
    )
    ros.executor.add_node(node)
    warnings = [line for line in capfd.readouterr().err.splitlines() if "unknown param" in line]
    assert len(warnings) == 1 and warnings[0].endswith(
        "unknown parameters, ignored: inputs.alpha.topc (did you mean inputs.alpha.topic?), "
        "monitor.stale_timeout (did you mean monitor.stale_timeout_s?), "
        "zzz (no declared parameter is close)"
    )
    assert node.get_parameter("risk.samples").value == 32 and not node.has_parameter("zzz")


@pytest.mark.parametrize(
    "overrides, error, match",
    [
        (
            {"inputs.alpha.field": "value"},
            ParameterError,
            "inputs.alpha: 'value' is not a numeric field of std_msgs/msg/Float64; "
            "valid fields: data$",
        ),
        (
            {"inputs.speed.field": "twist.twist.linear"},
            ParameterError,
            "'twist.twist.linear' is not a numeric field of nav_msgs/msg/Odometry; valid fields: "
            "pose.pose.position.x, ",
        ),
        ({"inputs.load.type": "std_msgs/msg/Int32"}, ParameterError, "not supported"),
        ({"inputs.alpha.topic": "bad topic"}, ParameterError, "inputs.alpha.topic"),
        ({"monitor.max_rate_hz": 10}, ParameterError, "expecting type 'DOUBLE'"),
        (
            {"status.warn_on": 0.9},
            ParameterError,
            "status.warn_on must not exceed status.error_on",
        ),
        ({"wheel_file": "no_such_wheel.yaml"}, FileNotFoundError, "no_such_wheel.yaml"),
    ],
)
def test_startup_errors(ros, overrides, error, match):
    with pytest.raises(error, match=match):
        ros.monitor(**overrides)


def test_a_batch_is_assessed_as_offline_and_its_latest_assessment_published(ros):
    """Live = offline bit for bit, however the intake is split into batches;
    the rest counted as coalesced."""
    node = ros.monitor()
    published = []
    node._publish = published.append
    rng = np.random.default_rng(1)
    count = 60
    stamps = 1000.0 + np.cumsum(rng.uniform(1e-4, 2e-3, count))
    index = np.arange(count) % 3
    values = np.where(
        index == 0,
        rng.uniform(0.0, 0.03, count),
        np.where(index == 1, REFERENCE.speed_m_s, REFERENCE.load_n),
    )
    reference = stamps + 1e-3
    offline, _ = Monitor(node._monitor.values).process_arrays(
        stamps, index, values, reference_s=reference
    )
    cuts = [0, 1, 4, 5, 23, 59, 60]
    for start, stop in zip(cuts, cuts[1:]):
        for k in range(start, stop):
            node._intake.add((stamps[k], int(index[k]), values[k], reference[k]))
        node._drain()
    node._drain()  # nothing pending: nothing published
    assert published == [offline.row(stop - 1) for stop in cuts[1:]]
    intake = node._intake
    assert (intake.received, intake.assessed, intake.published) == (count, count, len(cuts) - 1)
    level, message, counts = intake.status_fields()
    assert (
        level == DiagnosticStatus.OK
        and f"{count} assessed, {count - len(cuts) + 1} coalesced" in message
    )
    assert dict(counts)["samples.coalesced"] == count - len(cuts) + 1


def test_every_sample_received_is_accounted_for_in_diagnostics(ros):
    ros.monitor()
    inputs = Inputs(ros)
    for _ in range(50):
        inputs.send(5.0)
    ros.spin_until(lambda: False, timeout_s=0.3)
    done = lambda: ros.values("intake").get("samples.received") == "150"  # noqa: E731
    assert ros.spin_until(done)
    values = ros.values("intake")
    assert values["samples.assessed"] == "150" and values["samples.lost"] == "0"
    published, coalesced = int(values["samples.published"]), int(values["samples.coalesced"])
    assert published >= 1 and published + coalesced == 150
    assert ros.statuses("intake")[-1].level == DiagnosticStatus.OK


def test_overload_is_a_warning_with_counts(ros):
    node = ros.monitor()
    intake = node._intake
    intake.add((1.0, 0, 0.005, 1.0))
    intake.first_at -= 1.0  # as if it had waited a second for the node
    node._drain()
    level, message, counts = intake.status_fields()
    assert level == DiagnosticStatus.WARN and message.startswith(
        "overload: 1 samples in 1 batches waited over 20 ms"
    )
    assert dict(counts)["batches.late"] == 1
    assert (
        intake.status_fields()[0] == DiagnosticStatus.OK
    )  # a warning for the period it happened in


def stamped_sender(ros, inputs, alpha_mrad, speed_stamp=lambda now: now):
    """Send the three inputs now, the Odometry stamped by ``speed_stamp`` of the probe's clock."""

    def send():
        now = ros.probe.get_clock().now()
        for topic, value, stamp in (
            ("odom", REFERENCE.speed_m_s, speed_stamp(now)),
            ("wheel_load", REFERENCE.load_n, now),
            ("angle_of_attack", alpha_mrad, now),
        ):
            type_name, field = inputs.types[topic]
            inputs.publishers[topic].publish(
                message(type_name, field, float(value), stamp.to_msg())
            )

    return send


def test_a_stamp_an_hour_ahead_is_rejected_and_counted_and_the_node_stays_fresh(ros):
    from rclpy.duration import Duration

    ros.monitor(**{"status.min_hold_s": 0.0})
    inputs = Inputs(ros)
    send = stamped_sender(ros, inputs, 5.0)
    assert ros.spin_until(lambda: ros.values().get("status") == "OK", each=send)
    ahead = stamped_sender(ros, inputs, 5.0, speed_stamp=lambda now: now + Duration(seconds=3600))
    # one Odometry an hour ahead among fresh ones
    # (sent until one arrives: best effort may drop a message)
    assert ros.spin_until(
        lambda: ros.values().get("future.speed", "0") != "0", each=lambda: (ahead(), send())
    )
    ros.diagnostics.clear()
    assert ros.spin_until(lambda: len(ros.statuses()) >= 3, each=send)
    assert {s.level for s in ros.statuses()} == {DiagnosticStatus.OK}, [
        s.message for s in ros.statuses()
    ]
    values = ros.values()
    assert (
        values["rejected.speed"] == values["future.speed"]
        and values["future.load"] == values["rejected.load"] == "0"
    )


def test_unset_stamps_are_rejected_and_named_in_the_stale_message(ros):
    from rclpy.time import Time

    risks = ros.listen("squeal/risk", Float64)
    ros.monitor()
    inputs = Inputs(ros)
    send = stamped_sender(ros, inputs, 5.0, speed_stamp=lambda now: Time())
    assert ros.spin_until(lambda: int(ros.values().get("unset.speed", "0")) >= 3, each=send)
    status = ros.statuses()[-1]
    assert status.level == DiagnosticStatus.STALE and "no valid speed sample" in status.message
    assert not risks


def test_an_optional_input_never_published_keeps_the_node_stale_and_is_named(ros):
    ros.monitor(**{"inputs.mu_s.topic": "friction_estimate"})
    inputs = Inputs(ros)
    assert ros.spin_until(lambda: len(ros.statuses()) >= 3, each=lambda: inputs.send(5.0))
    status = ros.statuses()[-1]
    assert status.level == DiagnosticStatus.STALE and "no valid mu_s sample" in status.message
    assert "no valid speed sample" not in status.message


def test_clock_jumping_back_resets_and_never_republishes_the_old_assessment(ros, capfd):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    ros.monitor(use_sim_time=True, **{"status.min_hold_s": 0.0})
    risks = ros.listen("squeal/risk", Float64)
    clock = ros.probe.create_publisher(Clock, "/clock", 10)
    inputs = Inputs(ros)
    sim = {"ns": 200 * 10**9, "alpha": 25.0}

    def tick():  # sim time advancing 10 ms per tick; stamped inputs carry it
        sim["ns"] += 10**7
        now = Time(sec=sim["ns"] // 10**9, nanosec=sim["ns"] % 10**9)
        clock.publish(Clock(clock=now))
        for topic, value in (
            ("odom", REFERENCE.speed_m_s),
            ("wheel_load", REFERENCE.load_n),
            ("angle_of_attack", sim["alpha"]),
        ):
            type_name, field = inputs.types[topic]
            inputs.publishers[topic].publish(message(type_name, field, float(value), now))

    assert ros.spin_until(lambda: risks and risks[-1].data == 1.0, each=tick)  # 25 mrad: unstable
    ros.spin_until(lambda: False, timeout_s=0.3)  # what is in flight arrives
    before = len(risks)
    sim["ns"] -= 100 * 10**9
    sim["alpha"] = (
        5.0  # stable from now on: a risk of 1 after the jump would be the old assessment
    )
    assert ros.spin_until(
        lambda: ros.values().get("resets") == "1" and len(risks) > before + 5, each=tick
    )
    assert {r.data for r in risks[before:]} == {0.0}
    assert float(ros.values()["stamp_s"]) < 150.0
    assert "monitor reset" in capfd.readouterr().err


def run_node(*ros_args, env=None):
    """The squeal_monitor executable's entry point in a subprocess (this checkout's code)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        "OPENBLAS_NUM_THREADS": "1",
        **(env or {}),
    }
    command = [sys.executable, "-m", "squeal_ros.node_main", "--ros-args", *ros_args]
    return subprocess.Popen(
        command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@pytest.mark.parametrize(
    "ros_args, message",
    [
        (["-p", "wheel_file:=no_such_wheel.yaml"], "cannot start: no_such_wheel.yaml"),
        (
            ["--params-file", "/no/such/params.yaml"],
            "cannot start: Couldn't parse params file: '--params-file /no/such/params.yaml'",
        ),
        (["--params-file", "{malformed}"], "cannot start: Couldn't parse params file"),
        (
            ["-p", "wheel_file"],
            "cannot start: Couldn't parse parameter override rule: '-p wheel_file'",
        ),
        (["-p", "monitor.stale_timeout_s:=fast"], "cannot start: "),
    ],
)
def test_bad_configuration_is_one_line_and_exit_2(tmp_path, ros_args, message):
    if ros_args[-1] == "{malformed}":
        (tmp_path / "bad.yaml").write_text("/**:\n  ros__parameters: [unclosed\n")
        ros_args = [ros_args[0], str(tmp_path / "bad.yaml")]
    process = run_node(*ros_args)
    out, err = process.communicate(timeout=60)
    lines = [line for line in (out + err).splitlines() if line.strip()]
    assert process.returncode == 2, out + err
    assert len(lines) == 1 and message in lines[0], lines


def wait_for(process, lines, done, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    return done()


def read_lines(process):
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(process.stderr), daemon=True)
    reader.start()
    return lines, reader


def test_misspelled_parameters_warn_once_and_double_ctrl_c_exits_0(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    monitor.stale_timeout: 1.0\n"
        "    inputs:\n      alpha:\n        topc: aoa\n"
    )
    process = run_node(
        "--params-file", str(params), "-r", f"__ns:=/squeal_test_{os.getpid()}_main"
    )
    lines, reader = read_lines(process)
    try:
        assert wait_for(process, lines, lambda: any("8 modes" in line for line in lines)), "".join(
            lines
        )
        process.send_signal(signal.SIGINT)
        process.send_signal(signal.SIGINT)  # a double Ctrl-C
        process.wait(timeout=30)
    finally:
        process.kill()
    reader.join(timeout=10)
    assert process.returncode == 0, "".join(lines)
    warnings = [line for line in lines if "unknown parameters" in line]
    assert len(warnings) == 1
    assert "inputs.alpha.topc (did you mean inputs.alpha.topic?)" in warnings[0]
    assert "monitor.stale_timeout (did you mean monitor.stale_timeout_s?)" in warnings[0]
    assert not any("Traceback" in line for line in lines)


def has_sockets(pid):
    """Whether the process has a socket open: the middleware is up (rclpy.init done),
    the node being built or running."""
    try:
        return any(
            os.readlink(f"/proc/{pid}/fd/{fd}").startswith("socket:")
            for fd in os.listdir(f"/proc/{pid}/fd")
        )
    except OSError:  # gone, or an fd closed meanwhile
        return False


@pytest.mark.parametrize(
    "moment, signum",
    [
        ("at once", signal.SIGTERM),
        ("0.3 s", signal.SIGTERM),
        ("0.6 s", signal.SIGTERM),
        ("DDS up", signal.SIGTERM),
        ("DDS up", signal.SIGINT),
        ("spinning", signal.SIGTERM),
    ],
)
def test_a_signal_at_any_moment_exits_0_without_a_traceback(moment, signum):
    """SIGTERM before the interpreter runs our first line acts by default (-15, no output; SIGINT
    would be a KeyboardInterrupt there, so it is sent only once our code runs); from then on
    exit 0. "DDS up": rclpy.init has opened the middleware's sockets, the node is being built
    (0.5 s of precompute)."""
    process = run_node()
    lines, reader = read_lines(process)
    try:
        if moment.endswith(" s"):
            time.sleep(float(moment.split()[0]))
        elif moment == "DDS up":
            assert wait_for(process, lines, lambda: has_sockets(process.pid), timeout_s=60.0)
        elif moment == "spinning":
            assert wait_for(process, lines, lambda: any("8 modes" in line for line in lines))
        process.send_signal(signum)
        process.wait(timeout=30)
    finally:
        process.kill()
    reader.join(timeout=10)
    assert not any("Traceback" in line or "RCLError" in line for line in lines), "".join(lines)
    if moment in ("DDS up", "spinning"):
        assert process.returncode == 0, "".join(lines)
    else:
        assert process.returncode == 0 or (process.returncode == -signal.SIGTERM and not lines)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_while_inputs_flow_exits_0_without_a_traceback(ros, signum):
    """The signal lands while the node runs callbacks at 1 kHz per input: the case where rclpy's
    own signal thread shut the context down during our clean-up ("rcl_shutdown already called",
    or an abort)."""
    inputs = Inputs(ros)
    risk = ros.listen("squeal/risk", Float64)
    process = run_node("-r", f"__ns:={ros.namespace}")
    lines, reader = read_lines(process)
    try:
        send = functools.partial(inputs.send, 0.01)
        assert ros.spin_until(lambda: len(risk) >= 20, timeout_s=60.0, each=send, period_s=0.001)
        process.send_signal(signum)
        ros.spin_until(lambda: process.poll() is not None, timeout_s=30.0, each=send)
        process.wait(timeout=10)
    finally:
        process.kill()
    reader.join(timeout=10)
    assert process.returncode == 0, "".join(lines)
    assert not any("Traceback" in line or "RCLError" in line for line in lines), "".join(lines)


def launch_calls(name):
    """The calls in a launch file by callee name, with their literal positional and keyword
    arguments (ast, no launch_ros)."""
    tree = ast.parse((REPO / "launch" / name).read_text())
    calls = {}
    for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
        callee = (
            call.func.id if isinstance(call.func, ast.Name) else getattr(call.func, "attr", "")
        )
        keywords = {k.arg: k.value for k in call.keywords}
        calls.setdefault(callee, []).append(
            (
                [ast.literal_eval(a) if isinstance(a, ast.Constant) else a for a in call.args],
                keywords,
            )
        )
    return tree, calls


@pytest.mark.parametrize(
    "name, arguments",
    [
        ("squeal_monitor.launch.py", ["params_file", "namespace"]),
        ("bogie.launch.py", ["params_file", "bogie"]),
    ],
)
def test_launch_files_name_what_exists(name, arguments):
    """Without launch_ros: arguments, executable, default parameter file and parameter names
    checked in the source."""
    tree, calls = launch_calls(name)
    assert [args[0] for args, _ in calls["DeclareLaunchArgument"]] == arguments
    ((args, node),) = calls["Node"]
    assert (
        ast.literal_eval(node["package"]) == "squeal_ros"
        and ast.literal_eval(node["executable"]) == "squeal_monitor"
    )
    assert "squeal_monitor = squeal_ros.node_main:main" in (REPO / "setup.py").read_text()
    (share, *path), _ = calls["join"][0]
    assert (REPO.joinpath(*path)).is_file() and path == ["config", "squeal_monitor.yaml"]
    names = {spec.name for spec in PARAMETERS}
    for entry in node["parameters"].elts:
        if isinstance(entry, ast.Dict):
            assert {ast.literal_eval(key) for key in entry.keys} <= names
    wheels = [
        n for n in ast.walk(tree) if isinstance(n, ast.Assign) and n.targets[0].id == "WHEELS"
    ]
    if name == "bogie.launch.py":
        assert len(set(ast.literal_eval(wheels[0].value))) == 4


def test_launch_files_with_launch_ros(monkeypatch, tmp_path):
    """The launch descriptions themselves (needs launch_ros: ROS 2 Jazzy sourced; not on PyPI)."""
    launch_ros = pytest.importorskip("launch_ros")
    import importlib.util

    import ament_index_python.packages

    monkeypatch.setattr(
        ament_index_python.packages, "get_package_share_directory", lambda package: str(tmp_path)
    )
    found = {}
    for name in ("squeal_monitor.launch.py", "bogie.launch.py"):
        spec = importlib.util.spec_from_file_location(
            name.replace(".", "_"), REPO / "launch" / name
        )
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
        found[name] = [e for e in description.entities if isinstance(e, launch_ros.actions.Node)]
    assert len(found["squeal_monitor.launch.py"]) == 1 and len(found["bogie.launch.py"]) == 4
    assert {(n.node_package, n.node_executable) for nodes in found.values() for n in nodes} == {
        ("squeal_ros", "squeal_monitor")
    }


def test_microphone_squeal_heard_live_and_in_diagnostics(ros):
    from std_msgs.msg import Bool, Int16MultiArray

    ros.monitor(**{"validation.audio.topic": "audio"})
    observed = ros.listen("squeal/observed", Bool)
    frequency = ros.listen("squeal/observed_frequency", Float64)
    microphone = ros.probe.create_publisher(Int16MultiArray, "audio", 10)
    sent = itertools.count()
    noise = np.random.default_rng(0)

    def send():  # 0.1 s frames of a 1154 Hz tone (0L3) in noise, at about their real pace
        k = next(sent)
        t = (np.arange(1600) + 1600 * k) / 16000
        samples = 0.1 * np.sin(2 * np.pi * 1154.0 * t) + 0.003 * noise.standard_normal(1600)
        microphone.publish(
            Int16MultiArray(data=np.round(samples * 32767).astype(np.int16).tolist())
        )

    assert ros.spin_until(
        lambda: any(m.data for m in observed) and any(f.data > 0 for f in frequency),
        timeout_s=20.0,
        each=send,
        period_s=0.1,
    )
    assert not observed[0].data and frequency[0].data == 0.0  # not before the minimum duration
    assert all(f.data == pytest.approx(1154.0, rel=0.002) for f in frequency if f.data > 0)
    assert ros.spin_until(
        lambda: ros.values("microphone").get("observed_squeal") == "true", each=send, period_s=0.1
    )
    values = ros.values("microphone")
    assert (
        float(values["observed_frequency_hz"]) == pytest.approx(1154.0, rel=0.002)
        and int(values["audio_frames"]) > 3
    )


def test_microphone_of_an_unsupported_type_is_a_startup_error(ros):
    with pytest.raises(ParameterError, match="validation.audio.type"):
        ros.monitor(
            **{
                "validation.audio.topic": "audio",
                "validation.audio.type": "audio_common_msgs/msg/AudioData",
            }
        )
