"""``squeal-ros replay``: recorded bags through the node's squeal monitor, results as files.

Each bag is streamed through :class:`~squeal_ros.monitor.Monitor` exactly as the node would see it
under ``ros2 bag play --clock``, so the assessments are the node's; they are streamed out as a
results bag, a CSV table and a JSON summary, each written atomically. The README's "Offline replay"
section states the rules (inputs and topic matching, outputs, episodes, validation, damage and exit
codes); its "Acoustic validation" section those of the audio (``validation.audio.topic`` in the bag
or ``--audio FILE.wav`` beside it, :mod:`.audio_input`), whose heard squeal gives
``validation.acoustic``.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import parameters as params
from ..acoustic import DetectorSettings, SquealDetector
from ..bag import (
    NO_STAMP,
    BagCorruptError,
    BagEmptyError,
    BagError,
    BagInfo,
    ResultsWriter,
    SampleBatch,
    iter_sample_batches,
    open_bag,
    validate_field_path,
)
from ..bag.atomic import AtomicFile
from ..bag.audio import AUDIO_MESSAGE_TYPES
from ..bag.messages import normalize_type
from ..bag.writer import PayloadChoices, TailPayloads, fixed_payloads
from ..model.wheel import ModalBasis
from ..monitor import Assessment, AssessmentColumns, Monitor, Status
from ..monitor.monitor import STATIONARY
from ..monitor.outputs import (
    DIAGNOSTICS_TOPIC,
    INPUT_TYPES,
    OUTPUT_TYPES,
    diagnostic_status,
    growth_rates_layout,
    output_columns,
)
from ..progress import ProgressBar
from ..usage import EXIT_INCOMPLETE, UsageError
from ..wheel_file import WheelFileError
from .audio_input import HeardSqueal, listen_bag, listen_wav, read_wav, wav_start_s
from .table_format import Column, boolean, category, format_rows, integer, nanoseconds, real
from .validation import (
    DEFAULT_TOLERANCE_S,
    EpisodeTracker,
    confusion_counts,
    match_acoustic,
    match_episodes,
    rates,
)

__all__ = [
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
    "skip_own_outputs",
    "run_replay_cli",
]

VALIDATION_TYPES = ("std_msgs/msg/Bool", "std_msgs/msg/Float64", "std_msgs/msg/Float32")
NODE_NAME = "/squeal_monitor"  # fully qualified name of the node in the root namespace
OUTPUT_SUFFIXES = RESULTS, TABLE, SUMMARY = (".results.mcap", ".assessments.csv", ".summary.json")
_ALARM = (Status.WARN, Status.ERROR)
_ROWS_PER_FORMAT = 1 << 14  # CSV rows formatted per call


def diagnostic_array(
    assessment: Assessment, stamp_ns: int, hardware_id: str, node_name: str = NODE_NAME
) -> dict:
    """The node's /diagnostics message (DiagnosticArray fields)
    for ``assessment`` at ``stamp_ns`` (ns)."""
    return {
        "header": {"stamp": stamp_ns, "frame_id": ""},
        "status": [diagnostic_status(assessment, node_name, hardware_id)],
    }


# -- configuration and bags ---------------------------------------------------------------


@dataclass(frozen=True)
class ReplayConfig:
    """Parameters (every one, by name), the wheel and the inputs in use."""

    values: dict
    wheel: ModalBasis
    inputs: tuple[str, ...]


def load_config(params_file: str | None) -> ReplayConfig:
    """The node's configuration from a parameter file (defaults without one);
    UsageError when invalid."""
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
    if values["validation.audio.topic"]:
        _check_type("validation.audio.type", values["validation.audio.type"], AUDIO_MESSAGE_TYPES)
        try:
            SquealDetector(DetectorSettings.from_parameters(values))
        except ValueError as error:
            raise UsageError(f"validation.audio: {error}") from None
    return ReplayConfig(values, monitor.wheel, monitor.inputs)


def _check_type(parameter: str, type_name: str, supported: Sequence[str]) -> None:
    try:
        known = normalize_type(type_name) in supported
    except ValueError:
        known = False
    if not known:
        raise UsageError(
            f"{parameter} = {type_name!r} is not supported; use one of {', '.join(supported)}"
        )


def _check_field(parameter: str, type_name: str, field: str) -> None:
    try:
        validate_field_path(normalize_type(type_name), field)
    except ValueError as error:
        raise UsageError(f"{parameter}: {error}") from None


def match_topic(wanted: str, topics: Iterable[str]) -> str | None:
    """The bag topic a parameter's topic names, None when there is none;
    LookupError when several fit.

    ``/x`` must be in the bag as given; ``x`` matches ``/x``, else the one topic ending in ``/x``.
    A bag topic recorded without its leading slash (``x``, as some rosbag2 bags hold them)
    counts as ``/x``.
    """
    absolute = {topic if topic.startswith("/") else "/" + topic: topic for topic in topics}
    if wanted.startswith("/"):
        return absolute.get(wanted)
    if "/" + wanted in absolute:
        return absolute["/" + wanted]
    candidates = [topic for name, topic in absolute.items() if name.endswith("/" + wanted)]
    if len(candidates) > 1:
        raise LookupError(
            f"topic {wanted!r} matches several topics: {', '.join(candidates)}; give the full name"
        )
    return candidates[0] if candidates else None


@dataclass(frozen=True)
class BagPlan:
    """One bag, checked: where its outputs go and the selections to read
    (None when nothing is readable)."""

    path: str  # as given
    name: str
    info: BagInfo | None
    selections: dict[str, tuple[str, str, str]] | None  # input -> (bag topic, type, field)
    validation: tuple[str, str, str] | None
    problem: str | None  # damage known before reading (the bag is then incomplete)
    audio: str | None = None  # the bag's audio topic (validation.audio.topic), None without one
    wav: tuple[str, float] | None = (
        None  # a WAV file beside the bag and the time of its first sample (s)
    )

    def output(self, output_dir: Path, suffix: str) -> Path:
        return output_dir / f"{self.name}{suffix}"


def bag_name(path: Path) -> str:
    resolved = path.resolve()
    return (
        resolved.name
        if resolved.is_dir()
        else (resolved.stem if resolved.suffix == ".mcap" else resolved.name)
    )


def _selection(
    info: BagInfo, label: str, prefix: str, values: dict, required: bool = True
) -> tuple[str, str, str] | None:
    """(bag topic, type, field) of ``prefix``.topic/type/field;
    None when absent and not required, else UsageError."""
    wanted, type_name = values[f"{prefix}.topic"], normalize_type(values[f"{prefix}.type"])
    try:
        topic = match_topic(wanted, info.topics)
    except LookupError as error:
        raise UsageError(f"{info.path}: {label}: {error}") from None
    if topic is None:
        if not required:
            return None
        expected = wanted if wanted.startswith("/") else f"/{wanted} or .../{wanted}"
        raise UsageError(
            f"{info.path}: {label}: no topic {expected} ({type_name}); "
            f"the bag has: {info.describe_topics()}"
        )
    found = info.topics[topic].type
    if found != type_name:
        raise UsageError(
            f"{info.path}: {label}: topic {topic} has type {found or '(none)'} in the bag, "
            f"not {type_name} ({prefix}.type)"
        )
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
        selections = {
            input_: _selection(info, f"input {input_!r}", f"inputs.{input_}", values)
            for input_ in config.inputs
        }
        validation = (
            _selection(info, "validation", "validation", values, required=False)
            if values["validation.topic"]
            else None
        )
        audio = _audio_topic(info, values)
    except UsageError as error:
        if info.problem is None:
            raise
        return BagPlan(
            path, name, None, None, None, f"{error}; the bag is damaged: {info.problem}"
        )
    return BagPlan(path, name, info, selections, validation, info.problem, audio)


def _audio_topic(info: BagInfo, values: dict) -> str | None:
    """The bag topic of ``validation.audio.topic``
    (None when unset or absent; UsageError when of another type)."""
    if not values["validation.audio.topic"]:
        return None
    try:
        topic = match_topic(values["validation.audio.topic"], info.topics)
    except LookupError as error:
        raise UsageError(f"{info.path}: audio: {error}") from None
    wanted = normalize_type(values["validation.audio.type"])
    if topic is not None and info.topics[topic].type != wanted:
        raise UsageError(
            f"{info.path}: audio: topic {topic} has type {info.topics[topic].type} in the bag, "
            f"not {wanted} (validation.audio.type)"
        )
    return topic


def _bag_directory(path: Path) -> Path | None:
    """The rosbag2 directory an input is or lies in (None for a bare .mcap elsewhere)."""
    resolved = path.resolve()
    if resolved.is_dir():
        return resolved
    return resolved.parent if (resolved.parent / "metadata.yaml").exists() else None


def plan_bags(
    paths: Sequence[str], config: ReplayConfig, output_dir: str | os.PathLike
) -> tuple[Path, list[BagPlan]]:
    """Check every bag and the output paths before anything is replayed;
    (output folder, plans) or UsageError."""
    folder = Path(output_dir).resolve()
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--output-dir {output_dir}: not a directory")
    plans = [_plan(path, config) for path in paths]
    inputs = {Path(path).resolve() for path in paths}
    inputs |= {Path(file).resolve() for plan in plans if plan.info for file in plan.info.files}
    owners: dict[Path, str] = {}
    for plan in plans:
        bag_directory = _bag_directory(Path(plan.path))
        if bag_directory is not None and (
            folder == bag_directory or bag_directory in folder.parents
        ):
            raise UsageError(
                f"--output-dir {folder} is inside the input bag {bag_directory}; write elsewhere"
            )
        for suffix in OUTPUT_SUFFIXES:
            target = plan.output(folder, suffix).resolve()
            if target in inputs:
                raise UsageError(f"output {target} of bag {plan.path} would overwrite an input")
            if target in owners:
                raise UsageError(
                    f"bags {owners[target]} and {plan.path} would both write {target}"
                )
            owners[target] = plan.path
    return folder, plans


# -- replay of one bag --------------------------------------------------------------------


def sample_stamps_s(batch: SampleBatch) -> np.ndarray:
    """Sample stamps in s: header.stamp as the node takes it (sec + 1e-9 nanosec)
    for stamped types, else the log time."""
    seconds, nanoseconds = np.divmod(batch.stamp_ns, 1_000_000_000)
    header = seconds.astype(np.float64) + 1e-9 * nanoseconds.astype(np.float64)
    return np.where(
        batch.stamp_ns != NO_STAMP, header, 1e-9 * batch.log_time_ns.astype(np.float64)
    )


def _stamps_ns(
    batch: SampleBatch, stamps_s: np.ndarray, columns: AssessmentColumns, held: tuple[float, int]
):
    """The assessments' stamps in integer ns, and the clock to hold for the next batch (s, ns).

    The monitor's clock is the latest stamp so far (``held`` before the batch) or, after a
    reset, the stamp of the sample that brought the assessment; either is written from that
    sample's own ns (header.stamp or log time). A clock that is neither is rounded to the ns.
    """
    ns = np.concatenate(
        [[held[1]], np.where(batch.stamp_ns != NO_STAMP, batch.stamp_ns, batch.log_time_ns)]
    )
    seconds = np.concatenate([[held[0]], stamps_s])
    latest = np.maximum.accumulate(
        np.where(ns == np.maximum.accumulate(ns), np.arange(ns.size), 0)
    )
    row = columns.trigger + 1
    clock, own = latest[row], row
    stamp_ns = np.where(
        seconds[clock] == columns.stamp_s,
        ns[clock],
        np.where(
            seconds[own] == columns.stamp_s,
            ns[own],
            np.rint(np.nan_to_num(columns.stamp_s) * 1e9).astype(np.int64),
        ),
    )
    return stamp_ns, (float(seconds[latest[-1]]), int(ns[latest[-1]]))


def table_columns(columns: AssessmentColumns, log_ns: np.ndarray, stamp_ns: np.ndarray) -> list:
    """The CSV columns of assessments in the order of the header: log_time_ns, then
    :meth:`Assessment.flat` with the stamps written from their integer nanoseconds ``stamp_ns``."""
    c = columns
    table = [
        integer(log_ns),
        nanoseconds(stamp_ns),
        category(c.status, [status.name for status in Status]),
    ]
    table += [
        real(c.inputs[name])
        for name in ("alpha", "speed", "load", "lateral_offset", "mu_s", "gamma")
    ]
    table += [
        boolean((c.condition == STATIONARY).astype(np.int8)),
        real(c.alpha_c_rad),
        real(c.margin_rad),
        boolean(c.unstable),
        real(c.risk),
        integer(np.full(len(c), c.risk_samples)),
        category(c.predicted_index, c.mode_names),
        real(c.predicted_frequency_hz),
        real(c.max_growth_rate_db_s),
    ]
    table += [real(c.growth_rate_db_s[:, mode]) for mode in range(len(c.mode_names))]
    table += [
        integer(counts[:, k])
        for counts in (c.rejected, c.out_of_order, c.future, c.unset)
        for k in range(len(c.input_names))
    ]
    table.append(integer(c.resets))
    return table


class _Replay:
    """The state of one bag's replay: monitor, output files, episodes and validation counts."""

    def __init__(
        self,
        plan: BagPlan,
        config: ReplayConfig,
        folder: Path,
        observed: EpisodeTracker | None,
        heard: HeardSqueal | None = None,
    ):
        values = config.values
        self.plan, self.folder, self.observed, self.heard, self.wheel = (
            plan,
            folder,
            observed,
            heard,
            config.wheel,
        )
        self.monitor = Monitor(values, config.wheel)
        self.hardware_id = values["wheel_id"]
        self.names = tuple(plan.selections or config.inputs)
        self.scales = np.array(
            [values[f"inputs.{name}.scale"] for name in self.names], dtype=float
        )
        self.period_ns = max(1, round(values["diagnostics.period_s"] * 1e9))
        # after this long without a message (ns) every input is stale:
        # ticks stop until the next message
        self.quiet_ns = (
            round((values["monitor.max_future_s"] + values["monitor.stale_timeout_s"]) * 1e9)
            + self.period_ns
        )
        self.next_tick_ns: int | None = None
        self.samples = dict.fromkeys(self.names, 0)
        self.first_log_ns: int | None = None
        self.clock = (np.nan, np.iinfo(np.int64).min)  # the latest sample stamp so far: s, ns
        self.last_log_ns: int | None = None
        self.assessments = 0
        self.last: AssessmentColumns | None = None
        self.pending: list[list[Column]] = []  # CSV columns not yet formatted
        self.pending_rows = 0
        self.mode_labels = PayloadChoices(
            "std_msgs/msg/String", ("", *config.wheel.names)
        )  # "" when stable
        self.rates = TailPayloads(
            "std_msgs/msg/Float64MultiArray",
            {"layout": growth_rates_layout(config.wheel.names), "data": [0.0] * config.wheel.size},
            8 * config.wheel.size,
        )
        self.alarms = EpisodeTracker()
        # per episode: [peak risk, (max growth dB/s, mode, frequency Hz) at the largest growth]
        self.details: list[list] = []
        self.counts = dict.fromkeys(("tp", "fp", "fn", "tn"), 0)
        self.results, self.table = ResultsWriter(plan.output(folder, RESULTS)), None
        try:
            self.table = AtomicFile(plan.output(folder, TABLE), "assessment table", binary=True)
            for topic, type_name in OUTPUT_TYPES.items():
                self.results.add_topic("/" + topic, type_name)
            self.results.add_topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray")
            self.table.write(
                (",".join(["log_time_ns", *self.monitor.current(0.0).flat()]) + "\n").encode()
            )
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        self.results.abort()
        if self.table is not None:
            self.table.abort()

    def feed(self, batch: SampleBatch) -> None:
        """Take one batch of input samples (log-time order);
        diagnostics at every tick they pass."""
        log_ns = batch.log_time_ns
        for index, count in enumerate(
            np.bincount(batch.input_index, minlength=len(self.names)).tolist()
        ):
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
            if (
                self.next_tick_ns > quiet_since_ns + self.quiet_ns
            ):  # in a gap, every input stale since a period:
                self.next_tick_ns += (
                    (int(log_ns[cut]) - self.next_tick_ns) // self.period_ns * self.period_ns
                )  # the tick before the next message
            ticks.append((cut, self.next_tick_ns))
            self.next_tick_ns += self.period_ns
        columns, states = self.monitor.process_arrays(
            stamps,
            batch.input_index,
            values,
            [(cut, 1e-9 * tick) for cut, tick in ticks],
            reference_s=1e-9 * log_ns.astype(np.float64),
        )
        assessed = log_ns[columns.trigger]
        self._publish(
            columns,
            assessed,
            [
                (int(np.searchsorted(columns.trigger, cut)), tick, state)
                for (cut, tick), state in zip(ticks, states)
            ],
        )
        stamp_ns, self.clock = _stamps_ns(batch, stamps, columns, self.clock)
        if len(columns):
            self._record(columns, assessed, stamp_ns)

    def _diagnostics(self, now_ns: int, assessment: Assessment) -> None:
        """The /diagnostics message of one tick (log time)."""
        self.results.write(
            DIAGNOSTICS_TOPIC, now_ns, diagnostic_array(assessment, now_ns, self.hardware_id)
        )

    def _record(
        self, columns: AssessmentColumns, log_ns: np.ndarray, stamp_ns: np.ndarray
    ) -> None:
        self._tabulate(table_columns(columns, log_ns, stamp_ns))
        alarm = ~np.isnan(columns.risk) & np.isin(columns.status, _ALARM)
        fresh_until = (
            columns.stamp_s + columns.stale_timeout_s - columns.age_s.max(axis=1)
        )  # when the inputs go stale
        episodes = self.alarms.add(columns.stamp_s, alarm, fresh_until)
        self._note(columns, episodes)
        if self.observed is not None:
            for key, count in confusion_counts(
                alarm, self.observed.state_at(columns.stamp_s)
            ).items():
                self.counts[key] += count
        self.assessments += len(columns)
        self.last = columns

    def _tabulate(self, table: list[Column] | None = None) -> None:
        """CSV rows, formatted a few thousand at a time
        (the formatting costs per call as well as per row)."""
        if table is not None:
            self.pending.append(table)
            self.pending_rows += len(table[0])
        if self.pending and (table is None or self.pending_rows >= _ROWS_PER_FORMAT):
            joined = [
                Column(
                    first.kind,
                    np.concatenate([part[k].values for part in self.pending]),
                    first.name,
                    **first.options,
                )
                for k, first in enumerate(self.pending[0])
            ]
            self.table.write(format_rows(joined))
            self.pending, self.pending_rows = [], 0

    def _publish(self, columns: AssessmentColumns, log_ns: np.ndarray, ticks) -> None:
        """The node's output topics (the rules of output_columns) in bulk and in publishing order,
        and /diagnostics at each tick ``(assessments before it, tick ns, assessment then)``."""
        messages = []
        for topic, (published, contents) in output_columns(columns).items():
            lengths = None
            if topic == "squeal/predicted_mode":
                payloads, lengths = self.mode_labels.pick(contents + 1)
            elif topic == "squeal/growth_rates":
                payloads = self.rates(np.ascontiguousarray(contents, dtype="<f8").view(np.uint8))
            else:
                payloads = fixed_payloads("std_msgs/msg/Float64", contents)
            messages.append(("/" + topic, published, payloads, lengths))
        diagnostics = [
            (
                stop,
                DIAGNOSTICS_TOPIC,
                tick_ns,
                diagnostic_array(assessment, tick_ns, self.hardware_id),
            )
            for stop, tick_ns, assessment in ticks
        ]  # as _diagnostics writes them, in one call with the rows
        self.results.write_rows(log_ns, messages, diagnostics)

    def _note(self, columns: AssessmentColumns, episodes: np.ndarray) -> None:
        """Fold the assessments of each episode into its peak risk
        and the prediction at its largest growth rate."""
        growth = columns.max_growth_rate_db_s
        for episode in np.unique(episodes[episodes >= 0]).tolist():
            rows = np.flatnonzero(episodes == episode)
            top = rows[np.argmax(growth[rows])]
            index = int(columns.predicted_index[top])
            peak = (
                float(growth[top]),
                columns.mode_names[index] if index >= 0 else None,
                None if index < 0 else float(columns.predicted_frequency_hz[top]),
            )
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
        document = AtomicFile(self.plan.output(self.folder, SUMMARY), "summary")
        try:
            self._tabulate()
            document.write(json.dumps(summary, indent=2, allow_nan=False) + "\n")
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
        rows = [
            {
                "start_s": start,
                "end_s": end,
                "peak_risk": peak_risk,
                "predicted_mode": mode,
                "predicted_frequency_hz": frequency_hz,
                "max_growth_rate_db_s": growth_db_s,
            }
            for (start, end), (peak_risk, (growth_db_s, mode, frequency_hz)) in zip(
                episodes, self.details
            )
        ]
        return {
            "bag": self.plan.path,
            "complete": error is None,
            "error": error,
            "duration_s": None
            if self.first_log_ns is None
            else (self.last_log_ns - self.first_log_ns) / 1e9,  # 16.74, not 16.740000000000002
            "samples": self.samples,
            **{
                kind: self._last_counts(getattr(self.last, kind)) if self.last else zeros
                for kind in ("rejected", "out_of_order", "future", "unset")
            },
            "resets": self.monitor.resets,
            "assessments": self.assessments,
            "time_at_risk_fraction": at_risk / covered if covered > 0 else None,
            "episodes": rows,
            "validation": None if self.observed is None else self._validation(episodes, rows),
        }

    def _last_counts(self, counts: np.ndarray) -> dict[str, int]:
        return dict(zip(self.last.input_names, map(int, counts[-1])))

    def _validation(self, predicted, rows: list[dict]) -> dict:
        observed = self.observed
        record = None if observed.first_s is None else (observed.first_s, observed.last_s)
        return {
            "topic": self.plan.validation[0] if self.plan.validation else self.heard.source,
            "reference": "topic" if self.plan.validation else "audio",
            **self.counts,
            **rates(self.counts),
            **match_episodes(predicted, observed.episodes(), record, DEFAULT_TOLERANCE_S),
            "tolerance_s": DEFAULT_TOLERANCE_S,
            "acoustic": None if self.heard is None else self._acoustic(rows),
        }

    def _acoustic(self, rows: list[dict]) -> dict:
        """``validation.acoustic``: mode and frequency against the heard squeal,
        and the audio's account."""
        heard = self.heard
        return {
            **match_acoustic(
                rows,
                [e.to_dict() for e in heard.episodes],
                heard.record(),
                self.wheel.names,
                self.wheel.natural_frequency_hz,
                DEFAULT_TOLERANCE_S,
            ),
            "audio": heard.summary(),
        }


