"""Streaming squeal detector: prominent tones in short-time spectra of microphone audio.

**Spectra.** Hann-windowed short-time spectra (:func:`scipy.signal.spectrogram`, one-sided
power spectral density times the bin width: power per bin, summing to the mean square) of
``frame_s`` windows overlapping by half, so one frame every ``frame_s / 2``. A frame is stamped
at the centre of its window and stands for the hop around it. Chunks of samples come in any
size; samples are buffered until a window is full, so the result does not depend on the
chunking. A chunk that starts later than the one before ended (by more than half its own
length, or one sample) starts a new stretch: a gap is a gap, no window spans it.

**Tonal prominence: the prominence ratio of ECMA-418-1 (prominent discrete tones, 2nd ed.
2022, clause 12; formerly ECMA-74 Annex D).** For a candidate tone at f₀ (each spectral peak
in the band),

    PR = 10 lg( W_M / ((W_L + W_U) / 2) )   dB

where W_M is the power in the critical band centred on f₀ and W_L, W_U the powers in the
critical bands just below and just above it. The critical bandwidth is Zwicker and Terhardt's
(1980), as ECMA-418-1 uses it:

    Δf_c(f) = 25 + 75 (1 + 1.4 (f / 1 kHz)²)^0.69   Hz,

the middle band [f₁, f₂] having f₂ − f₁ = Δf_c(f₀) and √(f₁ f₂) = f₀, the lower band [l, f₁]
and the upper band [f₂, u] each the width Δf_c of its own (geometric) centre. A tone is
*prominent* when PR > ``prominence_db`` + 10 lg(1 kHz / f₀) up to 1 kHz and > ``prominence_db``
above (ECMA-418-1's frequency dependence; its criterion is ``prominence_db`` = 9 dB). The band
starts at 200 Hz at the lowest, above the 171.4 Hz under which the standard narrows the lower band.

Why the prominence ratio and not the tone-to-noise ratio (ECMA-418-1 clause 11): the TNR separates
the tone from the noise within one critical band by the tone's own bandwidth, which for a
short Hann window is the window's main lobe, smeared further by the amplitude and frequency
modulation of a squeal; the PR needs only fixed band sums of the spectrum, so it is
insensitive to leakage, handles a tone with close sidebands as one, and is computed for every
bin of every frame at once from cumulative sums (the speed the live node needs). ECMA-418-1
notes that the TNR can be the more accurate where tones lie in *adjacent* critical bands (strong
harmonics): a squeal's harmonics do not, since above 400 Hz the second harmonic lies beyond the
upper adjacent band of the fundamental (at 1154 Hz that band ends near 1.45 kHz).

**Per frame**: the strongest prominent peak in [``band_low_hz``, min(``band_high_hz``, the
highest frequency whose upper band fits below Nyquist)]; if a prominent peak lies at 1/2, 1/3
or 1/4 of its frequency (within two bins or 1 %), the lowest such is taken instead: the
fundamental of a squeal, not its harmonic. Its frequency is interpolated by the parabola
through the log power of the peak bin and its neighbours (error below 0.05 of a bin, 0.5 Hz
with the defaults); its level is the power of its critical band W_M in dB re 20 µPa when
``pa_per_unit`` (Pa per sample unit) is given, else in dBFS (0 dBFS: the rms of a full-scale
sine, AES17).

**Squeal** is a run of consecutive frames with a prominent tone lasting at least
``min_duration_s``: an episode runs from the start of its first frame's hop to the end of its
last; its frequency is the median of its frames' and its level their energetic mean.

**Imports.** scipy.signal is imported when a detector is made, not with this module: the
replay, the fleet and the node import this module, and scipy.signal would triple the import
time of every command (``test/test_imports.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "AcousticEpisode",
    "DetectorSettings",
    "FrameResults",
    "SquealDetector",
    "critical_bandwidth_hz",
    "prominence_criterion_db",
]

PA_REFERENCE = 20e-6  # Pa: sound pressure level reference
FULL_SCALE_SINE_MS = 0.5  # mean square of a full-scale sine: 0 dBFS (AES17)
SUBHARMONICS = (4, 3, 2)  # a prominent peak at f/n makes f a harmonic; the largest n wins
SUBHARMONIC_BINS = 2.0  # tolerance of that match: this many bins or
SUBHARMONIC_FRACTION = 0.01  # this fraction of the frequency, whichever is larger


def critical_bandwidth_hz(frequency_hz):
    """Zwicker and Terhardt's critical bandwidth Δf_c (Hz) at ``frequency_hz`` (ECMA-418-1)."""
    f_khz = np.asarray(frequency_hz, dtype=float) / 1000.0
    return 25.0 + 75.0 * (1.0 + 1.4 * f_khz**2) ** 0.69


