"""ROS 2 node ``squeal_monitor``: a thin rclpy adapter around :class:`squeal_ros.monitor.Monitor`.

    ros2 run squeal_ros squeal_monitor --ros-args --params-file config/squeal_monitor.yaml

Inputs (parameters ``inputs.<name>.topic/type/field/scale``): one value per message,
taken by a validated field path and multiplied by the scale into SI units, stamped with
``header.stamp`` for stamped types and with the node clock (sim time too) otherwise.
A subscription callback only appends (stamp, input, value, node clock on receipt) to the
intake; every ``DRAIN_PERIOD_S`` (steady clock) the whole intake goes through
:meth:`Monitor.process_arrays` at once, and the latest assessment of the batch is published
(the others are counted as coalesced). Outputs, relative to the namespace, for that
assessment where it has them (:func:`squeal_ros.monitor.outputs.outputs` decides, for the
replay too):
``squeal/risk`` (Float64, never NaN: not published while STALE or outside the model),
``squeal/predicted_mode`` (String, empty when stable), ``squeal/predicted_frequency``
(Float64 Hz, 0 when stable), ``squeal/max_growth_rate`` (Float64 dB/s),
``squeal/critical_angle`` (Float64 rad), ``squeal/growth_rates`` (Float64MultiArray, one
dimension labelled with the mode names); and every ``diagnostics.period_s`` one status
on ``/diagnostics`` (hardware_id = wheel_id, every number as a KeyValue), followed by
the intake's status: samples received, assessed, coalesced, lost; WARN on overload.
With ``validation.audio.topic`` set (std_msgs Int16MultiArray or Float32MultiArray), the squeal
detector (:class:`squeal_ros.acoustic.LiveListener`) runs on the microphone: its callback only
queues the frame (stamped with the node clock on receipt: the time of its last sample), and every
``AUDIO_PERIOD_S`` the queued frames are analysed and ``squeal/observed`` (Bool) and
``squeal/observed_frequency`` (Float64 Hz, 0 when none) published; /diagnostics gets a third
status, the microphone's (verdict, heard episodes, the audio's faults). The analysis costs well
under 1 ms per 0.1 s of audio (bench/bench_acoustic.py), run between assessment batches.
Every parameter of :data:`squeal_ros.parameters.PARAMETERS` is declared with its range;
the non-read-only ones can change at run time (``ros2 param set``).

This is the only module of squeal_ros that imports rclpy.
"""

from __future__ import annotations

import array
import copy
import difflib
import importlib
import math
import os
import re
import sys
import tempfile
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    NameValidationException,
)
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import (
    Bool,
    Float32MultiArray,
    Float64,
    Float64MultiArray,
    Header,
    Int16MultiArray,
    MultiArrayDimension,
)

from .acoustic import DetectorSettings, LiveListener
from .bag.messages import field_decoder
from .monitor import Assessment, Monitor
from .monitor.outputs import (
    DIAGNOSTICS_TOPIC,
    INPUT_TYPES,
    OUTPUT_TYPES,
    diagnostic_status,
    outputs,
)
from .node_main import exit_quietly_on_signals, ignore_signals, note_signals
from .parameters import PARAMETERS, ParameterError, ParameterSpec
from .wheel_file import WheelFileError

# the C++ events executor of newer Jazzy rclpy: far less overhead per message than the Python
# executors
try:
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:
    from rclpy.executors import SingleThreadedExecutor as _Executor

__all__ = [
    "AUDIO_PERIOD_S",
    "DRAIN_PERIOD_S",
    "LATE_S",
    "SquealMonitorNode",
    "field_reader",
    "main",
]

