"""``squeal-ros replay``: recorded bags through the live squeal monitor, results as files.

    squeal-ros replay BAG [BAG ...] [--params-file F] [--output-dir DIR] [--json] [--quiet]

A BAG is a rosbag2 MCAP directory (metadata.yaml + .mcap files) or a bare .mcap file
(profile ros2, cdr messages, ros2msg schemas). Nothing is loaded whole: the bag is streamed
and every output is streamed out.

Inputs are those of the node's parameter file: ``inputs.<name>.topic/type/field/scale``
for the inputs the monitor uses (the required ones and the optional ones with a topic), of
the types the node supports (:data:`squeal_ros.monitor.outputs.INPUT_TYPES`). **Topic matching**: a name starting with
"/" must be in the bag as given; a relative name ``x`` (as in the parameter file) matches the
bag topic ``/x``, else the one topic ending in ``/x`` (e.g. ``/train/x``); several of those
are a usage error listing them. The same rule applies to ``validation.topic``.

Each sample is ``scale × field`` stamped with ``header.stamp`` (sec + 1e-9 nanosec) for
stamped types, else with its log time, as the node under ``ros2 bag play --clock`` would see
it, and its log time is its reference time (README: Time and stamps); samples reach :meth:`Monitor.process_arrays` in log-time order, so the assessments are those of
the node (``Monitor`` is the node's class; nothing of the model or the monitor is redone here).

Outputs in DIR (default: the current directory; never inside an input rosbag2 directory, never
a path of an input), ``<name>`` being the bag directory's name or the .mcap file's stem:

* ``<name>.results.mcap``: the node's output topics (``/squeal/risk``, ``/squeal/predicted_mode``,
  ``/squeal/predicted_frequency``, ``/squeal/max_growth_rate``, ``/squeal/critical_angle``,
  ``/squeal/growth_rates``; content rules of :func:`squeal_ros.monitor.outputs.outputs`), each logged at the log
  time of the input message that brought the assessment, and ``/diagnostics``
  (:func:`diagnostic_array`) every ``diagnostics.period_s`` of log time from the first input
  message on, reflecting every input message logged until then (the node's timer); in a gap
  of log time the ticks stop once every input is stale and resume at the tick before the
  next message.
* ``<name>.assessments.csv``: one row per assessment with a header: ``log_time_ns``, then the
  fields of :meth:`Assessment.flat` (every field but the message, which /diagnostics carries):
  ``stamp_s`` as ``%.9f`` (s), other reals as ``%.12g`` (SI units), integers, booleans as
  true/false, the status and mode by name, empty for None (:mod:`.table_format`).
* ``<name>.summary.json``: bag (as given), complete, error (null or why the bag is incomplete),
  duration_s (log time of the first to the last input sample), samples / rejected /
  out_of_order / future / unset per input (messages read; the monitor's counts), resets, assessments,
  time_at_risk_fraction, episodes, validation: topic, tp, fp, fn, tn, precision, recall, f1,
  observed_episodes, hits, misses, false_alarms, median_onset_lead_s, tolerance_s (rules in
  :mod:`squeal_ros.offline.validation`; the observed topic is read in a first pass over the
  bag), or null when ``validation.topic`` is empty or not in the bag.

Every file is written under a temporary name and renamed when complete, the summary last.
An **episode** is a maximal run of consecutive assessments whose status is WARN or ERROR with a
risk (an alarm driven by the risk; ERROR outside the model has no risk and is none); it starts
at its first assessment's stamp and ends at the stamp of the next assessment, or where the inputs
of its last assessment went stale when earlier (or at the last one when the bag ends in an episode). Each lists start_s, end_s, peak_risk and, at its largest
max_growth_rate_db_s, predicted_mode, predicted_frequency_hz and max_growth_rate_db_s.
**time_at_risk_fraction** is the time in episodes over the time with fresh inputs (null when
that is zero).

Exit codes: 0 every bag complete; 2 bad usage or configuration (one line, nothing written:
every bag is checked before the first is replayed; a missing topic lists the bag's topics
and types, an unsupported type names the supported ones, an empty bag says so); 3 a bag was
damaged (truncated, garbage, wrong schema, unknown encoding; a rosbag2 directory whose .mcap
is no MCAP at all): everything before the damage is replayed and its outputs are written with
``"complete": false`` and the reason (a bare file that is no MCAP is bad usage).
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import parameters as params
from ..bag import (NO_STAMP, BagCorruptError, BagEmptyError, BagError, BagInfo, ResultsWriter, SampleBatch, iter_sample_batches,
                   open_bag, validate_field_path)
from ..bag.messages import CDR_HEADER, encode, fixed_layout, normalize_type
from ..bag.writer import apply_default_mode
from ..cli import UsageError
from ..model.wheel import ModalBasis
from ..monitor import Assessment, AssessmentColumns, Monitor, Status
from ..monitor.monitor import STATIONARY
from ..monitor.outputs import DIAGNOSTICS_TOPIC, INPUT_TYPES, OUTPUT_TYPES, diagnostic_status, growth_rates_layout, output_columns
from ..progress import ProgressBar
from ..wheel_file import WheelFileError
from .table_format import Column, boolean, category, fixed, format_rows, integer, real
from .validation import DEFAULT_TOLERANCE_S, EpisodeTracker, confusion_counts, match_episodes, rates

__all__ = [
    "AtomicText",
    "EXIT_INCOMPLETE",
    "OUTPUT_SUFFIXES",
    "RESULTS",
    "SUMMARY",
    "TABLE",
    "VALIDATION_TYPES",
    "BagPlan",
    "ReplayConfig",
    "add_replay_command",
    "configure_replay_parser",
    "diagnostic_array",
    "load_config",
    "match_topic",
    "plan_bags",
    "bag_name",
    "replay_bag",
    "sample_stamps_s",
    "run_replay_cli",
]

EXIT_INCOMPLETE = 3
VALIDATION_TYPES = ("std_msgs/msg/Bool", "std_msgs/msg/Float64", "std_msgs/msg/Float32")
NODE_NAME = "/squeal_monitor"  # fully qualified name of the node in the root namespace
OUTPUT_SUFFIXES = RESULTS, TABLE, SUMMARY = (".results.mcap", ".assessments.csv", ".summary.json")
_ALARM = (Status.WARN, Status.ERROR)
_ROWS_PER_FORMAT = 1 << 14  # CSV rows formatted per call
_FLOAT64_PAYLOAD = fixed_layout("std_msgs/msg/Float64")  # its CDR payload: header, value


def diagnostic_array(assessment: Assessment, stamp_ns: int, hardware_id: str, node_name: str = NODE_NAME) -> dict:
    """The node's /diagnostics message (DiagnosticArray fields) for ``assessment`` at ``stamp_ns`` (ns)."""
    return {"header": {"stamp": stamp_ns, "frame_id": ""}, "status": [diagnostic_status(assessment, node_name, hardware_id)]}


