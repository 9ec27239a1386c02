"""Synthetic curve-run recordings (``squeal-ros make-bag``): the sample bags in ``bags/``.

A run (:class:`~squeal_ros.offline.curve_run.CurveRun`) is sampled as the sensors of a
vehicle would record it — angle of attack and wheel load at 100 Hz, speed in a
nav_msgs/Odometry at 50 Hz, a GNSS fix at 1 Hz — with seeded Gaussian noise, a small
transport latency (log time = stamp + latency) and one dropout of the angle-of-attack
sensor in the curve. Topics, types, field paths and scale factors are those of the
parameter file, so the monitor and the replay read the bag with no options.

The observed-squeal reference (std_msgs/Bool on ``validation.topic``) comes from the
nonlinear model, eq. (9): at check instants along the run the wheel's operating point is
simulated (all instants in one batch, :func:`~squeal_ros.model.timedomain.simulate_batch`)
from a small seed vibration (the paper's initial condition scaled by ``seed_fraction``:
surface roughness), for as long as the wheel has been linearly unstable without a break
up to that instant (at most ``max_growth_s``); squeal is observed when the simulated
level of v_y has reached ``audible_level_db`` by then. So a short curve, or the slow
growth just past α_c, gives no squeal even where the linear criterion says unstable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..bag import Rosbag2Writer
from ..model.contact import ContactLaw
from ..model.reference import OperatingPoint
from ..model.stability import analyse_batch
from ..model.timedomain import initial_velocities, simulate_batch
from ..model.wheel import ModalBasis
from .curve_run import CurveRun, RunProfile

__all__ = ["SensorSetup", "ObservedSqueal", "observed_squeal", "write_run_bag"]

START_TIME_NS = 1_780_300_800_000_000_000  # 2026-06-01T08:00:00Z: recordings start here
EARTH_RADIUS_M = 6.371e6


@dataclass(frozen=True)
class SensorSetup:
    """Rates (Hz), noise (SI, standard deviations) and the dropout of the recording."""

    alpha_rate_hz: float = 100.0
    load_rate_hz: float = 100.0
    odometry_rate_hz: float = 50.0
    observed_rate_hz: float = 10.0
    position_rate_hz: float = 1.0
    alpha_noise_rad: float = 2e-4
    load_noise_fraction: float = 0.01
    speed_noise_m_s: float = 0.02
    latency_s: float = 0.002
    dropout_s: float = 1.0  # angle-of-attack sensor silent this long, in the middle of the curve
    origin_lat_deg: float = 48.8566
    origin_lon_deg: float = 2.3522


@dataclass(frozen=True)
class ObservedSqueal:
    """Observed squeal at check instants: ``time_s``, ``observed`` (bool), ``level_db`` (dB re 1e-9 m/s)."""

    time_s: np.ndarray
    observed: np.ndarray
    level_db: np.ndarray


def observed_squeal(
    profile: RunProfile,
    wheel: ModalBasis,
    contact: ContactLaw,
    base: OperatingPoint,
    check_period_s: float = 0.2,
    max_growth_s: float = 1.5,
    seed_fraction: float = 1e-3,
    audible_level_db: float = 120.0,
) -> ObservedSqueal:
    """The nonlinear model's verdict along the run (see the module docstring)."""
    times = np.arange(0.0, profile.time_s[-1], check_period_s)
    alpha, speed, load = (np.interp(times, profile.time_s, x) for x in (profile.alpha_rad, profile.speed_m_s, profile.load_n))
    linear = analyse_batch(wheel, contact, alpha, speed, load, base.mu_s, base.gamma_s_per_m, base.lateral_offset_m).unstable
    elapsed = np.zeros_like(times)
    for k in range(len(times)):
        elapsed[k] = (elapsed[k - 1] if k and linear[k - 1] else 0.0) + check_period_s if linear[k] else 0.0
    levels = np.full(times.shape, -np.inf)
    checks = np.flatnonzero(linear)
    if checks.size:
        points = [replace(base, alpha_rad=float(alpha[k]), speed_m_s=float(speed[k]), load_n=float(load[k])) for k in checks]
        seeds = [seed_fraction * initial_velocities(wheel, p, "paper") for p in points]
        duration = min(float(elapsed.max()), max_growth_s)
        for k, result in zip(checks, simulate_batch(wheel, contact, points, duration, seeds)):
            levels[k] = np.interp(min(elapsed[k], duration), result.window_time_s, result.level_db)
    return ObservedSqueal(times, levels >= audible_level_db, levels)


def _nested(field_path: str, value) -> dict:
    """{"a": {"b": value}} for "a.b" (the message shape :func:`squeal_ros.bag.messages.encode` takes)."""
    message = value
    for part in reversed(field_path.split(".")):
        message = {part: message}
    return message


def _track_positions(run: CurveRun, position_m):
    """Planar (east, north) coordinates (m) of the track at distances ``position_m`` from its start."""
    grid = np.linspace(0.0, run.length_m, 4001)
    heading = np.concatenate([[0.0], np.cumsum(np.diff(grid) * run.curvature_fraction(grid[1:]) / run.radius_m)])
    east = np.concatenate([[0.0], np.cumsum(np.diff(grid) * np.cos(heading[1:]))])
    north = np.concatenate([[0.0], np.cumsum(np.diff(grid) * np.sin(heading[1:]))])
    return np.interp(position_m, grid, east), np.interp(position_m, grid, north)