def prominence_criterion_db(frequency_hz, prominence_db: float = 9.0):
    """The prominence ratio (dB) a tone at ``frequency_hz`` must exceed:
    ECMA-418-1's frequency dependence."""
    f = np.asarray(frequency_hz, dtype=float)
    return prominence_db + 10.0 * np.log10(1000.0 / np.minimum(f, 1000.0))


def _band_around(centre_hz):
    """(low, high) edges (Hz) of the critical band geometrically centred on ``centre_hz``."""
    width = critical_bandwidth_hz(centre_hz)
    low = 0.5 * (np.sqrt(width**2 + 4.0 * centre_hz**2) - width)
    return low, low + width


def _adjacent_edge(edge_hz, direction: int):
    """The far edge of the critical band adjoining ``edge_hz`` (below for -1, above for +1)."""
    far = edge_hz + direction * critical_bandwidth_hz(edge_hz)
    for _ in range(
        20
    ):  # fixed point of |far - edge| = Δf_c(√(far · edge)); converges in a few steps
        far = edge_hz + direction * critical_bandwidth_hz(np.sqrt(np.maximum(far, 1e-9) * edge_hz))
    return far


@dataclass(frozen=True)
class DetectorSettings:
    """The detector's settings (``validation.audio.*`` parameters; units in the names)."""

    sample_rate_hz: float
    frame_s: float = 0.1
    band_low_hz: float = 400.0
    band_high_hz: float = 10000.0
    prominence_db: float = 9.0
    min_duration_s: float = 0.3
    pa_per_unit: float = 0.0  # Pa per sample unit (full scale 1.0); 0: levels in dBFS

    def __post_init__(self):
        if not (math.isfinite(self.sample_rate_hz) and self.sample_rate_hz > 0):
            raise ValueError(f"sample rate {self.sample_rate_hz!r} Hz must be positive")
        if round(self.frame_s * self.sample_rate_hz) < 16:
            raise ValueError(
                f"frame_s = {self.frame_s} s is shorter than 16 samples at "
                f"{self.sample_rate_hz:g} Hz"
            )
        if not self.band_low_hz < min(self.band_high_hz, self.sample_rate_hz / 2):
            raise ValueError(
                f"band [{self.band_low_hz:g}, {self.band_high_hz:g}] Hz is empty below Nyquist "
                f"({self.sample_rate_hz / 2:g} Hz)"
            )

    @classmethod
    def from_parameters(
        cls, values: dict, sample_rate_hz: float | None = None
    ) -> DetectorSettings:
        """From the parameter dictionary; ``sample_rate_hz`` overrides
        ``validation.audio.sample_rate_hz`` (a WAV's rate)."""
        settings = {
            name: values[f"validation.audio.{name}"] for name in cls.__dataclass_fields__
        }  # the same names
        return cls(
            **dict(settings, sample_rate_hz=float(sample_rate_hz or settings["sample_rate_hz"]))
        )

    @property
    def window_samples(self) -> int:
        return int(round(self.frame_s * self.sample_rate_hz))

    @property
    def hop_samples(self) -> int:
        return self.window_samples // 2

    @property
    def level_reference(self) -> float:
        """Mean square (sample units²) of 0 dB: (20 µPa / pa_per_unit)², or a full-scale sine's."""
        return (
            (PA_REFERENCE / self.pa_per_unit) ** 2 if self.pa_per_unit > 0 else FULL_SCALE_SINE_MS
        )

    @property
    def level_unit(self) -> str:
        return "dB re 20 uPa" if self.pa_per_unit > 0 else "dBFS"