# -- configuration and bags ---------------------------------------------------------------


@dataclass(frozen=True)
class ReplayConfig:
    """Parameters (every one, by name), the wheel and the inputs in use."""

    values: dict
    wheel: ModalBasis
    inputs: tuple[str, ...]


def load_config(params_file: str | None) -> ReplayConfig:
    """The node's configuration from a parameter file (defaults without one); UsageError when invalid."""
    try:
        values = params.load_params_file(params_file) if params_file else params.defaults()
        monitor = Monitor(values)
    except params.ParameterError as error:
        raise UsageError(str(error)) from None
    except (WheelFileError, FileNotFoundError) as error:
        raise UsageError(f"wheel_file: {error}") from None
    for name in monitor.inputs:
        configured = values[f"inputs.{name}.type"]
        _check_type(f"inputs.{name}.type", configured, INPUT_TYPES)
        _check_field(f"inputs.{name}.field", configured, values[f"inputs.{name}.field"])
    if values["validation.topic"]:
        _check_type("validation.type", values["validation.type"], VALIDATION_TYPES)
        _check_field("validation.field", values["validation.type"], values["validation.field"])
    return ReplayConfig(values, monitor.wheel, monitor.inputs)


def _check_type(parameter: str, type_name: str, supported: Sequence[str]) -> None:
    try:
        known = normalize_type(type_name) in supported
    except ValueError:
        known = False
    if not known:
        raise UsageError(f"{parameter} = {type_name!r} is not supported; use one of {', '.join(supported)}")


