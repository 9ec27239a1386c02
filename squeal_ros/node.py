"""ROS 2 node ``squeal_monitor``: a thin rclpy adapter around :class:`squeal_ros.monitor.Monitor`.

    ros2 run squeal_ros squeal_monitor --ros-args --params-file config/squeal_monitor.yaml

Inputs (parameters ``inputs.<name>.topic/type/field/scale``): one value per message,
taken by a validated field path and multiplied by the scale into SI units, stamped with
``header.stamp`` for stamped types and with the node clock (sim time too) otherwise.
Outputs, relative to the namespace, on every assessment that has them
(:func:`squeal_ros.monitor.outputs.outputs` decides, for the replay too):
``squeal/risk`` (Float64, never NaN: not published while STALE or outside the model),
``squeal/predicted_mode`` (String, empty when stable), ``squeal/predicted_frequency``
(Float64 Hz, 0 when stable), ``squeal/max_growth_rate`` (Float64 dB/s),
``squeal/critical_angle`` (Float64 rad), ``squeal/growth_rates`` (Float64MultiArray, one
dimension labelled with the mode names); and every ``diagnostics.period_s`` one status
on ``/diagnostics`` (hardware_id = wheel_id, every number as a KeyValue).
Every parameter of :data:`squeal_ros.parameters.PARAMETERS` is declared with its range;
the non-read-only ones can change at run time (``ros2 param set``).

This is the only module of squeal_ros that imports rclpy.
"""
from __future__ import annotations

import array
import importlib
import math
import operator
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, NameValidationException
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension

from .monitor import Assessment, Monitor, Sample
from .monitor.outputs import DIAGNOSTICS_TOPIC, INPUT_TYPES, OUTPUT_TYPES, diagnostic_status, outputs
from .parameters import PARAMETERS, ParameterError, ParameterSpec
from .wheel_file import WheelFileError

__all__ = ["SquealMonitorNode", "field_reader", "main"]

_NUMERIC_FIELDS = {"double", "float", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}
# Best effort is compatible with reliable and best-effort publishers (sensor drivers, bag play).
_INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
_OUTPUT_DEPTH = 10
_PARAMETER_NAMES = {spec.name for spec in PARAMETERS}