class _Counter:
    """Messages read so far, reported to a progress callback as a fraction of ``total``."""

    def __init__(self, progress, total: int):
        self.progress, self.total, self.done = progress, max(total, 1), 0

    def advance(self, count: int) -> None:
        self.done += count
        if self.progress is not None:
            self.progress(self.done / self.total)


def _read_observed(
    plan: BagPlan, config: ReplayConfig, counter: _Counter
) -> tuple[EpisodeTracker, str | None]:
    """First pass: the observed-squeal record as episodes,
    and the damage that ended it (or None)."""
    topic, type_name, field = plan.validation
    observed, threshold = EpisodeTracker(), config.values["validation.threshold"]
    try:
        for batch in iter_sample_batches(plan.info, {"observed": (topic, type_name, field)}):
            active = (
                batch.value != 0 if type_name == "std_msgs/msg/Bool" else batch.value >= threshold
            )
            observed.add_in_order(
                sample_stamps_s(batch), active, config.values["monitor.stale_timeout_s"]
            )
            counter.advance(len(batch))
    except BagCorruptError as error:
        return observed, str(error)
    return observed, None


def heard_squeal(plan: BagPlan, config: ReplayConfig) -> HeardSqueal | None:
    """The squeal heard in the bag's audio topic or the WAV file beside it (the WAV wins),
    None without audio."""
    if plan.wav is not None:
        return listen_wav(*plan.wav, config.values)
    if plan.audio is not None and plan.info is not None:
        return listen_bag(plan.info, plan.audio, config.values)
    return None