def _check_field(parameter: str, type_name: str, field: str) -> None:
    try:
        validate_field_path(normalize_type(type_name), field)
    except ValueError as error:
        raise UsageError(f"{parameter}: {error}") from None


def match_topic(wanted: str, topics: Iterable[str]) -> str | None:
    """The bag topic a parameter's topic names (module rule), None when there is none; LookupError when several fit."""
    topics = list(topics)
    if wanted.startswith("/"):
        return wanted if wanted in topics else None
    if "/" + wanted in topics:
        return "/" + wanted
    candidates = [topic for topic in topics if topic.endswith("/" + wanted)]
    if len(candidates) > 1:
        raise LookupError(f"topic {wanted!r} matches several topics: {', '.join(candidates)}; give the full name")
    return candidates[0] if candidates else None


@dataclass(frozen=True)
class BagPlan:
    """One bag, checked: where its outputs go and the selections to read (None when nothing is readable)."""

    path: str  # as given
    name: str
    info: BagInfo | None
    selections: dict[str, tuple[str, str, str]] | None  # input -> (bag topic, type, field)
    validation: tuple[str, str, str] | None
    problem: str | None  # damage known before reading (the bag is then incomplete)

    def output(self, output_dir: Path, suffix: str) -> Path:
        return output_dir / f"{self.name}{suffix}"


def bag_name(path: Path) -> str:
    resolved = path.resolve()
    return resolved.name if resolved.is_dir() else (resolved.stem if resolved.suffix == ".mcap" else resolved.name)


def _selection(info: BagInfo, label: str, prefix: str, values: dict, required: bool = True) -> tuple[str, str, str] | None:
    """(bag topic, type, field) of ``prefix``.topic/type/field; None when absent and not required, else UsageError."""
    wanted, type_name = values[f"{prefix}.topic"], normalize_type(values[f"{prefix}.type"])
    try:
        topic = match_topic(wanted, info.topics)
    except LookupError as error:
        raise UsageError(f"{info.path}: {label}: {error}") from None
    if topic is None:
        if not required:
            return None
        expected = wanted if wanted.startswith("/") else f"/{wanted} or .../{wanted}"
        raise UsageError(f"{info.path}: {label}: no topic {expected} ({type_name}); the bag has: {info.describe_topics()}")
    found = info.topics[topic].type
    if found != type_name:
        raise UsageError(f"{info.path}: {label}: topic {topic} has type {found or '(none)'} in the bag, not {type_name} ({prefix}.type)")
    return topic, type_name, values[f"{prefix}.field"]


def _plan(path: str, config: ReplayConfig) -> BagPlan:
    name = bag_name(Path(path))
    try:
        info = open_bag(path)
    except BagCorruptError as error:  # nothing readable at all
        return BagPlan(path, name, None, None, None, str(error))
    except BagEmptyError as error:
        raise UsageError(f"empty bag: {error}") from None
    except BagError as error:
        raise UsageError(str(error)) from None
    values = config.values
    try:
        selections = {input_: _selection(info, f"input {input_!r}", f"inputs.{input_}", values) for input_ in config.inputs}
        validation = _selection(info, "validation", "validation", values, required=False) if values["validation.topic"] else None
    except UsageError as error:
        if info.problem is None:
            raise
        return BagPlan(path, name, None, None, None, f"{error}; the bag is damaged: {info.problem}")
    return BagPlan(path, name, info, selections, validation, info.problem)