def write_run_bag(
    path,
    run: CurveRun,
    values: dict,
    wheel: ModalBasis,
    contact: ContactLaw,
    seed: int = 0,
    sensors: SensorSetup = SensorSetup(),
    start_time_ns: int = START_TIME_NS,
    check_period_s: float = 0.2,
    max_growth_s: float = 1.5,
) -> dict:
    """Write the run as a rosbag2 directory at ``path``; returns a small description of what was written."""
    rng = np.random.default_rng(seed)
    profile = run.profile(max(sensors.alpha_rate_hz, sensors.load_rate_hz, sensors.odometry_rate_hz))
    base = OperatingPoint(mu_s=values["friction.mu_s"], gamma_s_per_m=values["friction.gamma_s_per_m"],
                          lateral_offset_m=values["operating.lateral_offset_m"])
    observed = observed_squeal(profile, wheel, contact, base, check_period_s, max_growth_s)
    duration = float(profile.time_s[-1])
    curve_start = float(np.interp(run.straight_length_m + run.transition_length_m, profile.position_m, profile.time_s))
    curve_end = float(np.interp(run.length_m - run.straight_length_m - run.transition_length_m, profile.position_m, profile.time_s))
    dropout = (0.5 * (curve_start + curve_end), 0.5 * (curve_start + curve_end) + sensors.dropout_s)

    def times(rate):
        return np.arange(0.0, duration, 1.0 / rate)

    def at(t, series):
        return np.interp(t, profile.time_s, series)

    streams = {}  # topic -> (type, stamps s, message values)
    for name, rate, series, noise in (
        ("alpha", sensors.alpha_rate_hz, profile.alpha_rad, lambda n: sensors.alpha_noise_rad * rng.standard_normal(n)),
        ("load", sensors.load_rate_hz, profile.load_n, lambda n: sensors.load_noise_fraction * run.static_load_n * rng.standard_normal(n)),
        ("speed", sensors.odometry_rate_hz, profile.speed_m_s, lambda n: sensors.speed_noise_m_s * rng.standard_normal(n)),
    ):
        t = times(rate)
        if name == "alpha":
            t = t[(t < dropout[0]) | (t >= dropout[1])]
        measured = (at(t, series) + noise(t.size)) / values[f"inputs.{name}.scale"]
        streams["/" + values[f"inputs.{name}.topic"].lstrip("/")] = (
            values[f"inputs.{name}.type"], t, [_nested(values[f"inputs.{name}.field"], float(v)) for v in measured]
        )
    speed_topic = "/" + values["inputs.speed.topic"].lstrip("/")
    if values["inputs.speed.type"] == "nav_msgs/msg/Odometry":  # the odometry also carries the position along the track
        kind, t, messages = streams[speed_topic]
        for message, s in zip(messages, at(t, profile.position_m)):
            message.setdefault("pose", {})["pose"] = {"position": {"x": float(s)}}
            message["header"] = {"frame_id": "odom"}
        streams[speed_topic] = (kind, t, messages)
    if values["validation.topic"]:
        t = times(sensors.observed_rate_hz)
        heard = observed.observed[np.clip(np.searchsorted(observed.time_s, t, side="right") - 1, 0, None)]
        streams["/" + values["validation.topic"].lstrip("/")] = ("std_msgs/msg/Bool", t, [{"data": bool(h)} for h in heard])
    if values["position.topic"] and values["position.type"] == "sensor_msgs/msg/NavSatFix":
        t = times(sensors.position_rate_hz)
        east, north = _track_positions(run, at(t, profile.position_m))
        lat = sensors.origin_lat_deg + np.degrees(north / EARTH_RADIUS_M)
        lon = sensors.origin_lon_deg + np.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(sensors.origin_lat_deg))))
        streams["/" + values["position.topic"].lstrip("/")] = (
            "sensor_msgs/msg/NavSatFix", t, [{"latitude": float(a), "longitude": float(b), "altitude": 35.0} for a, b in zip(lat, lon)]
        )
    latency_ns = int(round(sensors.latency_s * 1e9))
    with Rosbag2Writer(path, compression="zstd") as writer:
        for topic, (kind, _t, _m) in streams.items():
            writer.add_topic(topic, kind)
        events = sorted((int(round(stamp * 1e9)), topic, i) for topic, (_k, t, _m) in streams.items() for i, stamp in enumerate(t))
        for stamp_ns, topic, i in events:
            kind, _t, messages = streams[topic]
            message = messages[i]
            if kind not in ("std_msgs/msg/Float64", "std_msgs/msg/Float32", "std_msgs/msg/Bool"):
                message = dict(message, header=dict(message.get("header", {}), stamp=start_time_ns + stamp_ns))
            writer.write(topic, start_time_ns + stamp_ns + latency_ns, message)
    return {
        "duration_s": duration,
        "curve_s": [curve_start, curve_end],
        "dropout_s": list(dropout),
        "max_alpha_rad": float(profile.alpha_rad.max()),
        "observed_squeal_s": float(observed.observed.sum() * check_period_s),
        "topics": {topic: (kind, len(t)) for topic, (kind, t, _m) in streams.items()},
    }