@dataclass(frozen=True)
class FrameResults:
    """Per analysis frame (arrays of equal length): ``time_s`` (window centre), ``tonal`` (a
    prominent tone), ``frequency_hz``, ``level_db``, ``prominence_db`` of that tone (NaN without
    one) and ``squeal`` (the frame ends a run of tonal frames at least ``min_duration_s`` long)."""

    time_s: np.ndarray
    tonal: np.ndarray
    frequency_hz: np.ndarray
    level_db: np.ndarray
    prominence_db: np.ndarray
    squeal: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)


@dataclass(frozen=True)
class AcousticEpisode:
    """One heard squeal: ``start_s``, ``end_s``, ``frequency_hz`` (median),
    ``level_db`` (energetic mean)."""

    start_s: float
    end_s: float
    frequency_hz: float
    level_db: float

    def to_dict(self) -> dict:
        return {
            "start_s": self.start_s,
            "end_s": self.end_s,
            "frequency_hz": self.frequency_hz,
            "level_db": self.level_db,
        }


@dataclass
class _Run:
    start_s: float
    end_s: float
    frequencies: list = field(default_factory=list)
    power_sum: float = 0.0


class SquealDetector:
    """Samples in, per-frame detections out (module rules); episodes in :attr:`episodes`.

    >>> detector = SquealDetector(DetectorSettings(sample_rate_hz=16000))
    >>> frames = detector.push(chunk, end_time_s=t_last_sample)   # any chunk size
    >>> frames.squeal[-1], frames.frequency_hz[-1]                # the latest verdict
    >>> detector.finish()                                         # end of the stream: closes a run
    >>> detector.episodes                                         # list of AcousticEpisode
    """

    def __init__(self, settings: DetectorSettings):
        self.settings = s = settings
        self.window, self.hop = s.window_samples, s.hop_samples
        self.bin_hz = s.sample_rate_hz / self.window
        from scipy.signal import get_window  # on use: see the module's note on imports

        self._hann = get_window(
            "hann", self.window
        )  # periodic Hann, made once (spectrogram would remake it per call)
        nyquist = s.sample_rate_hz / 2
        frequency = np.arange(self.window // 2 + 1) * self.bin_hz
        f1, f2 = _band_around(np.maximum(frequency, self.bin_hz))
        low, high = _adjacent_edge(f1, -1), _adjacent_edge(f2, +1)
        usable = (
            (frequency >= s.band_low_hz)
            & (frequency <= s.band_high_hz)
            & (low >= self.bin_hz)
            & (high <= nyquist - self.bin_hz)
        )
        usable[[0, -1]] = False
        self.candidates = np.flatnonzero(usable)  # bins that may hold a tone
        if not len(self.candidates):
            raise ValueError(
                f"no frequency in [{s.band_low_hz:g}, {s.band_high_hz:g}] Hz has its critical "
                f"bands below Nyquist ({nyquist:g} Hz) at a frame of {s.frame_s:g} s"
            )
        self.band_high_hz = float(frequency[self.candidates[-1]])  # the effective upper limit
        # band edges in cumulative-power coordinates:
        # bin k covers [(k - 1/2), (k + 1/2)) bin widths
        self._edges = [e[self.candidates] / self.bin_hz + 0.5 for e in (low, f1, f2, high)]
        self._criterion = prominence_criterion_db(frequency[self.candidates], s.prominence_db)
        self._level_reference = s.level_reference
        self._min_frames = max(1, math.ceil(s.min_duration_s * s.sample_rate_hz / self.hop - 1e-9))
        self._buffer = np.zeros(0)
        self._stretch_s: float | None = None  # time of the first sample of the current stretch
        self._consumed = 0  # samples of the stretch before the buffer's first
        self._run: _Run | None = None
        self._run_frames = 0
        self.episodes: list[AcousticEpisode] = []
        self.gaps = 0
        self.out_of_order = 0  # chunks dropped: they started before the previous one ended

    # -- timeline ------------------------------------------------------------------------------

    @property
    def next_sample_s(self) -> float | None:
        """Time (s) the next sample is expected at (None before the first chunk)."""
        if self._stretch_s is None:
            return None
        return (
            self._stretch_s + (self._consumed + len(self._buffer)) / self.settings.sample_rate_hz
        )

    def push(self, samples, end_time_s: float | None = None) -> FrameResults:
        """Take a chunk of samples (sample units, full scale 1.0) whose last sample is at
        ``end_time_s`` (None: right after the previous chunk); the frames it completes.

        A chunk starting more than half its length (or one sample) after the expected time opens a
        new stretch (a gap: the run ends, :attr:`gaps` counts it); one starting half its length or
        more before it overlaps what came and is dropped (:attr:`out_of_order`); anything in
        between is taken as contiguous (log-time jitter)."""
        return self.push_many([samples], [end_time_s])

    def push_many(self, chunks, end_times_s) -> FrameResults:
        """:meth:`push` of several chunks in order, analysed together
        (one spectrogram per stretch: faster)."""
        rate = self.settings.sample_rate_hz
        pending, parts = [], []
        for samples, end_time_s in zip(chunks, end_times_s):
            samples = np.asarray(samples, dtype=float).ravel()
            expected = self.next_sample_s
            if expected is not None:
                expected += sum(map(len, pending)) / rate
            if end_time_s is not None and len(samples):
                start = end_time_s - (len(samples) - 1) / rate
                length = len(samples) / rate
                if expected is None:
                    self._stretch_s = start
                elif start - expected > max(0.5 * length, 1.0 / rate):
                    parts.append(self._take(pending))
                    pending = []
                    self._restart(start)
                    self.gaps += 1
                elif start <= expected - 0.5 * length:
                    self.out_of_order += 1
                    continue
            elif expected is None:
                self._stretch_s = 0.0
            pending.append(samples)
        parts.append(self._take(pending))
        if len(parts) == 1:
            return parts[0]
        return FrameResults(
            *(
                np.concatenate([getattr(part, name) for part in parts])
                for name in FrameResults.__dataclass_fields__
            )
        )

    def _take(self, chunks) -> FrameResults:
        """Append contiguous chunks to the buffer; the frames completed."""
        rate = self.settings.sample_rate_hz
        self._buffer = np.concatenate((self._buffer, *chunks))
        count = (
            0
            if len(self._buffer) < self.window
            else 1 + (len(self._buffer) - self.window) // self.hop
        )
        if not count:
            return self._analyse(np.zeros((0, self.window // 2 + 1)), np.zeros(0))
        from scipy.signal import spectrogram

        used = (count - 1) * self.hop + self.window
        _f, _t, density = spectrogram(
            self._buffer[:used],
            rate,
            window=self._hann,
            nperseg=self.window,
            noverlap=self.window - self.hop,
            detrend=False,
            scaling="density",
            mode="psd",
        )
        times = (
            self._stretch_s
            + (self._consumed + np.arange(count) * self.hop + 0.5 * (self.window - 1)) / rate
        )
        self._buffer = self._buffer[count * self.hop :]
        self._consumed += count * self.hop
        return self._analyse(density.T * self.bin_hz, times)

    def _restart(self, start_s: float) -> None:
        self._close_run()
        self._buffer = np.zeros(0)
        self._stretch_s, self._consumed = start_s, 0

    def finish(self) -> list[AcousticEpisode]:
        """End of the stream: close an open run; every episode."""
        self._close_run()
        return self.episodes

    # -- analysis ------------------------------------------------------------------------------

    def _analyse(self, power: np.ndarray, times: np.ndarray) -> FrameResults:
        """Prominent tones of frames of power per bin ``power`` (frames, bins) at ``times``.

        The prominence ratio is computed at the spectral peaks among the candidate bins only
        (a tone is a peak), the rest only for the frames holding a prominent one."""
        count = len(power)
        k = self.candidates
        frame, column = np.nonzero(
            (power[:, k] >= power[:, k - 1]) & (power[:, k] > power[:, k + 1])
        )
        cumulative = np.concatenate((np.zeros((count, 1)), np.cumsum(power, axis=1)), axis=1)

        def below(edges):  # power below fractional bin-edge positions, at the peaks
            position = edges[column]
            whole = np.minimum(position.astype(int), power.shape[1] - 1)
            return cumulative[frame, whole] + (position - whole) * power[frame, whole]

        low, f1, f2, high = (below(edges) for edges in self._edges)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio_db = 10.0 * np.log10((f2 - f1) / (0.5 * ((f1 - low) + (high - f2))))
        keep = ratio_db > self._criterion[column]
        frame, column, ratio_db, middle = (
            frame[keep],
            column[keep],
            ratio_db[keep],
            (f2 - f1)[keep],
        )
        tonal = np.zeros(count, bool)
        tonal[frame] = True
        nan = np.full(count, np.nan)
        frequency, level, prominence, band_power = (
            nan.copy(),
            nan.copy(),
            nan.copy(),
            np.zeros(count),
        )
        if len(frame):
            rows = np.flatnonzero(tonal)
            prominent = np.zeros((len(rows), len(k)), bool)
            slot = np.searchsorted(rows, frame)
            prominent[slot, column] = True
            strength = np.full(prominent.shape, -1.0)
            strength[slot, column] = power[frame, k[column]]
            choice = self._fundamental(prominent, np.argmax(strength, axis=1))
            entry = np.full(prominent.shape, -1)
            entry[slot, column] = np.arange(len(frame))
            chosen = entry[np.arange(len(rows)), choice]
            bins = k[choice]
            with np.errstate(divide="ignore", invalid="ignore"):
                left, centre, right = (10.0 * np.log10(power[rows, bins + d]) for d in (-1, 0, 1))
                offset = np.clip(0.5 * (left - right) / (left - 2.0 * centre + right), -0.5, 0.5)
            frequency[rows] = (bins + np.where(np.isfinite(offset), offset, 0.0)) * self.bin_hz
            band_power[rows] = middle[chosen]
            level[rows] = 10.0 * np.log10(middle[chosen] / self._level_reference)
            prominence[rows] = ratio_db[chosen]
        squeal = self._track(times, tonal, frequency, band_power)
        return FrameResults(times, tonal, frequency, level, prominence, squeal)

    def _fundamental(self, prominent: np.ndarray, strongest: np.ndarray) -> np.ndarray:
        """Per frame, the candidate index of the lowest prominent subharmonic of the strongest
        peak (or itself)."""
        choice = strongest.copy()
        frequency = self.candidates * self.bin_hz
        settled = np.zeros(len(choice), bool)
        for n in SUBHARMONICS:
            target = frequency[strongest] / n
            tolerance = np.maximum(SUBHARMONIC_BINS * self.bin_hz, SUBHARMONIC_FRACTION * target)
            near = np.abs(frequency[None, :] - target[:, None]) <= tolerance[:, None]
            match = prominent & near
            found = match.any(axis=1) & ~settled
            choice[found] = np.argmax(match[found], axis=1)
            settled |= found
        return choice

    def _track(self, times, tonal, frequency, band_power) -> np.ndarray:
        """Runs of tonal frames into episodes;
        per frame whether its run has lasted ``min_duration_s``."""
        squeal = np.zeros(len(times), bool)
        half_hop = 0.5 * self.hop / self.settings.sample_rate_hz
        after_tonal = np.concatenate(([self._run is not None], tonal[:-1]))
        for j in np.flatnonzero(tonal | after_tonal).tolist():
            if not tonal[j]:
                self._close_run()
                continue
            if self._run is None:
                self._run, self._run_frames = _Run(times[j] - half_hop, times[j] + half_hop), 0
            run = self._run
            run.end_s = times[j] + half_hop
            run.frequencies.append(frequency[j])
            run.power_sum += band_power[j]
            self._run_frames += 1
            squeal[j] = self._run_frames >= self._min_frames
        return squeal

    def _close_run(self) -> None:
        run, self._run = self._run, None
        if run is not None and self._run_frames >= self._min_frames:
            level = 10.0 * math.log10(run.power_sum / len(run.frequencies) / self._level_reference)
            self.episodes.append(
                AcousticEpisode(
                    float(run.start_s), float(run.end_s), float(np.median(run.frequencies)), level
                )
            )