def _bag_directory(path: Path) -> Path | None:
    """The rosbag2 directory an input is or lies in (None for a bare .mcap elsewhere)."""
    resolved = path.resolve()
    if resolved.is_dir():
        return resolved
    return resolved.parent if (resolved.parent / "metadata.yaml").exists() else None


def plan_bags(paths: Sequence[str], config: ReplayConfig, output_dir: str | os.PathLike) -> tuple[Path, list[BagPlan]]:
    """Check every bag and the output paths before anything is replayed; (output folder, plans) or UsageError."""
    folder = Path(output_dir).resolve()
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--output-dir {output_dir}: not a directory")
    plans = [_plan(path, config) for path in paths]
    inputs = {Path(path).resolve() for path in paths}
    inputs |= {Path(file).resolve() for plan in plans if plan.info for file in plan.info.files}
    owners: dict[Path, str] = {}
    for plan in plans:
        bag_directory = _bag_directory(Path(plan.path))
        if bag_directory is not None and (folder == bag_directory or bag_directory in folder.parents):
            raise UsageError(f"--output-dir {folder} is inside the input bag {bag_directory}; write elsewhere")
        for suffix in OUTPUT_SUFFIXES:
            target = plan.output(folder, suffix).resolve()
            if target in inputs:
                raise UsageError(f"output {target} of bag {plan.path} would overwrite an input")
            if target in owners:
                raise UsageError(f"bags {owners[target]} and {plan.path} would both write {target}")
            owners[target] = plan.path
    return folder, plans


# -- replay of one bag --------------------------------------------------------------------


def sample_stamps_s(batch: SampleBatch) -> np.ndarray:
    """Sample stamps in s: header.stamp as the node takes it (sec + 1e-9 nanosec) for stamped types, else the log time."""
    seconds, nanoseconds = np.divmod(batch.stamp_ns, 1_000_000_000)
    header = seconds.astype(np.float64) + 1e-9 * nanoseconds.astype(np.float64)
    return np.where(batch.stamp_ns != NO_STAMP, header, 1e-9 * batch.log_time_ns.astype(np.float64))


class AtomicText:
    """A file written under a temporary name beside ``path`` and renamed onto it by :meth:`commit`.

    ``file`` takes text (UTF-8), or bytes when ``binary``.
    """

    def __init__(self, path: Path, binary: bool = False):
        self.path = path
        descriptor, self._temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        self.file = os.fdopen(descriptor, "wb") if binary else os.fdopen(descriptor, "w", encoding="utf-8", newline="")

    def commit(self) -> None:
        self.file.flush()
        os.fsync(self.file.fileno())
        self.file.close()
        apply_default_mode(self._temporary)
        os.replace(self._temporary, self.path)

    def abort(self) -> None:
        self.file.close()
        if os.path.exists(self._temporary):
            os.remove(self._temporary)


def table_columns(columns: AssessmentColumns, log_ns: np.ndarray) -> list:
    """The CSV columns of assessments in the order of the header: log_time_ns, then :meth:`Assessment.flat`."""
    c = columns
    table = [integer(log_ns), fixed(c.stamp_s), category(c.status, [status.name for status in Status])]
    table += [real(c.inputs[name]) for name in ("alpha", "speed", "load", "lateral_offset", "mu_s", "gamma")]
    table += [boolean((c.condition == STATIONARY).astype(np.int8)), real(c.alpha_c_rad), real(c.margin_rad), boolean(c.unstable),
              real(c.risk), integer(np.full(len(c), c.risk_samples)), category(c.predicted_index, c.mode_names),
              real(c.predicted_frequency_hz), real(c.max_growth_rate_db_s)]
    table += [real(c.growth_rate_db_s[:, mode]) for mode in range(len(c.mode_names))]
    table += [integer(counts[:, k]) for counts in (c.rejected, c.out_of_order, c.future, c.unset) for k in range(len(c.input_names))]
    table.append(integer(c.resets))
    return table


