"""The squeal monitor: timestamped input samples in, squeal assessments out (no ROS).

One :class:`Monitor` serves the ``squeal_monitor`` node (one sample per message, through
:meth:`Monitor.update`) and the offline replay (whole streams as arrays, through
:meth:`Monitor.process_arrays`, which gives :class:`AssessmentColumns`). Each sample comes
with its reference time, when it arrived (the node clock; the log time offline). The nominal
analysis and the status rules have one implementation; the ingest, the snapshot, the risk and
alpha_c have an array form and, for the live path's speed (issue 11: a single-sample
assessment within 150 µs median), a scalar one in :meth:`Monitor.update`: the same
operations on floats, tested equal bit for bit. Every step gives a point's result from that
point alone, so identical samples give identical assessments, bit for bit, however they are
batched:

1. ingest: judge the stamp against the reference time (unset, non-finite or further ahead
   than ``monitor.max_future_s``: rejected), reset everything held when time goes back by
   more than ``monitor.time_jump_tolerance_s``, validate the value, keep the last good
   value per input, advance the monitor clock (the latest in-order stamp, s) and apply
   the rate limit; rejected and out-of-order samples bring no assessment;
2. snapshot: the inputs at that instant, and whether they are stale, the wheel is
   stationary or the operating point is outside the model;
3. model: the nominal analysis (``analysis.method``; coupled eigenvalues from the root-locus
   table, the "interpolated" solver of :func:`~squeal_ros.model.stability.analyse_batch`)
   and the risk, the share of the fixed (mu_s, gamma) draws for which at least one mode
   is unstable (``risk.method``);
4. status: OK / WARN / ERROR from the risk with hysteresis; at once STALE (stale inputs),
   OK (stationary) or ERROR (outside the model).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..model.creep import critical_creepage
from ..model.stability import analyse_batch, analyse_point, tabulate
from ..model.unstable_share import point_unstable_share, unstable_share
from ..model.wheel import ModalBasis
from ..parameters import (
    INPUTS,
    ParameterError,
    check_consistency,
    contact_law,
    defaults,
    spec,
    validate,
)
from ..wheel_file import load_wheel
from .friction_draws import FrictionDraws, unit_sobol
from .inputs import FUTURE, OUT_OF_ORDER, REJECTED, UNSET, InputChannels, as_float
from .status import Status, StatusLatch, Thresholds

__all__ = ["Assessment", "AssessmentColumns", "Monitor", "Sample"]

# Parameters giving the optional inputs when they have no topic.
_FALLBACK = {
    "lateral_offset": "operating.lateral_offset_m",
    "mu_s": "friction.mu_s",
    "gamma": "friction.gamma_s_per_m",
}
# The model divides by V_x: speeds below this (m/s) always count as stationary.
_MIN_MODEL_SPEED_M_S = 1e-3
# Risk draws per analyse_batch call for risk.method "coupled" (bounds memory).
_ROWS_PER_BATCH = 1 << 16
# Assessments per model call in process_arrays (bounds memory).
_POINTS_PER_CALL = 4096
# The solver of the nominal coupled analysis (analyse_batch), in update and process_arrays alike.
_NOMINAL_SOLVER = "interpolated"
# The inputs of an operating point, in the order of analyse_batch.
_MODEL_INPUTS = ("alpha", "speed", "load", "mu_s", "gamma", "lateral_offset")


@dataclass(frozen=True)
class Sample:
    """One timestamped value of one input (``name`` in INPUTS; value in SI units, stamp in s)."""

    stamp_s: float
    name: str
    value: float


@dataclass(frozen=True)
class Assessment:
    """Squeal assessment of one wheel at ``stamp_s`` (SI units; growth rates in dB/s).

    Inputs are the values used (the last good samples, or the parameter values of
    optional inputs without a topic); None where there is none yet. Results are None
    where they were not computed: no risk when STALE or outside the model, no analysis
    when stationary. ``margin_rad`` is |alpha| - alpha_c; ``unstable`` is the nominal
    result; ``risk`` the share of the ``risk_samples`` (mu_s, gamma) draws with an
    unstable mode (with no draws: 1.0 or 0.0 from the nominal result). The ``message`` of
    an assessment the model made is written from its other fields when first read (issue 11:
    a single-sample assessment within 150 µs median); equality, repr, pickling and copies are
    those of the dataclass.
    """

    stamp_s: float
    status: Status
    message: str
    alpha_rad: float | None
    speed_m_s: float | None
    load_n: float | None
    lateral_offset_m: float | None
    mu_s: float | None
    gamma_s_per_m: float | None
    stationary: bool
    alpha_c_rad: float | None
    margin_rad: float | None
    unstable: bool | None
    risk: float | None
    risk_samples: int
    predicted_mode: str | None
    predicted_frequency_hz: float | None
    max_growth_rate_db_s: float | None
    mode_names: tuple[str, ...]
    growth_rate_db_s: tuple[float, ...] | None
    # samples with an invalid stamp (non-finite, unset, future) or value, per input
    rejected: dict[str, int]
    out_of_order: dict[str, int]  # samples older than the previous one, per input
    # of the rejected: stamped more than monitor.max_future_s after their reference time
    future: dict[str, int]
    unset: dict[str, int]  # of the rejected: stamp 0 (unset header.stamp)
    # times time went back by more than monitor.time_jump_tolerance_s so far (each a reset)
    resets: int

    @classmethod
    def _from_fields(cls, values: dict[str, Any]) -> Assessment:
        """The assessment of ``values`` (taken, not copied), every field's value by name in
        declaration order (but ``message``, when the model made it: then written when first
        read), the same as ``Assessment(**values)`` without the generated ``__init__``'s frozen
        setattr per field (10 µs; issue 11)."""
        assessment = object.__new__(cls)
        object.__setattr__(assessment, "__dict__", values)
        return assessment

    def __getattr__(self, name: str):
        """The ``message`` of an assessment the model made, written when first read (the only
        attribute not always in ``__dict__``)."""
        if name != "message":
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        message = self.__dict__["message"] = _model_message(self)
        return message

    def __getstate__(self) -> dict[str, Any]:
        """The fields by name in declaration order, the message written (pickle and copy)."""
        return {field.name: getattr(self, field.name) for field in fields(self)}

    def flat(self) -> dict[str, Any]:
        """Every field but the message by name, per-mode and per-input ones as
        ``growth_rate_db_s.<mode>``, ``rejected.<input>``..."""
        flat = {}
        for field in fields(self):
            value = getattr(self, field.name)
            if field.name in ("mode_names", "message"):
                continue
            if field.name == "growth_rate_db_s":
                value = dict(zip(self.mode_names, value or (None,) * len(self.mode_names)))
            if isinstance(value, dict):
                flat.update({f"{field.name}.{key}": item for key, item in value.items()})
            else:
                flat[field.name] = value
        return flat


_FIELD_NAMES = tuple(field.name for field in fields(Assessment))

# What an assessment's inputs allowed (AssessmentColumns.condition).
MODEL, STALE_INPUTS, STATIONARY, OUTSIDE = range(4)


# The status each condition imposes (−1: the risk decides).
_IMPOSED = np.array([-1, Status.STALE, Status.OK, Status.ERROR], dtype=np.int8)
_IMPOSED_LEVELS = tuple(_IMPOSED.tolist())  # the same as ints, for one assessment
_STATUSES = tuple(Status)  # Status by value (faster than Status(value))
# (V_x, N, mu_s, gamma) as bytes: the key of the alpha_c cache (the bytes of a float64 column)
_ALPHA_C_KEY = struct.Struct("4d")


def _friction(inputs: Mapping[str, Any]):
    """μ_s + γ |V_x α| (eq. 7) of the inputs: the model needs it positive."""
    return inputs["mu_s"] + inputs["gamma"] * abs(inputs["speed"]) * abs(
        inputs["alpha"]
    )  # floats or arrays


def _optional(value: float) -> float | None:
    return None if math.isnan(value) else value


def _max_growth(growth: np.ndarray) -> float:
    """``float(growth.max())``, the same bits, mostly by argmax (the faster on a few modes): the
    largest value is one bit pattern unless it is 0 (±0) or NaN."""
    top = growth.item(int(growth.argmax()))
    return top if top != 0.0 and not math.isnan(top) else float(growth.max())


@dataclass(frozen=True)
class AssessmentColumns:
    """Assessments as columns, row k being the k-th one (SI; growth rates in dB/s; NaN where None).

    What :meth:`Monitor.process_arrays` gives; :meth:`row` is the :class:`Assessment`.
    ``trigger`` is the index of the sample that brought each assessment; ``condition`` what
    its inputs allowed (MODEL, STALE_INPUTS, STATIONARY, OUTSIDE); ``unstable`` is 1, 0 or
    −1 (None) and ``predicted_index`` −1 when stable. Per-input columns (``rejected``,
    ``out_of_order``, ``future``, ``unset``, ``age_s``: the age of each input's last good
    value, inf when none) follow ``input_names``; ``resets`` counts the monitor's resets.
    """

    mode_names: tuple[str, ...]
    input_names: tuple[str, ...]
    risk_samples: int
    stale_timeout_s: float
    max_lead_s: (
        float  # a held stamp further ahead of the assessment's time is stale (time went back)
    )
    stationary_limit_m_s: float
    trigger: np.ndarray
    stamp_s: np.ndarray
    status: np.ndarray
    condition: np.ndarray
    inputs: dict[str, np.ndarray]  # every input of INPUTS by name
    alpha_c_rad: np.ndarray
    unstable: np.ndarray
    risk: np.ndarray
    predicted_index: np.ndarray
    predicted_frequency_hz: np.ndarray
    growth_rate_db_s: np.ndarray  # (A, modes)
    rejected: np.ndarray  # (A, inputs)
    out_of_order: np.ndarray
    future: np.ndarray
    unset: np.ndarray
    age_s: np.ndarray
    resets: np.ndarray  # (A,)

    def __len__(self) -> int:
        return len(self.stamp_s)

    @property
    def margin_rad(self) -> np.ndarray:
        return np.abs(self.inputs["alpha"]) - self.alpha_c_rad

    @property
    def max_growth_rate_db_s(self) -> np.ndarray:
        return self.growth_rate_db_s.max(axis=1)

    def row(self, k: int) -> Assessment:
        """The k-th assessment."""
        counts = [
            dict(zip(self.input_names, column[k].tolist()))
            for column in (self.rejected, self.out_of_order, self.future, self.unset)
        ]
        return _assessment(
            self,
            self.stamp_s.item(k),
            self.status.item(k),
            self.condition.item(k),
            {name: column.item(k) for name, column in self.inputs.items()},
            self.alpha_c_rad.item(k),
            self.unstable.item(k),
            self.risk.item(k),
            self.predicted_index.item(k),
            self.predicted_frequency_hz.item(k),
            self.growth_rate_db_s[k],
            counts,
            self.resets.item(k),
            self.age_s[k].tolist(),
        )


def _assessment(
    context,
    stamp_s: float,
    status: int,
    condition: int,
    inputs: dict[str, float],
    alpha_c: float,
    unstable: int,
    risk: float,
    index: int,
    frequency_hz: float,
    growth: np.ndarray,
    counts: list[dict],
    resets: int,
    ages: list[float],
) -> Assessment:
    """One :class:`Assessment` from plain values (NaN where None; ``unstable`` 1, 0 or −1),
    ``context`` giving the fields of :class:`AssessmentColumns` every row shares (mode and input
    names, ...)."""
    if condition == STALE_INPUTS:  # only then may an input have no value yet (NaN)
        inputs = {name: _optional(value) for name, value in inputs.items()}
    modelled = condition == MODEL
    alpha_c = _optional(alpha_c)
    rejected, out_of_order, future, unset = counts
    values = {  # the fields in declaration order; the model's message when first read
        "stamp_s": stamp_s,
        "status": _STATUSES[status],
        "alpha_rad": inputs["alpha"],
        "speed_m_s": inputs["speed"],
        "load_n": inputs["load"],
        "lateral_offset_m": inputs["lateral_offset"],
        "mu_s": inputs["mu_s"],
        "gamma_s_per_m": inputs["gamma"],
        "stationary": condition == STATIONARY,
        "alpha_c_rad": alpha_c,
        "margin_rad": abs(inputs["alpha"]) - alpha_c if alpha_c is not None else None,
        "unstable": None if unstable < 0 else bool(unstable),
        "risk": _optional(risk),
        "risk_samples": context.risk_samples,
        "predicted_mode": context.mode_names[index] if index >= 0 else None,
        "predicted_frequency_hz": _optional(frequency_hz),
        "max_growth_rate_db_s": _max_growth(growth) if modelled else None,
        "mode_names": context.mode_names,
        "growth_rate_db_s": tuple(growth.tolist()) if modelled else None,
        "rejected": rejected,
        "out_of_order": out_of_order,
        "future": future,
        "unset": unset,
        "resets": resets,
    }
    if not modelled:  # the message now, in its place
        values["message"] = _message(context, condition, inputs, ages)
        values = {name: values[name] for name in _FIELD_NAMES}
    return Assessment._from_fields(values)


def _message(context, condition: int, inputs: dict, ages: list[float]) -> str:
    """The one-line message of an assessment the model did not make (:func:`_assessment`'s
    arguments)."""
    if condition == STALE_INPUTS:
        stale = [
            f"no valid {name} sample"
            if math.isinf(age)
            else f"{name} {age:.3g} s old"
            if age > 0
            else f"{name} stamped {-age:.3g} s ahead"
            for name, age in zip(context.input_names, ages)
            if age > context.stale_timeout_s or age < -context.max_lead_s
        ]
        return f"stale: {'; '.join(stale)} (timeout {context.stale_timeout_s:g} s)"
    if condition == OUTSIDE:
        return (
            f"outside the model: friction mu_s + gamma |V_x alpha| = {_friction(inputs):.3g} <= 0"
        )
    return (  # stationary
        f"stationary: |V_x| = {abs(inputs['speed']):.3g} m/s"
        f" below {context.stationary_limit_m_s:g} m/s"
    )


def _model_message(a: Assessment) -> str:
    """The one-line message of an assessment the model made, from its fields."""
    margin = (
        "no alpha_c (gamma >= 0)"
        if a.margin_rad is None
        else f"|alpha| - alpha_c = {1e3 * a.margin_rad:+.2f} mrad"
    )
    if a.unstable:
        verdict = (
            f"{a.predicted_mode} unstable at {a.predicted_frequency_hz:.0f} Hz, "
            f"{a.max_growth_rate_db_s:+.3g} dB/s"
        )
    else:
        verdict = f"stable, max growth {a.max_growth_rate_db_s:+.3g} dB/s"
    return f"risk {a.risk:.2f}, {margin}, {verdict}"


def _concatenate(parts: list[tuple[int, AssessmentColumns]]) -> AssessmentColumns:
    """The assessments of consecutive parts of the samples as one (each part: its first sample's
    index, its columns)."""
    first = parts[0][1]
    joined = {}
    for field in fields(AssessmentColumns):
        items = [getattr(columns, field.name) for _, columns in parts]
        if field.name == "trigger":
            joined["trigger"] = np.concatenate(
                [start + columns.trigger for start, columns in parts]
            )
        elif field.name == "inputs":
            joined["inputs"] = {
                name: np.concatenate([item[name] for item in items]) for name in first.inputs
            }
        elif isinstance(items[0], np.ndarray):
            joined[field.name] = np.concatenate(items)
        else:
            joined[field.name] = getattr(parts[-1][1], field.name)
    return AssessmentColumns(**joined)


@dataclass(frozen=True)
class _Settings:
    """What the monitor derives from its parameters (replaced whole on reconfiguration)."""

    mode_names: tuple[str, ...]
    input_names: tuple[str, ...]
    risk_samples: int
    limits: tuple[
        np.ndarray, np.ndarray
    ]  # the valid range of each input in use: low, high (finite)
    fallback: np.ndarray  # the parameter values of the inputs not in use (Monitor._unused)
    stale_timeout_s: float
    max_future_s: float
    jump_tolerance_s: float
    stationary_limit_m_s: float
    min_period_s: float
    analysis_method: str
    risk_method: str
    draws: FrictionDraws | None
    thresholds: Thresholds
    hold_s: float

    @property
    def max_lead_s(self) -> float:
        """How far (s) a held stamp may be ahead of the time it is judged at: a sample may lead its
        reference by ``max_future_s`` and time may go back by ``jump_tolerance_s`` without a
        reset."""
        return self.max_future_s + self.jump_tolerance_s


class Monitor:
    """Squeal monitor of one wheel.

    ``values`` are parameters of :data:`squeal_ros.parameters.PARAMETERS` by name
    (defaults for the others), e.g. from :func:`~squeal_ros.parameters.load_params_file`;
    ``wheel`` defaults to the ``wheel_file`` parameter. Inputs in use are the required ones
    and the optional ones with a topic. ParameterError on invalid parameters.

    :meth:`update` (one sample), :meth:`process` (many) and :meth:`process_arrays` (many,
    as arrays) give assessments; :meth:`current` reads the latest one as of a time without
    changing the state; :meth:`reconfigure` changes parameters at run time.
    """

    def __init__(self, values: Mapping[str, Any] | None = None, wheel: ModalBasis | None = None):
        merged = defaults()
        for name, value in (values or {}).items():
            merged[name] = validate(name, value)
        check_consistency(merged)
        self.wheel = wheel if wheel is not None else load_wheel(merged["wheel_file"])
        self._contact = contact_law(merged)
        self._names = tuple(
            name
            for name, (*_, required) in INPUTS.items()
            if required or merged[f"inputs.{name}.topic"]
        )
        self._index = {name: k for k, name in enumerate(self._names)}
        self._unused = tuple(
            name for name in INPUTS if name not in self._index
        )  # optional inputs without a topic
        self._channels = InputChannels(len(self._names))
        self._unit_points = unit_sobol(merged["risk.samples"], merged["risk.seed"])
        self._settings = self._derive(merged)
        self._values = merged
        self._clock_s = -math.inf  # the latest in-order stamp (s)
        self._reference_s = -math.inf  # the latest reference time (s)
        self._last_due_s = -math.inf
        self._resets = 0
        self._latch = StatusLatch()
        # (V_x, N, μ_s, γ) as _ALPHA_C_KEY bytes and α_c of the last point modelled
        self._last_alpha_c = (_ALPHA_C_KEY.pack(*[math.nan] * 4), math.nan)
        self._last: AssessmentColumns | Assessment | None = None  # materialised when first read
        self._no_growth = np.full(
            self.wheel.size, np.nan
        )  # the growth rates of an assessment without the model

    @property
    def values(self) -> dict[str, Any]:
        """The parameters in force (a copy)."""
        return dict(self._values)

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the inputs in use (the order of :meth:`process_arrays`' input indices)."""
        return self._names

    def precompute(self) -> None:
        """Tabulate the wheel's model in full now (about 0.4 s for 8 modes) rather than piece by
        piece as the operating point first reaches each part (10–40 ms each): for live use,
        where such pauses would delay assessments. Results are the same either way."""
        tabulate(self.wheel)

    def reconfigure(self, changes: Mapping[str, Any]) -> None:
        """Change parameters at run time, all or none (ParameterError, state unchanged).

        Read-only parameters cannot change; the others are validated one by one and together.
        """
        values = dict(self._values)
        for name, value in changes.items():
            if spec(name).read_only:
                raise ParameterError(f"{name} is read-only (set it at start-up)")
            values[name] = validate(name, value)
        check_consistency(values)
        self._settings, self._values = self._derive(values), values

    @property
    def resets(self) -> int:
        """How often time went back by more than ``monitor.time_jump_tolerance_s`` so far (each a
        reset)."""
        return self._resets

    def update(self, sample: Sample, reference_s: float | None = None) -> Assessment | None:
        """Take one sample that arrived at ``reference_s`` (s; None: unknown); the assessment it
        brings, or None when it brings none (rate-limited, an invalid stamp, out of order).

        The rules of :meth:`process_arrays` for one sample, without its arrays (the live path's
        speed): the same assessments, bit for bit. ValueError when the input is unknown or not in
        use.
        """
        input_ = self._index.get(sample.name)
        if input_ is None:
            raise ValueError(
                f"input {sample.name!r} is not in use; inputs in use: {', '.join(self._names)}"
            )
        s = self._settings
        stamp, value = as_float(sample.stamp_s), as_float(sample.value)
        reference = None if reference_s is None else as_float(reference_s)
        latest = self._channels.latest_stamp_s.item(input_)
        if reference is not None and reference < self._reference_s - s.jump_tolerance_s:
            self._reset()
        elif (
            math.isfinite(stamp)
            and stamp != 0.0
            and not (reference is not None and stamp - reference > s.max_future_s)
            and stamp < latest - s.jump_tolerance_s
        ):
            self._reset()
        if reference is not None and reference > self._reference_s:
            self._reference_s = reference
        low, high = s.limits
        if not self._channels.take(
            stamp, input_, value, low.item(input_), high.item(input_), reference, s.max_future_s
        ):
            return None
        now = self._clock_s = max(self._clock_s, stamp)
        if s.min_period_s and not now - self._last_due_s >= s.min_period_s:
            return None
        self._last_due_s = now
        self._last = self._assess_one(now)
        return self._last

    def process(
        self, samples: Iterable[Sample], reference_s: Iterable[float] | None = None
    ) -> list[Assessment]:
        """Take many samples (and their reference times, s): exactly the assessments
        :meth:`update` would give one by one."""
        samples = list(samples)
        columns, _ = self.process_arrays(
            *self._arrays(samples), reference_s=None if reference_s is None else list(reference_s)
        )
        return [columns.row(k) for k in range(len(columns))]

    def process_arrays(
        self, stamps_s, input_index, values, probes=(), reference_s=None
    ) -> tuple[AssessmentColumns, list[Assessment | None]]:
        """Take samples as arrays in arrival order: stamp (s), input (index into
        :attr:`inputs`), SI value, and the reference time (s) at which each arrived (None:
        unknown).

        Gives the assessments :meth:`update` would give sample by sample, as columns, and for
        each probe ``(k, now_s)`` what :meth:`current` would give at ``now_s`` once the first
        k of these samples are taken (the replay's periodic diagnostics, without cutting
        the arrays at every period).
        """
        stamps = np.asarray(stamps_s, dtype=float).reshape(-1)
        index = np.asarray(input_index, dtype=np.intp).reshape(-1)
        values = np.asarray(values, dtype=float).reshape(-1)
        reference = (
            None if reference_s is None else np.asarray(reference_s, dtype=float).reshape(-1)
        )
        if (
            not len(stamps)
            == len(index)
            == len(values)
            == (len(stamps) if reference is None else len(reference))
        ):
            raise ValueError(
                f"{len(stamps)} stamps, {len(index)} input indices, {len(values)} values"
                f" and {'no' if reference is None else len(reference)} reference times"
            )
        # negative ones too: huge as unsigned
        if len(index) and index.view(np.uintp).max() >= len(self._names):
            raise ValueError(
                f"input indices must be within [0, {len(self._names) - 1}]"
                f" (inputs {', '.join(self._names)})"
            )
        probes = [(int(k), float(now_s)) for k, now_s in probes]
        probed: list[Assessment | None] = [None] * len(probes)
        parts, start = [], 0
        while True:  # the samples between resets, one part at a time
            stop = start + self._first_jump(
                stamps[start:], index[start:], None if reference is None else reference[start:]
            )
            mine = [j for j, (k, _) in enumerate(probes) if start < k <= stop or k == start == 0]
            part = slice(start, stop)
            columns, got = self._process_part(
                stamps[part],
                index[part],
                values[part],
                None if reference is None else reference[part],
                [(probes[j][0] - start, probes[j][1]) for j in mine],
            )
            for j, assessment in zip(mine, got):
                probed[j] = assessment
            parts.append((start, columns))
            if stop == len(stamps):
                break
            self._reset()
            start = stop
        return _concatenate(parts) if len(parts) > 1 else parts[0][1], probed

    def current(self, now_s: float) -> Assessment | None:
        """The latest assessment as of ``now_s`` (s): STALE when an input is stale by then.

        Read-only (for periodic diagnostics): the state, hysteresis included, is unchanged.
        """
        return self.process_arrays([], [], [], probes=[(0, now_s)])[1][0]

    # -- 1. ingest ------------------------------------------------------------------------

    def _arrays(self, samples: list[Sample]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        try:
            index = [self._index[sample.name] for sample in samples]
        except KeyError as error:
            raise ValueError(
                f"input {error.args[0]!r} is not in use; inputs in use: {', '.join(self._names)}"
            ) from None
        stamps = [as_float(sample.stamp_s) for sample in samples]
        return (
            np.array(stamps, dtype=float),
            np.array(index, dtype=np.intp),
            np.array([as_float(s.value) for s in samples], dtype=float),
        )

    def _assess_one(self, now: float) -> Assessment:
        """The assessment at monitor time ``now`` (s) from the inputs held: the rules of
        :meth:`_assess` for one, in floats (issue 11: a single-sample assessment within 150 µs
        median), the same bit for bit."""
        s, channels = self._settings, self._channels
        inputs = dict(zip(self._unused, s.fallback.tolist()))
        inputs.update(zip(self._names, channels.value.tolist()))
        # floats (±1e308 give ±inf); no stamp (NaN: no value yet) counts as infinitely old
        ages = [now - stamp if stamp == stamp else math.inf for stamp in channels.stamp_s.tolist()]
        if max(ages) > s.stale_timeout_s or min(ages) < -s.max_lead_s:
            condition = STALE_INPUTS
        elif abs(inputs["speed"]) < s.stationary_limit_m_s:
            condition = STATIONARY
        else:
            condition = MODEL if _friction(inputs) > 0 else OUTSIDE
        growth = self._no_growth
        alpha_c = frequency = risk = math.nan
        index, unstable = -1, -1
        if condition == MODEL:
            alpha_c, growth, index, frequency, risk = self._model_one(
                [inputs[name] for name in _MODEL_INPUTS]
            )
            unstable = int(index >= 0)
        elif condition == STATIONARY:
            risk, unstable = 0.0, 0
        status = self._latch.step(_IMPOSED_LEVELS[condition], risk, now, s.thresholds, s.hold_s)
        return _assessment(
            s,
            now,
            status,
            condition,
            inputs,
            alpha_c,
            unstable,
            risk,
            index,
            frequency,
            growth,
            channels.count_dicts(self._names),
            self._resets,
            ages,
        )

    def _first_jump(self, stamps, index, reference) -> int:
        """Index of the first sample at which time goes back by more than the tolerance (len:
        none): its reference time behind the latest before it, or its valid stamp behind its
        input's latest."""
        s = self._settings
        first = len(stamps)
        if reference is not None:
            latest = np.fmax.accumulate(np.concatenate(([self._reference_s], reference)))[
                :-1
            ]  # NaN: no reference
            back = (reference < latest - s.jump_tolerance_s).nonzero()[0]
            first = int(back[0]) if len(back) else first
        valid, *_ = InputChannels.valid_stamps(stamps, reference, s.max_future_s)
        before, _ = self._channels.latest_before(stamps, index, valid)
        back = (valid & (stamps < before - s.jump_tolerance_s)).nonzero()[0]
        return min(first, int(back[0])) if len(back) else first

    def _reset(self) -> None:
        """Time went back: forget the held inputs, the monitor clock, the rate limit and the
        status (counts stay)."""
        self._channels.clear()
        self._clock_s = self._last_due_s = self._reference_s = -math.inf
        self._latch = StatusLatch()
        self._resets += 1

    def _process_part(
        self, stamps, index, values, reference, probes
    ) -> tuple[AssessmentColumns, list[Assessment | None]]:
        """:meth:`process_arrays` for samples without a reset among them (probes' k into these
        samples)."""
        before = self._last
        in_order, clock, (held_values, held_stamps, last_good, counts) = self._ingest(
            stamps, index, values, reference
        )
        due = self._due(clock, in_order)
        after = due + 1  # the rows of last_good and counts after the samples due
        good = last_good[after]
        columns = self._assess(
            due, clock[due], (held_values[good], held_stamps[good]), counts[:, after]
        )
        probed = []
        for k, now_s in probes:
            at = [k]  # the row after the first k samples
            good = last_good[at]
            now = self._assess(
                np.array([-1]),
                np.array([now_s]),
                (held_values[good], held_stamps[good]),
                counts[:, at],
                probe=True,
            )
            last = int(due.searchsorted(k - 1, side="right")) - 1
            if now.condition[0] == STALE_INPUTS:
                probed.append(now.row(0))
            elif last >= 0:  # fresh inputs: the latest assessment stands
                probed.append(columns.row(last))
            else:
                if isinstance(before, AssessmentColumns):
                    before = self._last = before.row(len(before) - 1)
                probed.append(before)
        if len(columns):
            self._last = columns
        return columns, probed

    def _ingest(self, stamps, index, values, reference):
        """Validate the samples (:meth:`InputChannels.offer`) and advance the monitor clock (the
        latest in-order stamp, s) and the reference clock: whether each sample is in order, the
        clock after each sample, and the rest of what offer gives."""
        s = self._settings
        in_order, *held = self._channels.offer(
            stamps, index, values, *s.limits, reference, s.max_future_s
        )
        clock = np.maximum(
            np.maximum.accumulate(np.where(in_order, stamps, -np.inf)), self._clock_s
        )
        if len(clock):
            self._clock_s = float(clock[-1])
        if reference is not None and len(reference):
            self._reference_s = float(np.fmax.reduce(reference, initial=self._reference_s))
        return in_order, clock, held

    def _due(self, clock: np.ndarray, in_order: np.ndarray) -> np.ndarray:
        """Indices of the samples that bring an assessment: in order, and at least ``min_period_s``
        after the previous assessment's clock."""
        period = self._settings.min_period_s
        candidates = in_order.nonzero()[0]
        if period == 0.0:
            due = candidates
        else:
            times = clock[candidates]
            chosen, last = [], self._last_due_s
            k = 0
            # hostile stamps (±1e308): a difference beyond the largest float is ±inf, as meant
            with np.errstate(over="ignore"):
                while k < len(times):
                    j = max(k, int(np.searchsorted(times, last + period, side="left")))
                    while j > k and times[j - 1] - last >= period:
                        j -= 1
                    while j < len(times) and not times[j] - last >= period:
                        j += 1
                    if j == len(times):
                        break
                    chosen.append(j)
                    last, k = float(times[j]), j + 1
            due = candidates[np.array(chosen, dtype=np.intp)]
        if len(due):
            self._last_due_s = float(clock[due[-1]])
        return due

    # -- 2. snapshot, 3. model, 4. status -------------------------------------------------

    def _assess(self, trigger, now, held, counts, probe: bool = False) -> AssessmentColumns:
        """Assessments at monitor times ``now`` (A,) from the inputs' last good values and their
        stamps (A, inputs) and the counts (4, A, inputs; rows of inputs.COUNTS).

        A ``probe`` only asks whether the inputs are stale: no model, no change of the status.
        """
        s = self._settings
        count = len(now)
        values, stamps = held
        fallback = dict(zip(self._unused, s.fallback[:, None].repeat(count, axis=1)))
        inputs = {
            name: values[:, self._index[name]] if name in self._index else fallback[name]
            for name in INPUTS
        }
        with np.errstate(
            over="ignore", invalid="ignore"
        ):  # hostile stamps (±1e308): an infinite age is stale
            ages = now[:, None] - stamps
            ages[np.isnan(ages)] = np.inf
            stale = ((ages > s.stale_timeout_s) | (ages < -s.max_lead_s)).any(axis=1)
            slow = np.abs(inputs["speed"]) < s.stationary_limit_m_s
            friction = _friction(inputs) > 0
        condition = np.where(
            stale, STALE_INPUTS, np.where(slow, STATIONARY, np.where(friction, MODEL, OUTSIDE))
        ).astype(np.int8)
        rows = (condition == MODEL).nonzero()[0] if not probe else np.zeros(0, dtype=np.intp)
        # copies for the model, not views into the held columns: with views, numpy 1.26 on AVX-512
        # gave results differing in the last bit with the memory layout (update and process
        # disagreed)
        parts = [
            rows[start : start + _POINTS_PER_CALL]
            for start in range(0, len(rows), _POINTS_PER_CALL)
        ]
        results = [self._model([inputs[name][part] for name in _MODEL_INPUTS]) for part in parts]
        if (
            len(rows) == count and len(parts) == 1
        ):  # in one call (live, mostly): the model's columns as they are
            alpha_c, growth, predicted, frequency, risk = results[0]
            unstable = (predicted >= 0).astype(np.int8)
        else:  # no results where not modelled, but risk 0 and stable when stationary
            stationary = condition == STATIONARY
            alpha_c, frequency = np.full(count, np.nan), np.full(count, np.nan)
            growth = np.full((count, self.wheel.size), np.nan)
            predicted = np.full(count, -1, dtype=np.int16)
            risk = np.where(stationary, 0.0, np.nan)
            unstable = np.where(stationary, 0, -1).astype(np.int8)
            for part, result in zip(parts, results):
                alpha_c[part], growth[part], predicted[part], frequency[part], risk[part] = result
                unstable[part] = predicted[part] >= 0
        if not probe:
            statuses = self._latch.run(_IMPOSED[condition], risk, now, s.thresholds, s.hold_s)
        else:
            statuses = np.full(count, Status.STALE, dtype=np.int8)
        return AssessmentColumns(
            mode_names=self.wheel.names,
            input_names=self._names,
            risk_samples=s.risk_samples,
            stale_timeout_s=s.stale_timeout_s,
            max_lead_s=s.max_lead_s,
            stationary_limit_m_s=s.stationary_limit_m_s,
            trigger=np.asarray(trigger, dtype=np.intp),
            stamp_s=now,
            status=statuses,
            condition=condition,
            inputs=inputs,
            alpha_c_rad=alpha_c,
            unstable=unstable,
            risk=risk,
            predicted_index=predicted,
            predicted_frequency_hz=frequency,
            growth_rate_db_s=growth,
            rejected=counts[REJECTED],
            out_of_order=counts[OUT_OF_ORDER],
            future=counts[FUTURE],
            unset=counts[UNSET],
            age_s=ages,
            resets=np.full(count, self._resets, dtype=np.int64),
        )

    def _model(self, point: list[np.ndarray]) -> tuple[np.ndarray, ...]:
        """The nominal analysis and the risk at operating points (alpha, speed, load, mu_s, gamma,
        lateral offset, each (P,)): alpha_c, growth rates (P, modes), predicted mode (−1: stable),
        its frequency and the risk, each (P,)."""
        point[1] = np.abs(point[1])
        s = self._settings
        batch = analyse_batch(
            self.wheel, self._contact, *point, s.analysis_method, solver=_NOMINAL_SOLVER
        )
        index = batch.predicted_index
        predicted = index >= 0
        frequency = np.where(predicted, batch.frequency_hz[np.arange(len(index)), index], np.nan)
        risk = self._risk(point) if s.draws else predicted.astype(float)
        return (
            self._alpha_c(*point[1:5]),
            batch.growth_rate_db_s,
            index.astype(np.int16),
            frequency,
            risk,
        )

    def _model_one(self, point: list[float]) -> tuple:
        """:meth:`_model` at one operating point (floats), the same bit for bit without its (P,)
        columns (issue 11: a single-sample assessment within 150 µs median): alpha_c, growth
        rates (modes,), predicted mode (−1: stable), its frequency and the risk."""
        point[1] = abs(point[1])
        s = self._settings
        growth_db_s, frequency_hz = analyse_point(
            self.wheel, self._contact, *point, s.analysis_method, solver=_NOMINAL_SOLVER
        )
        growth = np.array(growth_db_s)
        index = int(growth.argmax())  # the first NaN if there is one, else the first largest
        top = growth_db_s[index]
        predicted = top > 0.0 if not math.isnan(top) else bool((growth > 0).any())
        index = index if predicted else -1
        frequency = frequency_hz[index] if predicted else math.nan
        risk = self._risk_one(point) if s.draws else float(predicted)
        return self._alpha_c_one(*point[1:5]), growth, index, frequency, risk

    def _alpha_c(self, speed, load, mu, gamma) -> np.ndarray:
        """α_c at operating points (critical_creepage), computed where (V_x, N, μ_s, γ) differ bit
        for bit from the point before's (the first point's: from the last point modelled before)
        and repeated elsewhere: α_c does not depend on α, and a sample mostly brings a new α
        alone."""
        key = np.array([speed, load, mu, gamma])
        last_key, last_alpha_c = self._last_alpha_c
        if key.shape[1] == 1 and key.tobytes() == last_key:  # one point, as the one before
            return np.array([last_alpha_c])
        before = np.frombuffer(last_key).reshape(4, 1)
        new = (
            key.view(np.int64) != np.concatenate((before, key[:, :-1]), axis=1).view(np.int64)
        ).any(axis=0)
        fresh = new.nonzero()[0]
        computed = critical_creepage(*key[:, fresh], self._contact) if fresh.size else ()
        alpha_c = np.concatenate(([last_alpha_c], computed))[new.cumsum()]
        self._last_alpha_c = key[:, -1].tobytes(), alpha_c.item(-1)
        return alpha_c

    def _alpha_c_one(self, speed: float, load: float, mu: float, gamma: float) -> float:
        """:meth:`_alpha_c` at one operating point (floats), the same bit for bit (issue 11)."""
        key = _ALPHA_C_KEY.pack(speed, load, mu, gamma)
        if key != self._last_alpha_c[0]:  # critical_creepage of floats: the array's bits
            self._last_alpha_c = key, critical_creepage(speed, load, mu, gamma, self._contact)
        return self._last_alpha_c[1]

    def _risk_one(self, point: list[float]) -> float:
        """:meth:`_risk` at one operating point (floats), the same bit for bit: for
        ``risk.method`` "approximate" without the batch's (P, D) arrays (issue 11)."""
        s = self._settings
        if s.risk_method != "approximate":
            return self._risk([np.array([value]) for value in point]).item()
        alpha, speed, load, mu, gamma, offset = point
        return point_unstable_share(
            self.wheel,
            self._contact,
            alpha,
            speed,
            load,
            offset,
            mu if "mu_s" in self._index else s.draws.mu_s,
            gamma if "gamma" in self._index else s.draws.gamma_s_per_m,
        )

    def _risk(self, point: list[np.ndarray]) -> np.ndarray:
        """Share of the draws with an unstable mode, per point; measured mu_s/gamma replace their
        draws."""
        draws = self._settings.draws
        alpha, speed, load, mu, gamma, offset = point
        mu = mu[:, None] if "mu_s" in self._index else draws.mu_s[None, :]
        gamma = gamma[:, None] if "gamma" in self._index else draws.gamma_s_per_m[None, :]
        if self._settings.risk_method == "approximate":
            return unstable_share(self.wheel, self._contact, alpha, speed, load, offset, mu, gamma)
        shape = (len(alpha), draws.count)
        columns = [np.broadcast_to(v[:, None], shape) for v in (alpha, speed, load, offset)]
        columns += [np.broadcast_to(mu, shape), np.broadcast_to(gamma, shape)]
        alpha, speed, load, offset, mu, gamma = (c.reshape(-1) for c in columns)
        unstable = np.empty(alpha.size, dtype=bool)
        for start in range(0, alpha.size, _ROWS_PER_BATCH):
            part = slice(start, start + _ROWS_PER_BATCH)
            batch = analyse_batch(
                self.wheel,
                self._contact,
                alpha[part],
                speed[part],
                load[part],
                mu[part],
                gamma[part],
                offset[part],
                "coupled",
            )
            unstable[part] = batch.unstable
        return np.count_nonzero(unstable.reshape(shape), axis=1) / draws.count

    # -- parameters -----------------------------------------------------------------------

    def _derive(self, values: dict[str, Any]) -> _Settings:
        ranges = {
            name: (values[f"inputs.{name}.min"], values[f"inputs.{name}.max"]) for name in INPUTS
        }
        table_low, table_high = self.wheel.offset_range_m
        offset_low, offset_high = (
            max(ranges["lateral_offset"][0], table_low),
            min(ranges["lateral_offset"][1], table_high),
        )
        if offset_low > offset_high:
            raise ParameterError(
                "inputs.lateral_offset.min/max do not overlap the wheel's offsets"
                f" [{table_low}, {table_high}] m"
            )
        ranges["lateral_offset"] = (offset_low, offset_high)
        if not table_low <= values["operating.lateral_offset_m"] <= table_high:
            raise ParameterError(
                "operating.lateral_offset_m must be within the wheel's offsets"
                f" [{table_low}, {table_high}] m"
            )
        rate = values["monitor.max_rate_hz"]
        return _Settings(
            mode_names=self.wheel.names,
            input_names=self._names,
            risk_samples=values["risk.samples"],
            limits=tuple(
                np.array([ranges[name][side] for name in self._names]) for side in (0, 1)
            ),
            fallback=np.array([values[_FALLBACK[name]] for name in self._unused], dtype=float),
            stale_timeout_s=values["monitor.stale_timeout_s"],
            max_future_s=values["monitor.max_future_s"],
            jump_tolerance_s=values["monitor.time_jump_tolerance_s"],
            stationary_limit_m_s=max(values["monitor.stationary_speed_m_s"], _MIN_MODEL_SPEED_M_S),
            min_period_s=1.0 / rate if rate > 0 else 0.0,
            analysis_method=values["analysis.method"],
            risk_method=values["risk.method"],
            draws=FrictionDraws(
                self._unit_points, values["risk.mu_s_range"], values["risk.gamma_range_s_per_m"]
            )
            if values["risk.samples"]
            else None,
            thresholds=Thresholds(
                values["status.warn_on"],
                values["status.warn_off"],
                values["status.error_on"],
                values["status.error_off"],
            ),
            hold_s=values["status.min_hold_s"],
        )