def replay_bag(plan: BagPlan, config: ReplayConfig, folder: Path, progress=None) -> dict:
    """Replay one planned bag into ``folder``;
    its summary (``complete`` false when the bag was damaged).

    ``progress(fraction)``, when given, is called as messages are read (e.g. a ProgressBar).
    """
    info = plan.info
    topics = [*(plan.selections or {}).values(), *([plan.validation] if plan.validation else [])]
    counter = _Counter(
        progress, sum(info.topics[topic].message_count for topic, *_ in topics) if info else 0
    )
    observed, error = None, plan.problem
    if plan.validation and info:
        observed, error = _read_observed(plan, config, counter)
    heard = heard_squeal(plan, config)
    if heard is not None:
        error = error or heard.error
        observed = observed or heard.track()
    replay = _Replay(plan, config, folder, observed, heard)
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
    parser.add_argument(
        "bags", nargs="+", metavar="BAG", help="rosbag2 MCAP directory or .mcap file"
    )
    parser.add_argument(
        "--params-file",
        metavar="FILE",
        help="ROS parameter YAML of the node (inputs, validation, ...)",
    )
    parser.add_argument(
        "--output-dir",
        metavar="DIR",
        default=".",
        help="folder for <bag>.results.mcap/.assessments.csv/.summary.json (default: .)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print each bag's summary as one JSON line on stdout"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no per-bag line")
    parser.add_argument(
        "--audio",
        metavar="FILE.wav",
        help="microphone recording beside the (one) bag: "
        "squeal heard in it validates the prediction",
    )
    start = parser.add_mutually_exclusive_group()
    start.add_argument(
        "--audio-start",
        metavar="ISO8601",
        help="UTC time of the WAV's first sample (e.g. 2026-06-01T08:00:00Z)",
    )
    start.add_argument(
        "--audio-offset",
        type=float,
        metavar="S",
        help="the WAV's first sample this many s after the bag's first message (default 0)",
    )
    parser.add_argument(
        "--plot",
        metavar="FILE.png",
        help="spectrogram of the audio with the detections, the predicted frequency and the risk "
        "(one bag; needs matplotlib)",
    )
    parser.set_defaults(handler=run_replay_cli)


def add_replay_command(subparsers) -> None:
    """Add ``replay`` to the CLI's subparsers (``parser.add_subparsers(parser_class=_Parser)``)."""
    configure_replay_parser(
        subparsers.add_parser(
            "replay", help="replay recorded bags through the monitor, results as files"
        )
    )


def summary_line(summary: dict) -> str:
    """One line of a bag's summary:
    assessments, episodes and their mode, time at risk, validation."""
    risk, episodes = summary["time_at_risk_fraction"], summary["episodes"]
    line = f"{summary['assessments']} assessments, {len(episodes)} episodes"
    if episodes:
        loudest = max(episodes, key=lambda episode: episode["max_growth_rate_db_s"])
        line += (
            f" (mode {loudest['predicted_mode']} at {loudest['predicted_frequency_hz']:.0f} Hz)"
        )
    line += f", {'no' if risk is None else f'{risk:.1%}'} time at risk"
    check = summary["validation"]
    if check is None:
        return line + ", no observed squeal to validate against"
    lead, f1 = check["median_onset_lead_s"], check["f1"]
    return (
        line
        + (
            f"; against {check['topic']}: "
            f"{check['hits']} of {check['observed_episodes']} squeals predicted, "
            f"{check['misses']} missed, {check['false_alarms']} false alarms, "
            f"F1 {'n/a' if f1 is None else f'{f1:.2f}'}"
        )
        + ("" if lead is None else f", onset lead {lead:.2f} s (median)")
    )


def _with_wav(plans: list[BagPlan], config: ReplayConfig, args) -> list[BagPlan]:
    """The plans with ``--audio`` attached (one bag only),
    the WAV checked before anything is replayed."""
    if args.audio is None:
        if args.audio_start is not None or args.audio_offset is not None:
            raise UsageError("--audio-start and --audio-offset need --audio FILE.wav")
        return plans
    if len(plans) != 1:
        raise UsageError(f"--audio goes with one bag; {len(plans)} were given")
    (plan,) = plans
    try:
        rate, _samples = read_wav(args.audio)
        SquealDetector(DetectorSettings.from_parameters(config.values, sample_rate_hz=rate))
        start_s = wav_start_s(
            args.audio_start, args.audio_offset, plan.info.start_ns if plan.info else None
        )
    except ValueError as error:
        raise UsageError(f"--audio {args.audio}: {error}") from None
    return [replace(plan, wav=(args.audio, start_s))]


def skip_own_outputs(paths: Sequence[str]) -> list[str]:
    """``paths`` without our own results bags (``*.results.mcap``),
    with one line on stderr naming those skipped."""
    ours = [path for path in map(str, paths) if path.endswith(RESULTS)]
    bags = [path for path in map(str, paths) if not path.endswith(RESULTS)]
    if not bags:
        raise UsageError(
            f"no bag to replay: every BAG given is a results bag of an earlier replay (*{RESULTS})"
        )
    if ours:
        print(
            f"squeal-ros: skipping {len(ours)} results {'bag' if len(ours) == 1 else 'bags'} "
            f"of an earlier replay (*{RESULTS}): {', '.join(ours)}",
            file=sys.stderr,
        )
    return bags


def run_replay_cli(args) -> int:
    """``squeal-ros replay``: 0 when every bag was complete, 3 when one was damaged;
    UsageError otherwise.

    Our own ``*.results.mcap`` among the BAGs (``replay *.mcap`` run again) are skipped,
    saying so once.
    """
    bags = skip_own_outputs(args.bags)
    config = load_config(args.params_file)
    folder, plans = plan_bags(bags, config, args.output_dir)
    plans = _with_wav(plans, config, args)
    if args.plot and len(plans) != 1:
        raise UsageError(f"--plot draws one bag; {len(plans)} were given")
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
            print(
                f"{plan.path}: {summary_line(summary)} -> {plan.output(folder, '.*')}", flush=True
            )
        if args.plot:
            from .replay_plot import plot_replay_bag

            plot_replay_bag(plan, config, folder, args.plot)
        if not summary["complete"]:
            incomplete += 1
            print(
                f"squeal-ros: warning: {plan.path} is incomplete: {summary['error']}",
                file=sys.stderr,
            )
    return EXIT_INCOMPLETE if incomplete else 0