def _payload_prefix(type_name: str, template: dict, tail_bytes: int) -> np.ndarray:
    """The CDR bytes of a message before its last ``tail_bytes`` (the part that varies)."""
    payload = encode(type_name, template)
    return np.frombuffer(payload[:len(payload) - tail_bytes], np.uint8)


class _Replay:
    """The state of one bag's replay: monitor, output files, episodes and validation counts."""

    def __init__(self, plan: BagPlan, config: ReplayConfig, folder: Path, observed: EpisodeTracker | None):
        values = config.values
        self.plan, self.folder, self.observed = plan, folder, observed
        self.monitor = Monitor(values, config.wheel)
        self.hardware_id = values["wheel_id"]
        self.names = tuple(plan.selections or config.inputs)
        self.scales = np.array([values[f"inputs.{name}.scale"] for name in self.names], dtype=float)
        self.period_ns = max(1, round(values["diagnostics.period_s"] * 1e9))
        # after this long without a message (ns) every input is stale: ticks stop until the next message
        self.quiet_ns = round((values["monitor.max_future_s"] + values["monitor.stale_timeout_s"]) * 1e9) + self.period_ns
        self.next_tick_ns: int | None = None
        self.samples = dict.fromkeys(self.names, 0)
        self.first_log_ns: int | None = None
        self.last_log_ns: int | None = None
        self.assessments = 0
        self.last: AssessmentColumns | None = None
        self.pending: list[list[Column]] = []  # CSV columns not yet formatted
        self.pending_rows = 0
        labels = [encode("std_msgs/msg/String", name) for name in ("", *config.wheel.names)]  # "" when stable
        self.mode_lengths = np.array([len(label) for label in labels])
        self.mode_payloads = np.array([np.frombuffer(label.ljust(self.mode_lengths.max(), b"\0"), np.uint8) for label in labels])
        self.rates_prefix = _payload_prefix("std_msgs/msg/Float64MultiArray",
                                            {"layout": growth_rates_layout(config.wheel.names), "data": [0.0] * config.wheel.size},
                                            8 * config.wheel.size)
        self.alarms = EpisodeTracker()
        self.details: list[list] = []  # per episode: [peak risk, (max growth dB/s, mode, frequency Hz) at the largest growth]
        self.counts = dict.fromkeys(("tp", "fp", "fn", "tn"), 0)
        self.results, self.table = ResultsWriter(plan.output(folder, RESULTS)), None
        try:
            self.table = AtomicText(plan.output(folder, TABLE), binary=True)
            for topic, type_name in OUTPUT_TYPES.items():
                self.results.add_topic("/" + topic, type_name)
            self.results.add_topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray")
            self.table.file.write((",".join(["log_time_ns", *self.monitor.current(0.0).flat()]) + "\n").encode())
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        self.results.abort()
        if self.table is not None:
            self.table.abort()

    def feed(self, batch: SampleBatch) -> None:
        """Take one batch of input samples (log-time order); diagnostics at every tick they pass."""
        log_ns = batch.log_time_ns
        for index, count in enumerate(np.bincount(batch.input_index, minlength=len(self.names)).tolist()):
            self.samples[self.names[index]] += count
        if self.first_log_ns is None:
            self.first_log_ns = int(log_ns[0])
            self.next_tick_ns = self.first_log_ns + self.period_ns
        previous_ns, self.last_log_ns = self.last_log_ns, int(log_ns[-1])
        stamps = sample_stamps_s(batch)
        values = self.scales[batch.input_index] * batch.value
        ticks = []  # (samples logged up to the tick, tick ns): the ticks this batch passes
        while (cut := int(np.searchsorted(log_ns, self.next_tick_ns, side="right"))) < len(log_ns):
            quiet_since_ns = int(log_ns[cut - 1]) if cut else previous_ns
            if self.next_tick_ns > quiet_since_ns + self.quiet_ns:  # in a gap, every input stale since a period:
                self.next_tick_ns += (int(log_ns[cut]) - self.next_tick_ns) // self.period_ns * self.period_ns  # the tick before the next message
            ticks.append((cut, self.next_tick_ns))
            self.next_tick_ns += self.period_ns
        columns, states = self.monitor.process_arrays(stamps, batch.input_index, values, [(cut, 1e-9 * tick) for cut, tick in ticks],
                                                      reference_s=1e-9 * log_ns.astype(np.float64))
        assessed = log_ns[columns.trigger]
        self._publish(columns, assessed, [(int(np.searchsorted(columns.trigger, cut)), tick, state) for (cut, tick), state in zip(ticks, states)])
        if len(columns):
            self._record(columns, assessed)

    def _diagnostics(self, now_ns: int, assessment: Assessment) -> None:
        """The /diagnostics message of one tick (log time)."""
        self.results.write(DIAGNOSTICS_TOPIC, now_ns, diagnostic_array(assessment, now_ns, self.hardware_id))

    def _record(self, columns: AssessmentColumns, log_ns: np.ndarray) -> None:
        self._tabulate(table_columns(columns, log_ns))
        alarm = ~np.isnan(columns.risk) & np.isin(columns.status, _ALARM)
        fresh_until = columns.stamp_s + columns.stale_timeout_s - columns.age_s.max(axis=1)  # when the inputs go stale
        episodes = self.alarms.add(columns.stamp_s, alarm, fresh_until)
        self._note(columns, episodes)
        if self.observed is not None:
            for key, count in confusion_counts(alarm, self.observed.state_at(columns.stamp_s)).items():
                self.counts[key] += count
        self.assessments += len(columns)
        self.last = columns

    def _tabulate(self, table: list[Column] | None = None) -> None:
        """CSV rows, formatted a few thousand at a time (the formatting costs per call as well as per row)."""
        if table is not None:
            self.pending.append(table)
            self.pending_rows += len(table[0])
        if self.pending and (table is None or self.pending_rows >= _ROWS_PER_FORMAT):
            joined = [Column(first.kind, np.concatenate([part[k].values for part in self.pending]), first.name, **first.options)
                      for k, first in enumerate(self.pending[0])]
            self.table.file.write(format_rows(joined))
            self.pending, self.pending_rows = [], 0

    def _publish(self, columns: AssessmentColumns, log_ns: np.ndarray, ticks) -> None:
        """The node's output topics (the rules of output_columns) in bulk and in publishing order,
        and /diagnostics at each tick ``(assessments before it, tick ns, assessment then)``."""
        messages = []
        for topic, (published, contents) in output_columns(columns).items():
            lengths = None
            if topic == "squeal/predicted_mode":
                lengths = self.mode_lengths[contents + 1]
                payloads = self.mode_payloads[contents + 1]
            elif topic == "squeal/growth_rates":
                data = np.ascontiguousarray(contents, dtype="<f8").view(np.uint8)
                payloads = np.concatenate([np.broadcast_to(self.rates_prefix, (len(data), self.rates_prefix.size)), data], axis=1)
            else:
                payloads = np.empty(len(contents), _FLOAT64_PAYLOAD)
                payloads["cdr"], payloads["value"] = CDR_HEADER, contents
                payloads = payloads.view(np.uint8).reshape(len(contents), _FLOAT64_PAYLOAD.itemsize)
            messages.append(("/" + topic, published, payloads, lengths))
        diagnostics = [(stop, DIAGNOSTICS_TOPIC, tick_ns, diagnostic_array(assessment, tick_ns, self.hardware_id))
                       for stop, tick_ns, assessment in ticks]  # as _diagnostics writes them, in one call with the rows
        self.results.write_rows(log_ns, messages, diagnostics)

    def _note(self, columns: AssessmentColumns, episodes: np.ndarray) -> None:
        """Fold the assessments of each episode into its peak risk and the prediction at its largest growth rate."""
        growth = columns.max_growth_rate_db_s
        for episode in np.unique(episodes[episodes >= 0]).tolist():
            rows = np.flatnonzero(episodes == episode)
            top = rows[np.argmax(growth[rows])]
            index = int(columns.predicted_index[top])
            peak = (float(growth[top]), columns.mode_names[index] if index >= 0 else None,
                    None if index < 0 else float(columns.predicted_frequency_hz[top]))
            risk = float(columns.risk[rows].max())
            if episode == len(self.details):
                self.details.append([risk, peak])
            detail = self.details[episode]
            detail[0] = max(detail[0], risk)
            if peak[0] > detail[1][0]:
                detail[1] = peak

    def finish(self, error: str | None) -> dict:
        """Emit the remaining diagnostics, write every file and return the summary."""
        while self.next_tick_ns is not None and self.next_tick_ns <= self.last_log_ns:
            self._diagnostics(self.next_tick_ns, self.monitor.current(1e-9 * self.next_tick_ns))
            self.next_tick_ns += self.period_ns
        summary = self.summary(error)
        document = AtomicText(self.plan.output(self.folder, SUMMARY))
        try:
            self._tabulate()
            document.file.write(json.dumps(summary, indent=2, allow_nan=False) + "\n")
            self.results.close()
            self.table.commit()
        except BaseException:
            document.abort()
            self.abort()
            raise
        document.commit()
        return summary

    def summary(self, error: str | None) -> dict:
        episodes = self.alarms.episodes()
        covered = self.alarms.held_s  # the time with fresh inputs
        at_risk = sum(end - start for start, end in episodes)
        zeros = dict.fromkeys(self.names, 0)
        return {
            "bag": self.plan.path,
            "complete": error is None,
            "error": error,
            "duration_s": None if self.first_log_ns is None else 1e-9 * (self.last_log_ns - self.first_log_ns),
            "samples": self.samples,
            **{kind: self._last_counts(getattr(self.last, kind)) if self.last else zeros for kind in ("rejected", "out_of_order", "future", "unset")},
            "resets": self.monitor.resets,
            "assessments": self.assessments,
            "time_at_risk_fraction": at_risk / covered if covered > 0 else None,
            "episodes": [
                {
                    "start_s": start,
                    "end_s": end,
                    "peak_risk": peak_risk,
                    "predicted_mode": mode,
                    "predicted_frequency_hz": frequency_hz,
                    "max_growth_rate_db_s": growth_db_s,
                }
                for (start, end), (peak_risk, (growth_db_s, mode, frequency_hz)) in zip(episodes, self.details)
            ],
            "validation": None if self.observed is None else self._validation(episodes),
        }

    def _last_counts(self, counts: np.ndarray) -> dict[str, int]:
        return dict(zip(self.last.input_names, map(int, counts[-1])))

    def _validation(self, predicted) -> dict:
        observed = self.observed
        record = None if observed.first_s is None else (observed.first_s, observed.last_s)
        return {
            "topic": self.plan.validation[0],
            **self.counts,
            **rates(self.counts),
            **match_episodes(predicted, observed.episodes(), record, DEFAULT_TOLERANCE_S),
            "tolerance_s": DEFAULT_TOLERANCE_S,
        }


