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

__all__ = [
    "Microphone",
    "SensorSetup",
    "ObservedSqueal",
    "microphone_pressure",
    "observed_squeal",
    "write_run_bag",
]

AUDIO_WRITE_TYPES = ("std_msgs/msg/Int16MultiArray", "std_msgs/msg/Float32MultiArray")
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
    """Observed squeal at check instants: ``time_s``, ``observed`` (bool), ``level_db`` (rms of
    v_y, dB re 1e-9 m/s) and the simulated vibration's ``harmonics`` per instant ((frequency Hz,
    level dB re the fundamental), fundamental first; empty where the wheel is linearly stable)."""

    time_s: np.ndarray
    observed: np.ndarray
    level_db: np.ndarray
    harmonics: tuple = ()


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
    alpha, speed, load = (
        np.interp(times, profile.time_s, x)
        for x in (profile.alpha_rad, profile.speed_m_s, profile.load_n)
    )
    linear = analyse_batch(
        wheel, contact, alpha, speed, load, base.mu_s, base.gamma_s_per_m, base.lateral_offset_m
    ).unstable
    elapsed = np.zeros_like(times)
    for k in range(len(times)):
        elapsed[k] = (
            (elapsed[k - 1] if k and linear[k - 1] else 0.0) + check_period_s if linear[k] else 0.0
        )
    levels = np.full(times.shape, -np.inf)
    harmonics = [()] * len(times)
    checks = np.flatnonzero(linear)
    if checks.size:
        points = [
            replace(
                base, alpha_rad=float(alpha[k]), speed_m_s=float(speed[k]), load_n=float(load[k])
            )
            for k in checks
        ]
        seeds = [seed_fraction * initial_velocities(wheel, p, "paper") for p in points]
        duration = min(float(elapsed.max()), max_growth_s)
        for k, result in zip(checks, simulate_batch(wheel, contact, points, duration, seeds)):
            levels[k] = np.interp(min(elapsed[k], duration), result.window_time_s, result.level_db)
            if result.fundamental_hz is not None:
                harmonics[k] = ((result.fundamental_hz, 0.0), *result.harmonics)
    return ObservedSqueal(times, levels >= audible_level_db, levels, tuple(harmonics))


@dataclass(frozen=True)
class Microphone:
    """A wayside microphone, the radiation model of the squealing wheel and the noise (SI units;
    levels in dB re 20 µPa at the microphone). See :func:`microphone_pressure`."""

    distance_m: float = 7.5  # from the wheel (the pass-by distance of ISO 3095)
    sample_rate_hz: float = 16000.0
    frame_s: float = 0.1  # one message per frame
    pa_per_unit: float = 20.0  # full scale ±1.0 = ±20 Pa (120 dB peak)
    radiation_efficiency: float = 1.0  # σ of the wheel's axial modes above ~1 kHz
    velocity_average: float = (
        0.5  # <v²> over the wheel face / v_y² at the contact (cos² n θ averaged)
    )
    air_density_kg_m3: float = 1.2
    sound_speed_m_s: float = 343.0
    rolling_level_db: float = (
        75.0  # rolling noise at rolling_reference_speed_m_s, rising 30 dB per decade of speed
    )
    rolling_reference_speed_m_s: float = 80.0 / 3.6
    rolling_band_hz: tuple[float, float] = (
        300.0,
        3000.0,
    )  # its broad hump (second-order band-pass)
    sensor_noise_db: float = 35.0  # white: microphone self-noise and converter

    def pressure_per_velocity(self, wheel_radius_m: float) -> float:
        """p_rms / v_y,rms (Pa s/m): ρc √(σ β S / (2π)) / r for a wheel face of area S = π R²."""
        area = math.pi * wheel_radius_m**2
        return (
            self.air_density_kg_m3
            * self.sound_speed_m_s
            * math.sqrt(self.radiation_efficiency * self.velocity_average * area / (2 * math.pi))
            / self.distance_m
        )


