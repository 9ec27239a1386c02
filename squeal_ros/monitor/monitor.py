"""The squeal monitor: timestamped input samples in, squeal assessments out (no ROS).

One :class:`Monitor` serves the ``squeal_monitor`` node (one sample per message, through
:meth:`Monitor.update`) and the offline replay (whole streams, through
:meth:`Monitor.process`, which evaluates the model in vectorised batches). Both run the
same steps in the same order, so identical samples give identical assessments:

1. ingest: validate the sample, keep the last good value per input, advance the
   monitor clock (the latest in-order stamp, s) and apply the rate limit;
2. snapshot: the inputs at that instant, and whether they are stale, the wheel is
   stationary or the operating point is outside the model;
3. model: the nominal analysis (``analysis.method``) and the risk, the share of the fixed
   (mu_s, gamma) draws for which at least one mode is unstable (``risk.method``);
4. status: OK / WARN / ERROR from the risk with hysteresis; at once STALE (stale inputs),
   OK (stationary) or ERROR (outside the model).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from ..model.reference import OperatingPoint
from ..model.stability import analyse_batch
from ..model.wheel import ModalBasis
from ..parameters import INPUTS, ParameterError, check_consistency, contact_law, defaults, spec, validate
from ..wheel_file import load_wheel
from .inputs import InputChannel
from .risk import FrictionDraws, unit_sobol
from .status import Status, StatusLatch, Thresholds

__all__ = ["Assessment", "Monitor", "Sample"]

# Parameters giving the optional inputs when they have no topic.
_FALLBACK = {"lateral_offset": "operating.lateral_offset_m", "mu_s": "friction.mu_s", "gamma": "friction.gamma_s_per_m"}
# The model divides by V_x: speeds below this (m/s) always count as stationary.
_MIN_MODEL_SPEED_M_S = 1e-3
# Risk draws evaluated per analyse_batch call in process() (bounds memory).
_ROWS_PER_BATCH = 1 << 16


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
    unstable mode (with no draws: 1.0 or 0.0 from the nominal result).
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
    rejected: dict[str, int]  # samples with a non-finite stamp or an invalid value, per input
    out_of_order: dict[str, int]  # samples older than the previous one, per input

    def flat(self) -> dict[str, Any]:
        """Every field by name, per-mode and per-input ones as ``growth_rate_db_s.<mode>``, ``rejected.<input>``."""
        flat = {}
        for field in fields(self):
            value = getattr(self, field.name)
            if field.name == "mode_names":
                continue
            if field.name == "growth_rate_db_s":
                value = dict(zip(self.mode_names, value or (None,) * len(self.mode_names)))
            if isinstance(value, dict):
                flat.update({f"{field.name}.{key}": item for key, item in value.items()})
            else:
                flat[field.name] = value
        return flat


class _Nominal(NamedTuple):
    """The nominal analysis of one operating point, as the assessment reports it."""

    alpha_c_rad: float | None
    growth_rate_db_s: tuple[float, ...]
    index: int | None  # predicted mode, None when stable
    predicted_frequency_hz: float | None


@dataclass(frozen=True)
class _Settings:
    """What the monitor derives from its parameters (replaced whole on reconfiguration)."""

    ranges: dict[str, tuple[float, float]]
    fallback: dict[str, float]
    stale_timeout_s: float
    stationary_speed_m_s: float
    min_period_s: float
    analysis_method: str
    risk_method: str
    draws: FrictionDraws | None
    thresholds: Thresholds
    hold_s: float


@dataclass(frozen=True)
class _Snapshot:
    """The inputs at one instant and what they allow."""

    stamp_s: float
    inputs: dict[str, float | None]
    stale: str  # why the inputs are stale ("" when fresh)
    stationary: bool
    outside: str  # why the operating point is outside the model ("" when inside)
    rejected: dict[str, int]
    out_of_order: dict[str, int]

    @property
    def needs_model(self) -> bool:
        return not (self.stale or self.stationary or self.outside)

    @property
    def forced_status(self) -> Status | None:
        """The status these inputs impose at once (no hysteresis); None when the risk decides."""
        if self.stale:
            return Status.STALE
        if self.outside:
            return Status.ERROR
        return Status.OK if self.stationary else None

    @property
    def operating_point(self) -> OperatingPoint:
        i = self.inputs
        return OperatingPoint(i["alpha"], abs(i["speed"]), i["load"], i["mu_s"], i["gamma"], i["lateral_offset"])


class Monitor:
    """Squeal monitor of one wheel.

    ``values`` are parameters of :data:`squeal_ros.parameters.PARAMETERS` by name
    (defaults for the others), e.g. from :func:`~squeal_ros.parameters.load_params_file`;
    ``wheel`` defaults to the ``wheel_file`` parameter. Inputs in use are the required ones
    and the optional ones with a topic. ParameterError on invalid parameters.

    :meth:`update` (one sample) and :meth:`process` (a stream) give assessments;
    :meth:`current` reads the latest one as of a time without changing the state;
    :meth:`reconfigure` changes parameters at run time.
    """

    def __init__(self, values: Mapping[str, Any] | None = None, wheel: ModalBasis | None = None):
        merged = defaults()
        for name, value in (values or {}).items():
            merged[name] = validate(name, value)
        check_consistency(merged)
        self.wheel = wheel if wheel is not None else load_wheel(merged["wheel_file"])
        self._contact = contact_law(merged)
        self._channels = {
            name: InputChannel() for name, (*_, required) in INPUTS.items() if required or merged[f"inputs.{name}.topic"]
        }
        self._unit_points = unit_sobol(merged["risk.samples"], merged["risk.seed"])
        self._settings = self._derive(merged)
        self._values = merged
        self._clock_s = -math.inf
        self._last_due_s = -math.inf
        self._latch = StatusLatch()
        self._last: Assessment | None = None

    @property
    def values(self) -> dict[str, Any]:
        """The parameters in force (a copy)."""
        return dict(self._values)

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the inputs in use."""
        return tuple(self._channels)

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

    def update(self, sample: Sample) -> Assessment | None:
        """Take one sample; the assessment it brings, or None when rate-limited (or no clock yet).

        ValueError when the input is unknown or not in use.
        """
        if not self._ingest(sample):
            return None
        return self._conclude([self._snapshot(self._clock_s)])[0]

    def process(self, samples: Iterable[Sample]) -> list[Assessment]:
        """Take many samples: exactly the assessments :meth:`update` would give one by one.

        The model runs once per batch of assessments instead of once per assessment.
        """
        draws = self._settings.draws
        batch = max(1, _ROWS_PER_BATCH // (draws.count if draws else 1))
        assessments, pending = [], []
        for sample in samples:
            if self._ingest(sample):
                pending.append(self._snapshot(self._clock_s))
                if len(pending) == batch:
                    assessments += self._conclude(pending)
                    pending = []
        return assessments + self._conclude(pending)

    def current(self, now_s: float) -> Assessment:
        """The latest assessment as of ``now_s`` (s): STALE when an input is stale by then.

        Read-only (for periodic diagnostics): the state, hysteresis included, is unchanged.
        """
        snapshot = self._snapshot(now_s)
        if snapshot.stale:
            return self._assessment(snapshot, Status.STALE, None, None)
        return self._last

    # -- 1. ingest ------------------------------------------------------------------------

    def _ingest(self, sample: Sample) -> bool:
        channel = self._channels.get(sample.name)
        if channel is None:
            raise ValueError(f"input {sample.name!r} is not in use; inputs in use: {', '.join(self._channels)}")
        low, high = self._settings.ranges[sample.name]
        if channel.offer(sample.stamp_s, sample.value, low, high):
            self._clock_s = max(self._clock_s, channel.latest_stamp_s)
        if not math.isfinite(self._clock_s) or self._clock_s - self._last_due_s < self._settings.min_period_s:
            return False
        self._last_due_s = self._clock_s
        return True

    # -- 2. snapshot ----------------------------------------------------------------------

    def _snapshot(self, now_s: float) -> _Snapshot:
        s = self._settings
        inputs = {name: (self._channels[name].value if name in self._channels else s.fallback[name]) for name in INPUTS}
        counts = (
            {name: channel.rejected for name, channel in self._channels.items()},
            {name: channel.out_of_order for name, channel in self._channels.items()},
        )
        stale = []
        for name, channel in self._channels.items():
            age = channel.age_s(now_s)
            if age > s.stale_timeout_s:
                stale.append(f"no valid {name} sample" if math.isinf(age) else f"{name} {age:.3g} s old")
        if stale:
            return _Snapshot(now_s, inputs, "; ".join(stale) + f" (timeout {s.stale_timeout_s:g} s)", False, "", *counts)
        speed = abs(inputs["speed"])
        stationary = speed < max(s.stationary_speed_m_s, _MIN_MODEL_SPEED_M_S)
        friction = inputs["mu_s"] + inputs["gamma"] * speed * abs(inputs["alpha"])
        outside = "" if stationary or friction > 0 else f"friction mu_s + gamma |V_x alpha| = {friction:.3g} <= 0"
        return _Snapshot(now_s, inputs, "", stationary, outside, *counts)

    # -- 3. model -------------------------------------------------------------------------

    def _analyse(self, snapshots: list[_Snapshot]) -> list[tuple[_Nominal, float] | None]:
        """(nominal result, risk) per snapshot that needs the model, else None.

        One call of the batch API for all the snapshots, live (one) and offline (many) alike,
        with the dense solver: its result for a point does not depend on the others.
        """
        s = self._settings
        todo = [snapshot.operating_point for snapshot in snapshots if snapshot.needs_model]
        if not todo:
            return [None] * len(snapshots)
        columns = np.array([(p.alpha_rad, p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, p.lateral_offset_m) for p in todo]).T
        batch = analyse_batch(self.wheel, self._contact, *columns, s.analysis_method, solver="dense")
        alpha_c = [None if math.isnan(a) else a for a in batch.alpha_c_rad.tolist()]
        growth = batch.growth_rate_db_s.tolist()
        frequency = batch.frequency_hz.tolist()
        index = batch.predicted_index.tolist()
        nominal = [
            _Nominal(alpha_c[k], tuple(growth[k]), None if index[k] < 0 else index[k], frequency[k][index[k]] if index[k] >= 0 else None)
            for k in range(len(todo))
        ]
        risks = self._risks(todo) if s.draws else [float(n.index is not None) for n in nominal]
        results = iter(zip(nominal, risks))
        return [next(results) if snapshot.needs_model else None for snapshot in snapshots]

    def _risks(self, points: list[OperatingPoint]) -> list[float]:
        """Share of the draws with an unstable mode, per point; measured mu_s/gamma replace their draws."""
        draws = self._settings.draws
        rows = [(p.alpha_rad, p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, p.lateral_offset_m) for p in points]
        alpha, speed, load, mu, gamma, offset = np.repeat(np.array(rows), draws.count, axis=0).T
        if "mu_s" not in self._channels:
            mu = np.tile(draws.mu_s, len(points))
        if "gamma" not in self._channels:
            gamma = np.tile(draws.gamma_s_per_m, len(points))
        batch = analyse_batch(self.wheel, self._contact, alpha, speed, load, mu, gamma, offset, self._settings.risk_method)
        return (np.count_nonzero(batch.unstable.reshape(len(points), draws.count), axis=1) / draws.count).tolist()

    # -- 4. status ------------------------------------------------------------------------

    def _conclude(self, snapshots: list[_Snapshot]) -> list[Assessment]:
        s = self._settings
        assessments = []
        for snapshot, result in zip(snapshots, self._analyse(snapshots)):
            nominal, risk = result or (None, 0.0 if snapshot.stationary else None)
            forced = snapshot.forced_status
            if forced is None:
                status = self._latch.follow(risk, snapshot.stamp_s, s.thresholds, s.hold_s)
            else:
                status = self._latch.force(forced, snapshot.stamp_s)
            assessments.append(self._assessment(snapshot, status, nominal, risk))
        if assessments:
            self._last = assessments[-1]
        return assessments

    def _assessment(self, snapshot: _Snapshot, status: Status, nominal: _Nominal | None, risk: float | None):
        inputs = snapshot.inputs
        alpha_c = nominal.alpha_c_rad if nominal else None
        growth = nominal.growth_rate_db_s if nominal else None
        index = nominal.index if nominal else None
        results = dict(
            alpha_c_rad=alpha_c,
            margin_rad=abs(inputs["alpha"]) - alpha_c if alpha_c is not None else None,
            unstable=index is not None if nominal else (False if snapshot.stationary else None),
            risk=risk,
            predicted_mode=self.wheel.names[index] if index is not None else None,
            predicted_frequency_hz=nominal.predicted_frequency_hz if nominal else None,
            max_growth_rate_db_s=max(growth) if growth else None,
        )
        return Assessment(
            stamp_s=snapshot.stamp_s,
            status=status,
            message=self._message(snapshot, results),
            alpha_rad=inputs["alpha"],
            speed_m_s=inputs["speed"],
            load_n=inputs["load"],
            lateral_offset_m=inputs["lateral_offset"],
            mu_s=inputs["mu_s"],
            gamma_s_per_m=inputs["gamma"],
            stationary=snapshot.stationary,
            risk_samples=self._settings.draws.count if self._settings.draws else 0,
            mode_names=self.wheel.names,
            growth_rate_db_s=growth,
            rejected=snapshot.rejected,
            out_of_order=snapshot.out_of_order,
            **results,
        )

    def _message(self, snapshot: _Snapshot, results: dict[str, Any]) -> str:
        if snapshot.stale:
            return f"stale: {snapshot.stale}"
        if snapshot.outside:
            return f"outside the model: {snapshot.outside}"
        if snapshot.stationary:
            limit = max(self._settings.stationary_speed_m_s, _MIN_MODEL_SPEED_M_S)
            return f"stationary: |V_x| = {abs(snapshot.inputs['speed']):.3g} m/s below {limit:g} m/s"
        r = results
        margin = "no alpha_c (gamma >= 0)" if r["margin_rad"] is None else f"|alpha| - alpha_c = {1e3 * r['margin_rad']:+.2f} mrad"
        if r["unstable"]:
            verdict = f"{r['predicted_mode']} unstable at {r['predicted_frequency_hz']:.0f} Hz, {r['max_growth_rate_db_s']:+.3g} dB/s"
        else:
            verdict = f"stable, max growth {r['max_growth_rate_db_s']:+.3g} dB/s"
        return f"risk {r['risk']:.2f}, {margin}, {verdict}"

    # -- parameters -----------------------------------------------------------------------

    def _derive(self, values: dict[str, Any]) -> _Settings:
        ranges = {name: (values[f"inputs.{name}.min"], values[f"inputs.{name}.max"]) for name in INPUTS}
        table_low, table_high = self.wheel.offset_range_m
        offset_low, offset_high = max(ranges["lateral_offset"][0], table_low), min(ranges["lateral_offset"][1], table_high)
        if offset_low > offset_high:
            raise ParameterError(f"inputs.lateral_offset.min/max do not overlap the wheel's offsets [{table_low}, {table_high}] m")
        ranges["lateral_offset"] = (offset_low, offset_high)
        if not table_low <= values["operating.lateral_offset_m"] <= table_high:
            raise ParameterError(f"operating.lateral_offset_m must be within the wheel's offsets [{table_low}, {table_high}] m")
        rate = values["monitor.max_rate_hz"]
        return _Settings(
            ranges=ranges,
            fallback={name: values[parameter] for name, parameter in _FALLBACK.items()},
            stale_timeout_s=values["monitor.stale_timeout_s"],
            stationary_speed_m_s=values["monitor.stationary_speed_m_s"],
            min_period_s=1.0 / rate if rate > 0 else 0.0,
            analysis_method=values["analysis.method"],
            risk_method=values["risk.method"],
            draws=FrictionDraws(self._unit_points, values["risk.mu_s_range"], values["risk.gamma_range_s_per_m"])
            if values["risk.samples"]
            else None,
            thresholds=Thresholds(values["status.warn_on"], values["status.warn_off"], values["status.error_on"], values["status.error_off"]),
            hold_s=values["status.min_hold_s"],
        )