class _Counter:
    """Messages read so far, reported to a progress callback as a fraction of ``total``."""

    def __init__(self, progress, total: int):
        self.progress, self.total, self.done = progress, max(total, 1), 0

    def advance(self, count: int) -> None:
        self.done += count
        if self.progress is not None:
            self.progress(self.done / self.total)


def _read_observed(plan: BagPlan, config: ReplayConfig, counter: _Counter) -> tuple[EpisodeTracker, str | None]:
    """First pass: the observed-squeal record as episodes, and the damage that ended it (or None)."""
    topic, type_name, field = plan.validation
    observed, threshold = EpisodeTracker(), config.values["validation.threshold"]
    try:
        for batch in iter_sample_batches(plan.info, {"observed": (topic, type_name, field)}):
            active = batch.value != 0 if type_name == "std_msgs/msg/Bool" else batch.value >= threshold
            observed.add_in_order(sample_stamps_s(batch), active, config.values["monitor.stale_timeout_s"])
            counter.advance(len(batch))
    except BagCorruptError as error:
        return observed, str(error)
    return observed, None


def replay_bag(plan: BagPlan, config: ReplayConfig, folder: Path, progress=None) -> dict:
    """Replay one planned bag into ``folder``; its summary (``complete`` false when the bag was damaged).

    ``progress(fraction)``, when given, is called as messages are read (e.g. a ProgressBar).
    """
    info = plan.info
    topics = [*(plan.selections or {}).values(), *([plan.validation] if plan.validation else [])]
    counter = _Counter(progress, sum(info.topics[topic].message_count for topic, *_ in topics) if info else 0)
    observed, error = None, plan.problem
    if plan.validation and info:
        observed, error = _read_observed(plan, config, counter)
    replay = _Replay(plan, config, folder, observed)
    if info is not None:
        try:
            for batch in iter_sample_batches(info, plan.selections):
                replay.feed(batch)
                counter.advance(len(batch))
        except BagCorruptError as damage:
            error = error or str(damage)
        except BaseException:
            replay.abort()
            raise
    return replay.finish(error)