def microphone_pressure(
    observed: ObservedSqueal,
    profile: RunProfile,
    microphone: Microphone,
    wheel_radius_m: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(time s, sound pressure Pa) at the microphone along the run.

    **Squeal.** The wheel's lateral velocity at the contact, v_y(t), is the nonlinear model's
    (eq. 9, :func:`observed_squeal`): its rms level at each check instant (the growth from the
    seed vibration, interpolated in dB between instants) carrying the waveform of the simulated
    vibration at the latest instant — its fundamental and harmonics with their relative levels,
    held until the next instant (a change of the squealing mode is a jump), phases integrated.
    The wheel face radiates it as a plane radiator of area S = π R² with radiation efficiency σ
    into a half space (the ground is rigid and the wheel is close to it): W = ρc S σ <v²>,
    <v²> = β v_y², p² = ρc W / (2π r²), so p(t) = ρc √(σ β S / (2π)) v_y(t − r/c) / r.
    Assumptions: far field (r ≫ R), σ constant (true above the coincidence of the wheel's axial
    modes, ~1 kHz), one wheel, no directivity, Doppler shift, air absorption or the other wheels;
    the microphone stands still beside the wheel (the distance does not change along the run).

    **Rolling noise**: band-limited random noise (second-order band-pass over ``rolling_band_hz``)
    at ``rolling_level_db`` + 30 lg(V / V_ref), V the speed along the run. **Sensor noise**: white
    at ``sensor_noise_db``. Both are seeded from ``rng``.
    """
    from scipy.signal import butter, sosfilt

    rate = microphone.sample_rate_hz
    time = np.arange(0.0, float(profile.time_s[-1]), 1.0 / rate)
    with_tone = (
        np.array([bool(h) for h in observed.harmonics])
        if observed.harmonics
        else np.zeros(len(observed.time_s), bool)
    )
    squeal = np.zeros_like(time)
    if with_tone.any():
        order = max(len(h) for h in observed.harmonics)
        instants = observed.time_s[with_tone]
        table = [
            h + ((np.nan, -np.inf),) * (order - len(h))
            for h, keep in zip(observed.harmonics, with_tone)
            if keep
        ]
        frequency = np.array([[f for f, _ in row] for row in table])  # (instants, harmonics)
        gain = np.array([[10.0 ** (db / 20.0) for _, db in row] for row in table])
        waveform = np.zeros_like(time)
        power = np.zeros_like(time)
        for h in range(order):
            present = np.isfinite(frequency[:, h]) & (frequency[:, h] < 0.45 * rate)
            if not present.any():
                continue
            latest = np.clip(
                np.searchsorted(instants, time, side="right") - 1, 0, None
            )  # held: a change of mode is a jump
            f_h = np.where(present, frequency[:, h], 0.0)[latest]
            g_h = np.where(present, gain[:, h], 0.0)[latest]
            waveform += g_h * np.sin(2 * np.pi * np.cumsum(f_h) / rate)
            power += 0.5 * g_h**2
        level_db = np.interp(
            time, observed.time_s, np.where(np.isfinite(observed.level_db), observed.level_db, 0.0)
        )
        velocity = 1e-9 * 10.0 ** (level_db / 20.0) * waveform / np.sqrt(np.maximum(power, 1e-30))
        delay = int(round(microphone.distance_m / microphone.sound_speed_m_s * rate))
        squeal[delay:] = (
            microphone.pressure_per_velocity(wheel_radius_m) * velocity[: len(time) - delay]
        )
    band = butter(1, microphone.rolling_band_hz, btype="bandpass", fs=rate, output="sos")
    rolling = sosfilt(band, rng.standard_normal(len(time)))
    speed = np.abs(np.interp(time, profile.time_s, profile.speed_m_s))
    rolling_db = microphone.rolling_level_db + 30.0 * np.log10(
        np.maximum(speed, 0.1) / microphone.rolling_reference_speed_m_s
    )
    rolling *= 20e-6 * 10.0 ** (rolling_db / 20.0) / np.sqrt(np.mean(rolling**2))
    sensor = 20e-6 * 10.0 ** (microphone.sensor_noise_db / 20.0) * rng.standard_normal(len(time))
    return time, squeal + rolling + sensor


def _audio_stream(
    observed, profile, microphone: Microphone, values: dict, wheel_radius_m: float, seed: int
):
    """(type, log stamps s, messages, description) of the microphone topic: frames of ``frame_s``
    stamped with their last sample, Int16MultiArray or Float32MultiArray as
    ``validation.audio.type``."""
    type_name = values["validation.audio.type"]
    if type_name not in AUDIO_WRITE_TYPES:
        raise ValueError(
            f"make-bag --audio writes {' or '.join(AUDIO_WRITE_TYPES)}, "
            f"not validation.audio.type = {type_name}"
        )
    time, pressure = microphone_pressure(
        observed, profile, microphone, wheel_radius_m, np.random.default_rng([seed, 1])
    )
    units = pressure / microphone.pa_per_unit
    clipped = int(np.count_nonzero(np.abs(units) > 1.0))
    units = np.clip(units, -1.0, 1.0)
    size = int(round(microphone.frame_s * microphone.sample_rate_hz))
    count = len(units) // size
    frames = units[: count * size].reshape(count, size)
    frames = (
        np.round(frames * 32767).astype(np.int16)
        if type_name == AUDIO_WRITE_TYPES[0]
        else frames.astype(np.float32)
    )
    stamps = time[size - 1 : count * size : size]
    description = {
        "topic": "/" + values["validation.audio.topic"].lstrip("/"),
        "type": type_name,
        "sample_rate_hz": microphone.sample_rate_hz,
        "frames": count,
        "clipped_samples": clipped,
        "distance_m": microphone.distance_m,
        "pa_per_unit": microphone.pa_per_unit,
        "peak_level_db": float(20 * np.log10(np.max(np.abs(pressure)) / math.sqrt(2) / 20e-6)),
    }
    return type_name, stamps, [{"data": frame} for frame in frames], description


def _nested(field_path: str, value) -> dict:
    """{"a": {"b": value}} for "a.b" (the message shape :func:`squeal_ros.bag.messages.encode`
    takes)."""
    message = value
    for part in reversed(field_path.split(".")):
        message = {part: message}
    return message


def _track_positions(run: CurveRun, position_m):
    """Planar (east, north) coordinates (m) of the track at distances ``position_m`` from its
    start."""
    grid = np.linspace(0.0, run.length_m, 4001)
    heading = np.concatenate(
        [[0.0], np.cumsum(np.diff(grid) * run.curvature_fraction(grid[1:]) / run.radius_m)]
    )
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
    microphone: Microphone | None = None,
) -> dict:
    """Write the run as a rosbag2 directory at ``path``; returns a small description of what was
    written.

    With ``microphone``, the bag also carries the sound at it on ``validation.audio.topic``
    (:func:`microphone_pressure`), from a noise stream of its own (the other topics are
    unchanged)."""
    rng = np.random.default_rng(seed)
    profile = run.profile(
        max(sensors.alpha_rate_hz, sensors.load_rate_hz, sensors.odometry_rate_hz)
    )
    base = OperatingPoint(
        mu_s=values["friction.mu_s"],
        gamma_s_per_m=values["friction.gamma_s_per_m"],
        lateral_offset_m=values["operating.lateral_offset_m"],
    )
    observed = observed_squeal(profile, wheel, contact, base, check_period_s, max_growth_s)
    duration = float(profile.time_s[-1])
    curve_start = float(
        np.interp(
            run.straight_length_m + run.transition_length_m, profile.position_m, profile.time_s
        )
    )
    curve_end = float(
        np.interp(
            run.length_m - run.straight_length_m - run.transition_length_m,
            profile.position_m,
            profile.time_s,
        )
    )
    dropout = (
        0.5 * (curve_start + curve_end),
        0.5 * (curve_start + curve_end) + sensors.dropout_s,
    )

    def times(rate):
        return np.arange(0.0, duration, 1.0 / rate)

    def at(t, series):
        return np.interp(t, profile.time_s, series)

    streams = {}  # topic -> (type, stamps s, message values)
    for name, rate, series, noise in (
        (
            "alpha",
            sensors.alpha_rate_hz,
            profile.alpha_rad,
            lambda n: sensors.alpha_noise_rad * rng.standard_normal(n),
        ),
        (
            "load",
            sensors.load_rate_hz,
            profile.load_n,
            lambda n: sensors.load_noise_fraction * run.static_load_n * rng.standard_normal(n),
        ),
        (
            "speed",
            sensors.odometry_rate_hz,
            profile.speed_m_s,
            lambda n: sensors.speed_noise_m_s * rng.standard_normal(n),
        ),
    ):
        t = times(rate)
        if name == "alpha":
            t = t[(t < dropout[0]) | (t >= dropout[1])]
        measured = (at(t, series) + noise(t.size)) / values[f"inputs.{name}.scale"]
        streams["/" + values[f"inputs.{name}.topic"].lstrip("/")] = (
            values[f"inputs.{name}.type"],
            t,
            [_nested(values[f"inputs.{name}.field"], float(v)) for v in measured],
        )
    speed_topic = "/" + values["inputs.speed.topic"].lstrip("/")
    if (
        values["inputs.speed.type"] == "nav_msgs/msg/Odometry"
    ):  # the odometry also carries the position along the track
        kind, t, messages = streams[speed_topic]
        for message, s in zip(messages, at(t, profile.position_m)):
            message.setdefault("pose", {})["pose"] = {"position": {"x": float(s)}}
            message["header"] = {"frame_id": "odom"}
        streams[speed_topic] = (kind, t, messages)
    if values["validation.topic"]:
        t = times(sensors.observed_rate_hz)
        heard = observed.observed[
            np.clip(np.searchsorted(observed.time_s, t, side="right") - 1, 0, None)
        ]
        streams["/" + values["validation.topic"].lstrip("/")] = (
            "std_msgs/msg/Bool",
            t,
            [{"data": bool(h)} for h in heard],
        )
    if values["position.topic"] and values["position.type"] == "sensor_msgs/msg/NavSatFix":
        t = times(sensors.position_rate_hz)
        east, north = _track_positions(run, at(t, profile.position_m))
        lat = sensors.origin_lat_deg + np.degrees(north / EARTH_RADIUS_M)
        lon = sensors.origin_lon_deg + np.degrees(
            east / (EARTH_RADIUS_M * math.cos(math.radians(sensors.origin_lat_deg)))
        )
        streams["/" + values["position.topic"].lstrip("/")] = (
            "sensor_msgs/msg/NavSatFix",
            t,
            [
                {"latitude": float(a), "longitude": float(b), "altitude": 35.0}
                for a, b in zip(lat, lon)
            ],
        )
    audio = None
    if microphone is not None:
        *stream, audio = _audio_stream(
            observed, profile, microphone, values, values["contact.wheel_rolling_radius_m"], seed
        )
        streams[audio["topic"]] = tuple(stream)
    latency_ns = int(round(sensors.latency_s * 1e9))
    with Rosbag2Writer(path, compression="zstd") as writer:
        for topic, (kind, _t, _m) in streams.items():
            writer.add_topic(topic, kind)
        events = sorted(
            (int(round(stamp * 1e9)), topic, i)
            for topic, (_k, t, _m) in streams.items()
            for i, stamp in enumerate(t)
        )
        for stamp_ns, topic, i in events:
            kind, _t, messages = streams[topic]
            message = messages[i]
            if kind not in (
                "std_msgs/msg/Float64",
                "std_msgs/msg/Float32",
                "std_msgs/msg/Bool",
                *AUDIO_WRITE_TYPES,
            ):
                message = dict(
                    message, header=dict(message.get("header", {}), stamp=start_time_ns + stamp_ns)
                )
            writer.write(topic, start_time_ns + stamp_ns + latency_ns, message)
    return {
        "duration_s": duration,
        "curve_s": [curve_start, curve_end],
        "dropout_s": list(dropout),
        "max_alpha_rad": float(profile.alpha_rad.max()),
        "observed_squeal_s": float(observed.observed.sum() * check_period_s),
        "topics": {topic: (kind, len(t)) for topic, (kind, t, _m) in streams.items()},
        **({"audio": audio} if audio else {}),
    }