# Best effort is compatible with reliable and best-effort publishers (sensor drivers, bag play);
# 1000 samples queue 1 s of a 1 kHz input while the node is held up (another process on its core).
_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT
)
_OUTPUT_DEPTH = 10
_PARAMETER_NAMES = {spec.name for spec in PARAMETERS}
# Period (s, steady clock) at which the intake is assessed: a batch costs far less per sample
# than one sample at a time (bench/bench_node.py), and waits at most this long.
DRAIN_PERIOD_S = 0.01
# A batch whose first sample waited longer than this (s) before it was assessed counts as late:
# the node is overloaded (the latency goal of bench/bench_node.py).
LATE_S = 0.02
# Period (s, steady clock) at which queued microphone frames are analysed and the verdict
# published.
AUDIO_PERIOD_S = 0.1
# Live microphone types: message class and the sample value of full scale.
_AUDIO_TYPES = {
    "std_msgs/msg/Int16MultiArray": (Int16MultiArray, 32768.0),
    "std_msgs/msg/Float32MultiArray": (Float32MultiArray, 1.0),
}
# Exit code for bad configuration (as the squeal-ros command line).
_BAD_CONFIGURATION = 2


def _message_class(type_name: str):
    """The class of ``pkg/msg/Type`` (or ``pkg/Type``, as get_fields_and_field_types() names
    them)."""
    package, *_, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def field_reader(type_name: str, field: str):
    """(message class, reader of ``(header.stamp in ns or None when unstamped, the number at
    field)`` from the serialised message) for a supported input type; ParameterError names what
    is wrong.

    Field paths and the reader are the bag package's
    (:func:`squeal_ros.bag.messages.field_decoder`): a few struct reads of the bytes a raw
    subscription gives, instead of building the Python message.
    """
    if type_name not in INPUT_TYPES:
        raise ParameterError(
            f"message type {type_name!r} is not supported; use one of {', '.join(INPUT_TYPES)}"
        )
    try:
        return _message_class(type_name), field_decoder(type_name, field).decode
    except ValueError as error:
        raise ParameterError(str(error)) from None


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(
        description=spec.description,
        additional_constraints=spec.valid_range(),
        read_only=spec.read_only,
    )
    bounded = (
        spec.minimum is not None
        and spec.maximum is not None
        and math.isfinite(spec.minimum)
        and math.isfinite(spec.maximum)
    )
    if bounded and spec.kind is float:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=spec.minimum, to_value=spec.maximum, step=0.0)
        ]
    elif bounded and spec.kind is int:
        descriptor.integer_range = [
            IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)
        ]
    return descriptor


def _plain(value):
    """A parameter value as parameters.validate expects it (lists, not array.array)."""
    return list(value) if isinstance(value, (array.array, tuple)) else value


class _Intake:
    """Samples received since the last drain, and counts of what became of every sample so far."""

    def __init__(self):
        self.pending: list[
            tuple[float, int, float, float]
        ] = []  # (stamp s, input index, SI value, reference s)
        self.first_at = 0.0  # time.monotonic() when the first pending sample arrived
        self.received = self.assessed = self.published = self.lost = 0
        self.late_batches = self.late_samples = 0
        self.largest_batch = 0
        self.reported = (0, 0, 0)  # (late batches, late samples, lost) at the last diagnostics

    def add(self, sample: tuple[float, int, float, float]) -> None:
        if not self.pending:
            self.first_at = time.monotonic()
        self.pending.append(sample)

    def take(self) -> np.ndarray:
        """The pending samples as columns (4, n): stamps, input indices, values, reference
        times."""
        batch, self.pending = self.pending, []
        waited = time.monotonic() - self.first_at
        self.received += len(batch)
        self.largest_batch = max(self.largest_batch, len(batch))
        if waited > LATE_S:
            self.late_batches += 1
            self.late_samples += len(batch)
        return np.array(batch, dtype=float).T

    def status_fields(self) -> tuple[int, str, list[tuple[str, int]]]:
        """(level, message, counts) for /diagnostics: WARN when samples waited too long or were
        lost since the last call."""
        now = (self.late_batches, self.late_samples, self.lost)
        late_batches, late_samples, lost = (a - b for a, b in zip(now, self.reported))
        self.reported = now
        coalesced = self.assessed - self.published
        counts = [
            ("samples.received", self.received),
            ("samples.assessed", self.assessed),
            ("samples.coalesced", coalesced),
            ("samples.published", self.published),
            ("samples.lost", self.lost),
            ("samples.late", self.late_samples),
            ("batches.late", self.late_batches),
            ("batches.largest", self.largest_batch),
        ]
        summary = (
            f"{self.received} samples received, {self.assessed} assessed, "
            f"{coalesced} coalesced, {self.lost} lost"
        )
        if late_batches or lost:
            return (
                DiagnosticStatus.WARN,
                f"overload: {late_samples} samples in {late_batches} batches "
                f"waited over {LATE_S * 1e3:g} ms, "
                f"{lost} lost in the last period; {summary}",
                counts,
            )
        return DiagnosticStatus.OK, summary, counts