# -- command line -------------------------------------------------------------------------


def configure_replay_parser(parser) -> None:
    """Arguments of ``squeal-ros replay`` on an argparse parser (sets ``handler``)."""
    parser.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 MCAP directory or .mcap file")
    parser.add_argument("--params-file", metavar="FILE", help="ROS parameter YAML of the node (inputs, validation, ...)")
    parser.add_argument("--output-dir", metavar="DIR", default=".", help="folder for <bag>.results.mcap/.assessments.csv/.summary.json (default: .)")
    parser.add_argument("--json", action="store_true", help="print each bag's summary as one JSON line on stdout")
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no per-bag line")
    parser.set_defaults(handler=run_replay_cli)


def add_replay_command(subparsers) -> None:
    """Add ``replay`` to the CLI's subparsers (``parser.add_subparsers(parser_class=_Parser)``)."""
    configure_replay_parser(subparsers.add_parser("replay", help="replay recorded bags through the monitor, results as files"))


def run_replay_cli(args) -> int:
    """``squeal-ros replay``: 0 when every bag was complete, 3 when one was damaged; UsageError otherwise."""
    config = load_config(args.params_file)
    folder, plans = plan_bags(args.bags, config, args.output_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"--output-dir {args.output_dir}: {error.strerror}") from None
    if not os.access(folder, os.W_OK):
        raise UsageError(f"--output-dir {args.output_dir}: not writable")
    incomplete = 0
    for plan in plans:
        bar = ProgressBar(f"replaying {plan.name}", enabled=not args.quiet)
        try:
            summary = replay_bag(plan, config, folder, bar)
        finally:
            bar.close()
        if args.json:
            print(json.dumps(summary, allow_nan=False), flush=True)
        elif not args.quiet:
            risk = summary["time_at_risk_fraction"]
            print(
                f"{plan.path}: {summary['assessments']} assessments, {len(summary['episodes'])} episodes, "
                f"{'no' if risk is None else f'{risk:.1%}'} time at risk -> {plan.output(folder, '.*')}",
                flush=True,
            )
        if not summary["complete"]:
            incomplete += 1
            print(f"squeal-ros: warning: {plan.path} is incomplete: {summary['error']}", file=sys.stderr)
    return EXIT_INCOMPLETE if incomplete else 0
