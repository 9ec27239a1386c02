"""The squeal detector against signals whose answer is known by construction."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import butter, sosfilt

from squeal_ros.acoustic import (
    AudioCheck,
    DetectorSettings,
    SquealDetector,
    check_frame,
    critical_bandwidth_hz,
)
from squeal_ros.acoustic.detector import prominence_criterion_db

RATE = 16000
SETTINGS = DetectorSettings(sample_rate_hz=RATE)


def run(signal, settings=SETTINGS, chunk=1600):
    """Push ``signal`` in chunks; (concatenated frame arrays by name, episodes)."""
    detector = SquealDetector(settings)
    parts = [detector.push(signal[i : i + chunk]) for i in range(0, len(signal), chunk)]
    frames = {
        name: np.concatenate([getattr(p, name) for p in parts])
        for name in ("time_s", "tonal", "frequency_hz", "level_db", "prominence_db", "squeal")
    }
    return frames, detector.finish()


def band_edges(f0):
    """Independent construction of the three ECMA-418-1 bands around f0 (bisection, not fixed
    point)."""
    width = critical_bandwidth_hz(f0)
    f1 = (-width + math.sqrt(width**2 + 4 * f0**2)) / 2
    f2 = f1 + width

    def adjoining(edge, direction):
        lo, hi = (
            1.0,
            (0.999 * edge if direction < 0 else 5000.0),
        )  # width of the adjoining band: |w - Δf_c(√(edge (edge ± w)))| = 0
        for _ in range(100):
            w = 0.5 * (lo + hi)
            if w - critical_bandwidth_hz(math.sqrt(edge * (edge + direction * w))) > 0:
                hi = w
            else:
                lo = w
        return edge + direction * w

    return adjoining(f1, -1), f1, f2, adjoining(f2, +1)


def tone_amplitude(f0, prominence_db, noise_power_in):
    """Amplitude of a sine at f0 whose prominence ratio over noise (power in a band:
    noise_power_in(a, b)) is prominence_db."""
    low, f1, f2, high = band_edges(f0)
    sides = 0.5 * (noise_power_in(low, f1) + noise_power_in(f2, high))
    tone_power = 10 ** (prominence_db / 10) * sides - noise_power_in(f1, f2)
    return math.sqrt(2 * tone_power)


def white(seconds, rms, seed):
    return rms * np.random.default_rng(seed).standard_normal(int(seconds * RATE))


def pink(seconds, seed):
    """Noise with power density 1/f (Hz) per Hz, normalised so that the power in [a, b] is
    ln(b/a)."""
    n = int(seconds * RATE)
    spectrum = np.fft.rfft(np.random.default_rng(seed).standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / RATE)
    spectrum[0] = 0
    spectrum[1:] /= np.sqrt(f[1:])
    x = np.fft.irfft(spectrum, n)
    # white noise of unit variance has density 2/RATE per Hz (one-sided); shaped by 1/f it is
    # 2/(RATE f)
    return x * math.sqrt(RATE / 2)


def sine(seconds, frequency, amplitude, start=0.0, stop=None):
    t = np.arange(int(seconds * RATE)) / RATE
    on = (t >= start) & (t < (seconds if stop is None else stop))
    return amplitude * np.sin(2 * np.pi * frequency * t + 0.3) * on


@pytest.mark.parametrize("f0", [1000.0, 1154.0, 2513.7, 650.0])
@pytest.mark.parametrize("margin_db, detected", [(5.0, True), (-5.0, False)])
def test_tone_in_white_noise_detected_by_threshold(f0, margin_db, detected):
    rms = 0.01
    density = rms**2 / (RATE / 2)  # power per Hz of white noise (one-sided)
    target = float(prominence_criterion_db(f0)) + margin_db
    amplitude = tone_amplitude(f0, target, lambda a, b: density * (b - a))
    frames, episodes = run(sine(3.0, f0, amplitude) + white(3.0, rms, 1))
    assert (len(episodes) == 1) is detected
    if detected:
        assert abs(episodes[0].frequency_hz - f0) < 0.002 * f0
        assert (
            np.nanmax(np.abs(frames["frequency_hz"] - f0)) < 0.002 * f0
        )  # every frame, not just the median
        assert abs(np.nanmedian(frames["prominence_db"]) - target) < 1.0
    else:
        assert frames["tonal"].mean() < 0.05


@pytest.mark.parametrize("f0", [480.0, 1000.0, 3300.0])
@pytest.mark.parametrize("margin_db, detected", [(5.0, True), (-5.0, False)])
def test_tone_in_pink_noise_detected_by_threshold(f0, margin_db, detected):
    scale = 1e-3
    target = float(prominence_criterion_db(f0)) + margin_db
    amplitude = tone_amplitude(f0, target, lambda a, b: scale**2 * math.log(b / a))
    frames, episodes = run(sine(3.0, f0, amplitude) + scale * pink(3.0, 2))
    assert (len(episodes) == 1) is detected
    if detected:
        assert abs(episodes[0].frequency_hz - f0) < 0.002 * f0


def test_interpolated_frequency_better_than_0p2_percent_at_1khz():
    errors = []
    for f0 in np.linspace(995.0, 1005.0, 23):  # across a whole bin (10 Hz)
        frames, _ = run(sine(1.0, f0, 0.1) + white(1.0, 1e-3, 3))
        errors.append(np.nanmax(np.abs(frames["frequency_hz"] - f0)) / f0)
    assert max(errors) < 0.002


def test_level_in_db_re_20_micropascal_when_calibrated_else_dbfs():
    amplitude, pa_per_unit = 0.2, 10.0  # 2 Pa peak: 1.414 Pa rms, 97.0 dB SPL
    calibrated = DetectorSettings(sample_rate_hz=RATE, pa_per_unit=pa_per_unit)
    _, episodes = run(sine(2.0, 1500.0, amplitude) + white(2.0, 1e-4, 4), calibrated)
    assert episodes[0].level_db == pytest.approx(
        20 * math.log10(amplitude * pa_per_unit / math.sqrt(2) / 20e-6), abs=0.2
    )
    _, episodes = run(sine(2.0, 1500.0, amplitude) + white(2.0, 1e-4, 4))
    assert episodes[0].level_db == pytest.approx(
        20 * math.log10(amplitude), abs=0.2
    )  # dBFS: full-scale sine = 0


def test_ten_minutes_of_rolling_noise_give_no_detection():
    """Broadband noise shaped like rolling noise (pink, a broad hump around 1 kHz, slowly
    modulated)."""
    detector = SquealDetector(SETTINGS)
    hump = butter(1, [600, 2000], btype="bandpass", fs=RATE, output="sos")
    state = np.zeros((hump.shape[0], 2))
    block = 10.0
    for k in range(60):
        noise = pink(block, 100 + k) * 1e-3
        shaped, state = sosfilt(hump, noise, zi=state)
        t = np.arange(len(noise)) / RATE + k * block
        frames = detector.push((noise + 3 * shaped) * (1 + 0.5 * np.sin(2 * np.pi * 0.3 * t)))
        assert not frames.squeal.any()
    assert detector.finish() == []


def test_episode_edges_within_one_frame():
    start, stop = 1.234, 3.567
    frames, episodes = run(sine(5.0, 1154.0, 0.05, start, stop) + white(5.0, 0.005, 5))
    assert len(episodes) == 1
    hop_s = SETTINGS.hop_samples / RATE
    assert abs(episodes[0].start_s - start) <= hop_s
    assert abs(episodes[0].end_s - stop) <= hop_s


def test_fundamental_and_harmonic_give_the_fundamental():
    """0L3 at 1154 Hz with its second harmonic 6 dB stronger, and its third."""
    for harmonic, gain in ((2, 2.0), (3, 1.5)):
        signal = (
            sine(2.0, 1154.0, 0.02)
            + sine(2.0, harmonic * 1154.0, gain * 0.02)
            + white(2.0, 0.002, 6)
        )
        _, episodes = run(signal)
        assert len(episodes) == 1
        assert episodes[0].frequency_hz == pytest.approx(1154.0, rel=0.002)


def test_a_lone_tone_above_another_is_not_taken_for_a_harmonic():
    signal = sine(2.0, 1000.0, 0.02) + sine(2.0, 1733.0, 0.04) + white(2.0, 0.002, 7)
    _, episodes = run(signal)
    assert episodes[0].frequency_hz == pytest.approx(1733.0, rel=0.002)


def test_minimum_duration():
    noise = white(3.0, 0.002, 8)
    _, short = run(sine(3.0, 2000.0, 0.05, 1.0, 1.0 + 0.6 * SETTINGS.min_duration_s) + noise)
    _, long = run(sine(3.0, 2000.0, 0.05, 1.0, 1.0 + 2.0 * SETTINGS.min_duration_s) + noise)
    assert short == [] and len(long) == 1


def test_results_do_not_depend_on_the_chunking():
    signal = sine(4.0, 1154.0, 0.05, 1.0, 3.0) + white(4.0, 0.005, 9)
    reference, episodes = run(signal, chunk=len(signal))
    for chunk in (1, 777, 1600, 20000):
        frames, again = run(signal, chunk=chunk) if chunk > 1 else run(signal[:4000], chunk=1)
        n = len(frames["time_s"])
        for name, values in frames.items():
            np.testing.assert_allclose(values, reference[name][:n], rtol=1e-9, atol=1e-12)
        if chunk > 1:
            assert again == episodes


def test_a_gap_in_the_timeline_splits_the_run_and_is_counted():
    detector = SquealDetector(SETTINGS)
    tone = sine(1.0, 1154.0, 0.05) + white(1.0, 0.005, 10)
    detector.push(tone, end_time_s=10.0)
    detector.push(tone, end_time_s=10.0 + 1.0)  # contiguous: starts right after
    detector.push(tone, end_time_s=13.0)  # starts 1 s late: a gap
    detector.push(tone, end_time_s=11.5)  # before the last one: out of order, dropped
    episodes = detector.finish()
    assert detector.gaps == 1 and detector.out_of_order == 1
    assert len(episodes) == 2
    assert episodes[0].end_s <= 11.0 + 1e-6 and episodes[1].start_s >= 12.0 - 1e-6


def test_silence_gives_nothing():
    frames, episodes = run(np.zeros(RATE))
    assert not frames["tonal"].any() and episodes == []


def test_upper_limit_keeps_the_adjacent_band_below_nyquist():
    detector = SquealDetector(SETTINGS)
    assert 400.0 <= detector.candidates[0] * detector.bin_hz < 410.0
    assert band_edges(detector.band_high_hz)[3] <= RATE / 2
    assert band_edges(detector.band_high_hz + 2 * detector.bin_hz)[3] > RATE / 2 - detector.bin_hz
    wide = SquealDetector(DetectorSettings(sample_rate_hz=48000))
    assert wide.band_high_hz == pytest.approx(10000.0, abs=wide.bin_hz)


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"sample_rate_hz": 0.0}, "sample rate"),
        ({"frame_s": 0.0001}, "frame_s"),
        ({"band_low_hz": 9000.0}, "band"),
    ],
)
def test_invalid_settings_are_named(changes, words):
    with pytest.raises(ValueError, match=words):
        DetectorSettings(**{"sample_rate_hz": RATE, **changes})


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=50))
def test_check_frame_names_every_bad_frame(values):
    samples = np.array(values, dtype=float)
    problems = check_frame(samples)
    if not len(samples):
        assert problems == ["empty"]
    elif not np.isfinite(samples).all():
        assert problems == ["non_finite"]
    else:
        assert problems == (["clipped"] if np.abs(samples).max() >= 1.0 - 1 / 32768 else [])
    tally = AudioCheck()
    assert tally.note(problems, 0.0) == (problems in ([], ["clipped"]))


def test_check_frame_wrong_rate():
    assert check_frame(np.zeros(10), sample_rate_hz=8000, expected_rate_hz=16000) == ["wrong_rate"]


def test_live_listener_verdict_per_message():
    from squeal_ros.acoustic import LiveListener

    listener = LiveListener(SETTINGS)
    signal = sine(3.0, 1154.0, 0.05, 1.0, 2.0) + white(3.0, 0.005, 11)
    states = []
    for k in range(0, len(signal), 1600):
        if listener.on_frame(signal[k : k + 1600], 100.0 + (k + 1599) / RATE):
            states.append(
                (listener.frame_time_s - 100.0, listener.observed, listener.frequency_hz)
            )
    observed = [t for t, seen, _ in states if seen]
    assert observed[0] == pytest.approx(
        1.0 + SETTINGS.min_duration_s, abs=0.1
    )  # after the minimum duration
    assert observed[-1] == pytest.approx(2.0, abs=0.1)
    assert all(f == pytest.approx(1154.0, rel=0.002) for _, seen, f in states if seen)
    assert all(f == 0.0 for _, seen, f in states if not seen)
    assert not listener.on_frame(np.full(1600, np.nan), 103.2)
    keys = listener.diagnostics()
    assert (
        keys["audio_non_finite"] == "1"
        and keys["observed_episodes"] == "1"
        and keys["observed_squeal"] == "false"
    )
