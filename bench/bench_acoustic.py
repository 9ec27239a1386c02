"""Benchmark of the squeal detector (:mod:`squeal_ros.acoustic`) on one core, at 16 kHz by default.

Real-time factor = seconds of audio analysed per second of wall time, for the chunk sizes the
replay and the node use (median of ``--repeats`` runs over ``--seconds`` of audio: rolling-like
noise with a squeal in the middle third):

* ``push`` per 0.1 s message (the node: one call per audio message);
* ``push_many`` of 50 messages (the replay of a bag: one spectrogram per 5 s stretch);
* ``push`` of 10 s blocks (a long WAV file).

Also the latency of one ``push`` of a 0.1 s frame (median and p99 in µs): what an audio callback
of the node costs. Goal: ≥ 200× real time at 16 kHz.

    PYTHONPATH=. taskset -c 0 python bench/bench_acoustic.py
        [--rate 16000] [--seconds 120] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.signal import butter, sosfilt

from squeal_ros.acoustic import DetectorSettings, SquealDetector


def audio(rate: float, seconds: float) -> np.ndarray:
    rng = np.random.default_rng(0)
    n = int(rate * seconds)
    noise = (
        sosfilt(
            butter(1, [300, 3000], btype="bandpass", fs=rate, output="sos"), rng.standard_normal(n)
        )
        * 0.01
    )
    t = np.arange(n) / rate
    squeal = 0.05 * np.sin(2 * np.pi * 1154.0 * t) * ((t > seconds / 3) & (t < 2 * seconds / 3))
    return noise + squeal


def run(settings, signal, chunk, per_call):
    """Wall time (s) to analyse ``signal`` in chunks of ``chunk`` samples, ``per_call`` chunks per
    call."""
    detector = SquealDetector(settings)
    chunks = [signal[i : i + chunk] for i in range(0, len(signal), chunk)]
    rate = settings.sample_rate_hz
    ends = [(i + len(c) - 1) / rate for i, c in zip(range(0, len(signal), chunk), chunks)]
    start = time.perf_counter()
    if per_call == 1:
        for c, e in zip(chunks, ends):
            detector.push(c, e)
    else:
        for k in range(0, len(chunks), per_call):
            detector.push_many(chunks[k : k + per_call], ends[k : k + per_call])
    elapsed = time.perf_counter() - start
    assert len(detector.finish()) == 1, "the squeal in the middle third must be the one detection"
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=16000.0)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    settings = DetectorSettings(sample_rate_hz=args.rate)
    signal = audio(args.rate, args.seconds)
    message = int(0.1 * args.rate)
    print(
        f"{args.seconds:g} s of audio at {args.rate:g} Hz, frame {settings.frame_s} s, "
        f"hop {settings.hop_samples / args.rate} s"
    )
    for label, chunk, per_call in (
        ("push, 0.1 s messages (node)", message, 1),
        ("push_many, 50 messages (bag replay)", message, 50),
        ("push, 10 s blocks (WAV)", int(10 * args.rate), 1),
    ):
        times = [run(settings, signal, chunk, per_call) for _ in range(args.repeats)]
        print(
            f"{label:40s} {args.seconds / np.median(times):8.0f}x real time "
            f"(median of {args.repeats})"
        )
    detector = SquealDetector(settings)
    latencies = []
    for i in range(0, len(signal), message):
        start = time.perf_counter()
        detector.push(signal[i : i + message])
        latencies.append(time.perf_counter() - start)
    latencies = 1e6 * np.array(latencies)
    print(
        f"{'one push of a 0.1 s frame':40s} median {np.median(latencies):6.0f} us, "
        f"p99 {np.percentile(latencies, 99):6.0f} us"
    )


if __name__ == "__main__":
    main()