def _message_class(type_name: str):
    """The class of ``pkg/msg/Type`` (or ``pkg/Type``, as get_fields_and_field_types() names them)."""
    package, *_, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def field_reader(type_name: str, field: str):
    """(message class, reader of the number at ``field``, stamped) for a supported input type.

    The path is checked attribute by attribute against get_fields_and_field_types();
    ParameterError names what is wrong.
    """
    if type_name not in INPUT_TYPES:
        raise ParameterError(f"message type {type_name!r} is not supported; use one of {', '.join(INPUT_TYPES)}")
    message_class = _message_class(type_name)
    current, parts = message_class, field.split(".")
    for depth, part in enumerate(parts):
        fields = current.get_fields_and_field_types()
        where = ".".join(parts[: depth + 1])
        if part not in fields:
            raise ParameterError(f"{type_name} has no field {where!r} (there: {', '.join(fields)})")
        kind = fields[part]
        if depth == len(parts) - 1:
            if kind not in _NUMERIC_FIELDS:
                raise ParameterError(f"field {where!r} of {type_name} is {kind}, not a number")
        elif "/" in kind and "<" not in kind and "[" not in kind:
            current = _message_class(kind)
        else:
            raise ParameterError(f"field {where!r} of {type_name} is {kind}, not a message")
    return message_class, operator.attrgetter(field), INPUT_TYPES[type_name]


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(
        description=spec.description, additional_constraints=spec.valid_range(), read_only=spec.read_only
    )
    bounded = spec.minimum is not None and spec.maximum is not None and math.isfinite(spec.minimum) and math.isfinite(spec.maximum)
    if bounded and spec.kind is float:
        descriptor.floating_point_range = [FloatingPointRange(from_value=spec.minimum, to_value=spec.maximum, step=0.0)]
    elif bounded and spec.kind is int:
        descriptor.integer_range = [IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
    return descriptor


def _plain(value):
    """A parameter value as parameters.validate expects it (lists, not array.array)."""
    return list(value) if isinstance(value, (array.array, tuple)) else value


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class SquealMonitorNode(Node):
    """The monitor of one wheel; ``node_options`` go to rclpy's Node (context, overrides, namespace...).

    ParameterError, WheelFileError or FileNotFoundError when it cannot start.
    """

    def __init__(self, **node_options):
        super().__init__("squeal_monitor", **node_options)
        values = {spec.name: self._declare(spec) for spec in PARAMETERS}
        self._monitor = Monitor(values)
        self._monitor.precompute()  # before the first sample, so that no assessment waits for it
        self._wheel_id = values["wheel_id"]
        self._outputs = {
            topic: self.create_publisher(_message_class(type_name), topic, _OUTPUT_DEPTH)
            for topic, type_name in OUTPUT_TYPES.items()
        }
        self._diagnostics_publisher = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, _OUTPUT_DEPTH)
        for name in self._monitor.inputs:
            self._subscribe(name, values)
        self._diagnostics_timer = self.create_timer(values["diagnostics.period_s"], self._publish_diagnostics)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"wheel {self._wheel_id}: {self._monitor.wheel.size} modes, inputs {', '.join(self._monitor.inputs)}"
        )

    def _declare(self, spec: ParameterSpec):
        try:
            return _plain(self.declare_parameter(spec.name, spec.default, _descriptor(spec)).value)
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise ParameterError(f"{error} ({spec.valid_range()})") from None

    def _subscribe(self, name: str, values: dict):
        prefix = f"inputs.{name}."
        try:
            message_class, read, stamped = field_reader(values[prefix + "type"], values[prefix + "field"])
        except ParameterError as error:
            raise ParameterError(f"inputs.{name}: {error}") from None
        scale, clock = values[prefix + "scale"], self.get_clock()

        def receive(message):
            stamp_s = _seconds(message.header.stamp) if stamped else 1e-9 * clock.now().nanoseconds
            assessment = self._monitor.update(Sample(stamp_s, name, scale * read(message)))
            if assessment is not None:
                self._publish(assessment)

        try:
            self.create_subscription(message_class, values[prefix + "topic"], receive, _INPUT_QOS)
        except NameValidationException as error:
            reason = str(error).splitlines()[0]
            raise ParameterError(f"{prefix}topic = {values[prefix + 'topic']!r}: {reason}") from None

    def _publish(self, assessment: Assessment):
        """The outputs the assessment has (squeal_ros.monitor.outputs decides which)."""
        for topic, content in outputs(assessment):
            publisher = self._outputs[topic]
            if publisher.msg_type is Float64MultiArray:
                message = Float64MultiArray(data=content["data"])
                message.layout.dim = [MultiArrayDimension(**dim) for dim in content["layout"]["dim"]]
            else:
                message = publisher.msg_type(data=content)
            publisher.publish(message)

    def _publish_diagnostics(self):
        """The latest assessment as of the node clock (STALE when an input is stale by then)."""
        now = self.get_clock().now()
        assessment = self._monitor.current(1e-9 * now.nanoseconds)
        fields = diagnostic_status(assessment, self.get_fully_qualified_name(), self._wheel_id)
        status = DiagnosticStatus(
            level=bytes([fields["level"]]),
            name=fields["name"],
            message=fields["message"],
            hardware_id=fields["hardware_id"],
            values=[KeyValue(**pair) for pair in fields["values"]],
        )
        self._diagnostics_publisher.publish(DiagnosticArray(header=Header(stamp=now.to_msg()), status=[status]))

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate and apply run-time changes (ros2 param set); a rejected change leaves all unchanged."""
        changes = {p.name: _plain(p.value) for p in parameters if p.name in _PARAMETER_NAMES}
        try:
            self._monitor.reconfigure(changes)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        if "diagnostics.period_s" in changes:
            self.destroy_timer(self._diagnostics_timer)
            self._diagnostics_timer = self.create_timer(changes["diagnostics.period_s"], self._publish_diagnostics)
        return SetParametersResult(successful=True)


def main(args=None) -> int:
    """Run the node until Ctrl-C or shutdown; 1 with a one-line error when it cannot start."""
    rclpy.init(args=args)
    node = None
    try:
        node = SquealMonitorNode()
        rclpy.spin(node)
    except (ParameterError, WheelFileError, FileNotFoundError) as error:
        get_logger("squeal_monitor").fatal(f"cannot start: {error}")
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
