"""``squeal-ros replay BAG --plot FILE.png``: the replay of one bag as one figure (data gathered
here, drawn by :func:`squeal_ros.plots.plot_replay`).

It reads back what the replay wrote (``<name>.assessments.csv``, ``<name>.summary.json``), runs the
detector over the audio again (the bag's topic or the WAV file) and takes the audio's short-time
spectrum with the detector's own window; times are in s from the bag's first message.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from scipy.signal import spectrogram

from ..bag import BagCorruptError
from ..bag.audio import iter_audio_frames
from .audio_input import read_wav
from .replay import SUMMARY, TABLE, BagPlan, ReplayConfig, heard_squeal

__all__ = ["plot_replay_bag", "audio_samples_on_grid"]

MAX_PLOT_S = 3600.0  # longest audio drawn (s from its start)


def audio_samples_on_grid(plan: BagPlan, rate_hz: float, start_s: float) -> np.ndarray:
    """The audio from ``start_s`` (s) on one grid of ``rate_hz``, zeros in gaps and where frames
    were bad."""
    if plan.wav is not None:
        rate, samples = read_wav(plan.wav[0])
        offset = int(round((plan.wav[1] - start_s) * rate))
        grid = np.zeros(max(offset, 0) + len(samples))
        grid[max(offset, 0) :] = samples[max(-offset, 0) :][: len(grid) - max(offset, 0)]
        return grid[: int(MAX_PLOT_S * rate)]
    pieces = []
    try:
        for frame in iter_audio_frames(plan.info, plan.audio):
            if (
                frame.samples is not None
                and len(frame.samples)
                and np.isfinite(frame.samples).all()
            ):
                pieces.append((1e-9 * frame.log_time_ns, frame.samples))
    except BagCorruptError:
        pass  # the replay reported it; draw what was read
    if not pieces:
        return np.zeros(0)
    end = max(t for t, _ in pieces) - start_s
    grid = np.zeros(int(min(end, MAX_PLOT_S) * rate_hz) + 1)
    for end_s, samples in pieces:
        last = int(round((end_s - start_s) * rate_hz))
        first = last - len(samples) + 1
        if 0 <= first and last < len(grid):
            grid[first : last + 1] = samples
    return grid


def _assessments(path: Path) -> dict[str, np.ndarray]:
    """stamp_s, risk and predicted_frequency_hz of the assessments CSV (NaN where empty)."""
    names = ("stamp_s", "risk", "predicted_frequency_hz")
    with path.open(newline="") as handle:
        rows = [[row[name] for name in names] for row in csv.DictReader(handle)]
    table = np.array([[float(v) if v else np.nan for v in row] for row in rows]).reshape(
        -1, len(names)
    )
    return dict(zip(names, table.T))


def plot_replay_bag(plan: BagPlan, config: ReplayConfig, folder: Path, path: str) -> None:
    """Write the figure of one replayed bag to ``path`` (PNG)."""
    from ..plots import plot_replay

    summary = json.loads(plan.output(folder, SUMMARY).read_text())
    assessments = _assessments(plan.output(folder, TABLE))
    start_s = (
        1e-9 * plan.info.start_ns
        if plan.info and plan.info.start_ns is not None
        else float(np.nanmin(assessments["stamp_s"]))
    )
    heard = heard_squeal(plan, config)
    audio = None
    if heard is not None:
        settings = heard.settings
        samples = audio_samples_on_grid(plan, settings.sample_rate_hz, start_s)
        if len(samples) >= settings.window_samples:
            frequency, time, density = spectrogram(
                samples,
                settings.sample_rate_hz,
                window="hann",
                nperseg=settings.window_samples,
                noverlap=settings.window_samples - settings.hop_samples,
                detrend=False,
                scaling="density",
                mode="psd",
            )
            with np.errstate(divide="ignore"):
                level = 10 * np.log10(
                    density
                    * (settings.sample_rate_hz / settings.window_samples)
                    / settings.level_reference
                )
            audio = (time, frequency, level)
    plot_replay(path, plan.name, start_s, assessments, summary, heard, audio)