class SquealMonitorNode(Node):
    """The monitor of one wheel; ``node_options`` go to rclpy's Node (context, overrides,
    namespace...).

    ParameterError, WheelFileError or FileNotFoundError when it cannot start.
    """

    def __init__(self, **node_options):
        super().__init__("squeal_monitor", **node_options)
        values = {spec.name: self._declare(spec) for spec in PARAMETERS}
        self._warn_unknown_parameters()
        self._monitor = Monitor(values)
        self._monitor.precompute()  # before the first sample, so that no assessment waits for it
        self._wheel_id = values["wheel_id"]
        self._intake = _Intake()
        self._outputs = {
            topic: self.create_publisher(_message_class(type_name), topic, _OUTPUT_DEPTH)
            for topic, type_name in OUTPUT_TYPES.items()
        }
        self._diagnostics_publisher = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, _OUTPUT_DEPTH
        )
        for index, name in enumerate(self._monitor.inputs):
            self._subscribe(index, name, values)
        self._drain_timer = self.create_timer(
            DRAIN_PERIOD_S, self._drain, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self._diagnostics_timer = self.create_timer(
            values["diagnostics.period_s"], self._publish_diagnostics
        )
        self._listener = self._listen(values) if values["validation.audio.topic"] else None
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(
            f"wheel {self._wheel_id}: {self._monitor.wheel.size} modes, "
            f"inputs {', '.join(self._monitor.inputs)}"
        )

    def _declare(self, spec: ParameterSpec):
        try:
            return _plain(self.declare_parameter(spec.name, spec.default, _descriptor(spec)).value)
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise ParameterError(f"{error} ({spec.valid_range()})") from None

    def _warn_unknown_parameters(self):
        """One warning naming every parameter given (file, -p or ``parameter_overrides``) that is
        not declared, and the closest declared name.

        The names given are read from rclpy's private ``Node._parameter_overrides``: rcl matches
        the ``--params-file`` and ``-p`` arguments to this node (node name, namespace, ``/**``
        wildcards) and rclpy keeps the result only there; rclpy (Jazzy 7.1, and Rolling) has no
        public getter. The one public way to see them, the Node option
        ``automatically_declare_parameters_from_overrides``, declares every override (the
        misspelled ones too) as a parameter of the node without our descriptors, mixed with
        rclpy's own ``use_sim_time`` and ``start_type_description_service``; re-parsing the
        arguments would repeat rcl's matching rules. test_node checks the warning on the
        installed rclpy; should a release drop the attribute, the node still starts, without
        this warning.
        """
        declared = self.list_parameters([], 0).names
        given = getattr(self, "_parameter_overrides", {})
        unknown = sorted(name for name in given if not self.has_parameter(name))
        if unknown:
            hints = []
            for name in unknown:
                close = difflib.get_close_matches(name, declared, n=1)
                hints.append(
                    f"{name} (did you mean {close[0]}?)"
                    if close
                    else f"{name} (no declared parameter is close)"
                )
            self.get_logger().warn(f"unknown parameters, ignored: {', '.join(hints)}")

    def _subscribe(self, index: int, name: str, values: dict):
        prefix = f"inputs.{name}."
        try:
            message_class, read = field_reader(values[prefix + "type"], values[prefix + "field"])
        except ParameterError as error:
            raise ParameterError(f"inputs.{name}: {error}") from None
        scale, clock, add = values[prefix + "scale"], self.get_clock(), self._intake.add

        def receive(data: bytes):
            # the node clock: sim time when active, else ROS time, which is the system time
            # (time_ns: 50x cheaper than now())
            received_s = 1e-9 * (
                clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()
            )
            stamp_ns, value = read(data)
            if stamp_ns is None:
                stamp_s = received_s
            else:  # sec + 1e-9 nanosec, as the replay takes it (offline.replay.sample_stamps_s)
                seconds, nanoseconds = divmod(stamp_ns, 1_000_000_000)
                stamp_s = seconds + 1e-9 * nanoseconds
            add((stamp_s, index, scale * value, received_s))

        try:
            self.create_subscription(
                message_class,
                values[prefix + "topic"],
                receive,
                _INPUT_QOS,
                raw=True,  # serialised: no Python message built
                event_callbacks=SubscriptionEventCallbacks(message_lost=self._count_lost),
            )
        except NameValidationException as error:
            reason = str(error).splitlines()[0]
            raise ParameterError(
                f"{prefix}topic = {values[prefix + 'topic']!r}: {reason}"
            ) from None

    def _listen(self, values: dict) -> LiveListener:
        """The microphone: a subscription that queues frames, a timer that analyses them, the two
        verdict topics."""
        type_name = values["validation.audio.type"]
        if type_name not in _AUDIO_TYPES:
            raise ParameterError(
                f"validation.audio.type = {type_name!r}: "
                f"the node reads {' or '.join(_AUDIO_TYPES)}"
            )
        try:
            listener = LiveListener(DetectorSettings.from_parameters(values))
        except ValueError as error:
            raise ParameterError(f"validation.audio: {error}") from None
        message_class, full_scale = _AUDIO_TYPES[type_name]
        dtype = np.int16 if message_class is Int16MultiArray else np.float32
        self._audio_pending: list[tuple[np.ndarray, float]] = []
        clock = self.get_clock()

        def receive(message):
            received_s = 1e-9 * (
                clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()
            )
            self._audio_pending.append(
                (np.frombuffer(message.data, dtype) / full_scale, received_s)
            )

        try:
            self.create_subscription(
                message_class, values["validation.audio.topic"], receive, _INPUT_QOS
            )
        except NameValidationException as error:
            raise ParameterError(
                f"validation.audio.topic = {values['validation.audio.topic']!r}: "
                f"{str(error).splitlines()[0]}"
            ) from None
        self._observed = self.create_publisher(Bool, "squeal/observed", _OUTPUT_DEPTH)
        self._observed_frequency = self.create_publisher(
            Float64, "squeal/observed_frequency", _OUTPUT_DEPTH
        )
        self._audio_timer = self.create_timer(
            AUDIO_PERIOD_S, self._hear, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        return listener

    def _hear(self):
        """Analyse the queued microphone frames; publish the verdict of the latest analysed
        frame."""
        frames, self._audio_pending = self._audio_pending, []
        analysed = False
        for samples, end_s in frames:
            analysed |= self._listener.on_frame(samples, end_s)
        if analysed:
            self._observed.publish(Bool(data=self._listener.observed))
            self._observed_frequency.publish(Float64(data=self._listener.frequency_hz))

    def _count_lost(self, status):
        self._intake.lost += status.total_count_change

    def _drain(self):
        """Assess every sample received since the last drain in one batch; publish the latest
        assessment."""
        if not self._intake.pending:
            return
        stamps, index, values, received = self._intake.take()
        resets = self._monitor.resets
        columns, _ = self._monitor.process_arrays(stamps, index, values, reference_s=received)
        if self._monitor.resets > resets:
            self.get_logger().warn(
                f"time went back by more than monitor.time_jump_tolerance_s: monitor reset "
                f"({self._monitor.resets - resets} now, {self._monitor.resets} so far); "
                "held inputs and status cleared"
            )
        self._intake.assessed += len(columns)
        if len(columns):
            self._publish(columns.row(len(columns) - 1))
            self._intake.published += 1

    def _publish(self, assessment: Assessment):
        """The outputs the assessment has (squeal_ros.monitor.outputs decides which)."""
        for topic, content in outputs(assessment):
            publisher = self._outputs[topic]
            if publisher.msg_type is Float64MultiArray:
                message = Float64MultiArray(data=content["data"])
                message.layout.dim = [
                    MultiArrayDimension(**dim) for dim in content["layout"]["dim"]
                ]
            else:
                message = publisher.msg_type(data=content)
            publisher.publish(message)

    def _publish_diagnostics(self):
        """The latest assessment as of the node clock (STALE when an input is stale by then), then
        the intake's status."""
        self._drain()  # what has arrived is part of the latest assessment
        now = self.get_clock().now()
        assessment = self._monitor.current(1e-9 * now.nanoseconds)
        fields = diagnostic_status(assessment, self.get_fully_qualified_name(), self._wheel_id)
        squeal = DiagnosticStatus(
            level=bytes([fields["level"]]),
            name=fields["name"],
            message=fields["message"],
            hardware_id=fields["hardware_id"],
            values=[KeyValue(**pair) for pair in fields["values"]],
        )
        level, message, counts = self._intake.status_fields()
        intake = DiagnosticStatus(
            level=level,
            name=f"{self.get_fully_qualified_name()}: intake",
            message=message,
            hardware_id=self._wheel_id,
            values=[KeyValue(key=key, value=str(count)) for key, count in counts],
        )
        statuses = [squeal, intake]
        if self._listener is not None:
            self._hear()
            heard = self._listener
            statuses.append(
                DiagnosticStatus(
                    level=DiagnosticStatus.OK,
                    name=f"{self.get_fully_qualified_name()}: microphone",
                    message=f"squeal heard at {heard.frequency_hz:.1f} Hz"
                    if heard.observed
                    else "no squeal heard",
                    hardware_id=self._wheel_id,
                    values=[
                        KeyValue(key=key, value=value)
                        for key, value in heard.diagnostics().items()
                    ],
                )
            )
        self._diagnostics_publisher.publish(
            DiagnosticArray(header=Header(stamp=now.to_msg()), status=statuses)
        )

    def _validate_parameters(self, parameters) -> SetParametersResult:
        """On-set: accept run-time changes (ros2 param set) only if valid all together; nothing
        changes here."""
        changes = {p.name: _plain(p.value) for p in parameters if p.name in _PARAMETER_NAMES}
        try:
            # reconfigure only rebinds the monitor's settings: on a shallow copy it validates
            # without applying
            copy.copy(self._monitor).reconfigure(changes)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        """Post-set: apply the changes that _validate_parameters accepted."""
        changes = {p.name: _plain(p.value) for p in parameters if p.name in _PARAMETER_NAMES}
        self._monitor.reconfigure(changes)
        if "diagnostics.period_s" in changes:
            self.destroy_timer(self._diagnostics_timer)
            self._diagnostics_timer = self.create_timer(
                changes["diagnostics.period_s"], self._publish_diagnostics
            )


def _init_rclpy(args) -> None:
    """rclpy.init without rclpy's signal handlers (see :func:`main`), with what rcl prints on
    stderr held back: on RCLError (bad --ros-args) the error alone, in one line."""
    with tempfile.TemporaryFile() as held:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            error = None
        except RCLError as caught:
            error = caught
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        if error is None:
            held.seek(0)
            sys.stderr.buffer.write(held.read())
            sys.stderr.flush()
            return
    reason = re.sub(r", at [^,]*:\d+", "", str(error).splitlines()[0])
    raise ParameterError(reason.removeprefix("failed to initialize rcl: "))


def main(args=None) -> int:
    """Run the node until Ctrl-C or SIGTERM (exit 0, no traceback, at any moment); exit
    2 with a one-line error when the configuration is bad (--ros-args, parameters, wheel file).

    The signals are ours alone: rclpy's handlers would shut the context down from their own
    thread, racing the clean-up here (rcl_shutdown called twice at once: an RCLError, or an
    abort). While the node is built a signal raises SystemExit; while it spins, a signal only
    ends the loop (within the 0.1 s spin step), so that nothing is raised inside the
    executor's callbacks. The executor is shut down before the node is destroyed.
    """
    exit_quietly_on_signals()
    node = executor = None
    try:
        _init_rclpy(args)
        node = SquealMonitorNode()
        executor = _Executor()
        executor.add_node(node)
        stop = note_signals()
        while not stop:
            executor.spin_once(timeout_sec=0.1)
    except (ParameterError, WheelFileError, FileNotFoundError) as error:
        get_logger("squeal_monitor").fatal(f"cannot start: {error}")
        return _BAD_CONFIGURATION
    finally:
        ignore_signals()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
