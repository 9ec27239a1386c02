"""Validation of predicted squeal against an observed-squeal record: pure functions, no I/O.

Matching rules (times are stamps in s; a signal holds its last sample's value until the next):

* **Episode**: a maximal run of consecutive active samples of a two-state signal, each
  holding until the next sample but no longer than its expiry (for assessments, the moment
  their inputs go stale; for the reference, ``monitor.stale_timeout_s`` after its stamp), so
  that a gap in the record ends an episode. It starts at the stamp of its first active sample
  and ends at the stamp of the next inactive sample or at the expiry of its last active one,
  whichever is first, or at the last sample's stamp when the signal is still active at the end
  of the record. Predicted episodes come from the assessments (active: the status is WARN or
  ERROR with a risk); observed ones from the reference topic (active: ``Bool`` true, or a level
  >= ``validation.threshold``). Reference samples older than the previous one are dropped
  (as the monitor drops out-of-order input samples).
* **Per-sample confusion**: every assessment is compared with the latest observed value at
  or before its stamp: tp (predicted and observed), fp (predicted only), fn (observed only),
  tn (neither). Assessments before the first observed sample are not compared.
  precision = tp / (tp + fp), recall = tp / (tp + fn), F1 = 2 P R / (P + R); null when the
  denominator is 0.
* **Episode level**: a predicted and an observed episode match when they overlap once the
  predicted one is widened by ``tolerance_s`` on both sides (their gap is at most the
  tolerance). An observed episode with a match is a *hit*, without one a *miss*; a predicted
  episode without a match is a *false alarm*, except when it lies wholly outside the observed
  record (more than the tolerance before its first or after its last sample: nothing to
  compare with).
* **Onset lead**: per hit, the observed start minus the start of the earliest matching
  predicted episode (s; positive: the prediction came first, negative: it lagged). The
  summary gives the median over the hits (null without hits).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "DEFAULT_TOLERANCE_S",
    "EpisodeTracker",
    "confusion_counts",
    "match_acoustic",
    "match_episodes",
    "nearest_mode",
    "rates",
]

DEFAULT_TOLERANCE_S = (
    1.0  # s: gap still counted as a match between predicted and observed episodes
)

Episode = tuple[float, float]  # (start_s, end_s)


class EpisodeTracker:
    """Episodes of a two-state signal sampled at nondecreasing stamps (s), fed batch by batch;
    each sample holds until the next one, or until its expiry (s) when earlier (module rules).

    Memory grows with the number of episodes, not of samples. :attr:`held_s` is the time
    covered by the samples (each from its stamp to the next one's or its expiry).
    """

    def __init__(self):
        self._episodes: list[list] = []  # [start_s, end_s]; end None while the last one is open
        self.first_s: float | None = None  # stamp of the first sample
        self.last_s: float | None = None  # stamp of the last sample
        self._last_expiry_s = math.inf  # expiry of the last sample
        self.held_s = 0.0

    @property
    def _open(self) -> bool:
        return bool(self._episodes) and self._episodes[-1][1] is None

    def add(self, stamps_s, active, expiry_s=None) -> np.ndarray:
        """Take samples in stamp order (``expiry_s``: when each stops holding, s; None: never);
        per sample, the index of its episode (-1 when inactive)."""
        stamps_s, active = np.asarray(stamps_s, dtype=float), np.asarray(active, dtype=bool)
        if not len(stamps_s):
            return np.zeros(0, np.int64)
        expiry_s = (
            np.full(len(stamps_s), np.inf)
            if expiry_s is None
            else np.asarray(expiry_s, dtype=float)
        )
        held_until = np.minimum(
            stamps_s, np.concatenate(([self._last_expiry_s], expiry_s[:-1]))
        )  # of the sample before each
        if self.last_s is not None:
            self.held_s += max(0.0, held_until[0] - self.last_s)
        self.held_s += float(np.maximum(held_until[1:] - stamps_s[:-1], 0.0).sum())
        before = np.concatenate(([self._open], active[:-1]))
        continued = before & (
            held_until >= stamps_s
        )  # the sample before still held at this one's stamp
        starts, ends = active & ~continued, before & ~(active & continued)
        index = np.where(active, len(self._episodes) - 1 + np.cumsum(starts), -1)
        end_stamps = held_until[ends].tolist()
        if self._open and end_stamps:
            self._episodes[-1][1] = end_stamps.pop(0)
        for k, start in enumerate(stamps_s[starts].tolist()):
            self._episodes.append([start, end_stamps[k] if k < len(end_stamps) else None])
        if self.first_s is None:
            self.first_s = float(stamps_s[0])
        self.last_s = float(stamps_s[-1])
        self._last_expiry_s = float(expiry_s[-1])
        return index

    def add_in_order(self, stamps_s, active, hold_s: float = math.inf) -> None:
        """Like :meth:`add` with each sample expiring ``hold_s`` after its stamp, first dropping
        samples older than the previous one."""
        stamps_s = np.asarray(stamps_s, dtype=float)
        latest = np.maximum.accumulate(
            np.concatenate(([-math.inf if self.last_s is None else self.last_s], stamps_s))
        )
        keep = stamps_s >= latest[:-1]
        self.add(stamps_s[keep], np.asarray(active, dtype=bool)[keep], stamps_s[keep] + hold_s)

    def episodes(self) -> list[Episode]:
        """Every episode so far; one still open ends at the last sample."""
        return [(start, self.last_s if end is None else end) for start, end in self._episodes]

    def state_at(self, stamps_s) -> np.ndarray:
        """The latest value at or before each stamp: 1 active, 0 inactive, -1 before the first
        sample."""
        stamps_s = np.asarray(stamps_s, dtype=float)
        starts = np.array([start for start, _ in self._episodes], dtype=float)
        ends = np.array(
            [math.inf if end is None else end for _, end in self._episodes], dtype=float
        )
        k = np.searchsorted(starts, stamps_s, side="right") - 1
        active = (k >= 0) & (stamps_s < ends[np.maximum(k, 0)] if len(ends) else False)
        state = active.astype(np.int8)
        state[stamps_s < (math.inf if self.first_s is None else self.first_s)] = -1
        return state


def confusion_counts(predicted, observed) -> dict[str, int]:
    """tp, fp, fn, tn of predicted flags against observed states (1, 0; -1 = unknown, skipped)."""
    predicted, observed = np.asarray(predicted, dtype=bool), np.asarray(observed)
    known = observed >= 0
    seen = observed == 1
    return {
        "tp": int(np.count_nonzero(predicted & seen)),
        "fp": int(np.count_nonzero(predicted & known & ~seen)),
        "fn": int(np.count_nonzero(~predicted & seen)),
        "tn": int(np.count_nonzero(~predicted & known & ~seen)),
    }


def _ratio(numerator: int, denominator: int) -> float | None:
    return numerator / denominator if denominator else None


def rates(counts: dict[str, int]) -> dict[str, float | None]:
    """precision, recall and F1 of confusion counts (None where undefined)."""
    precision = _ratio(counts["tp"], counts["tp"] + counts["fp"])
    recall = _ratio(counts["tp"], counts["tp"] + counts["fn"])
    return {"precision": precision, "recall": recall, "f1": _f1(precision, recall)}


def _f1(precision: float | None, recall: float | None) -> float | None:
    """Their harmonic mean (None where either is undefined)."""
    if precision is None or recall is None:
        return None
    return 2 * precision * recall / (precision + recall) if precision + recall else 0.0


def _bounds(episodes: Sequence[Episode]) -> tuple[np.ndarray, np.ndarray]:
    array = np.asarray(episodes, dtype=float).reshape(-1, 2)
    return array[:, 0], array[:, 1]


def match_episodes(
    predicted: Sequence[Episode],
    observed: Sequence[Episode],
    record: tuple[float, float] | None,
    tolerance_s: float = DEFAULT_TOLERANCE_S,
) -> dict:
    """Hits, misses, false alarms and median onset lead (s) of episodes sorted by start (module
    rules).

    ``record`` is the (first, last) stamp (s) of the observed samples, None when there is none;
    predicted episodes wholly outside it (beyond the tolerance) are not false alarms.
    """
    return _match(predicted, observed, record, tolerance_s)[0]


def _match(predicted, observed, record, tolerance_s: float):
    """:func:`match_episodes`' counts, and the overlaps they come from: for each observed
    episode the earliest predicted one reaching it (index) and whether one overlaps it within
    the tolerance (hit); for each predicted one whether an observed one overlaps it (matched)."""
    p_start, p_end = _bounds(predicted)
    o_start, o_end = _bounds(observed)
    # episodes of one signal are disjoint and sorted: starts and ends both ascend
    first = np.searchsorted(p_end, o_start - tolerance_s, side="left")
    hit = first < np.searchsorted(p_start, o_end + tolerance_s, side="right")
    matched = np.searchsorted(o_end, p_start - tolerance_s, side="left") < np.searchsorted(
        o_start, p_end + tolerance_s, side="right"
    )
    first_s, last_s = (math.inf, -math.inf) if record is None else record
    inside = (p_end >= first_s - tolerance_s) & (p_start <= last_s + tolerance_s)
    leads = o_start[hit] - p_start[first[hit]]
    counts = {
        "observed_episodes": len(o_start),
        "hits": int(np.count_nonzero(hit)),
        "misses": int(np.count_nonzero(~hit)),
        "false_alarms": int(np.count_nonzero(~matched & inside)),
        "median_onset_lead_s": float(np.median(leads)) if len(leads) else None,
    }
    return counts, first, hit, matched


def nearest_mode(
    frequency_hz: float, mode_names: Sequence[str], natural_frequencies_hz
) -> tuple[str, float]:
    """The wheel mode whose natural frequency is nearest ``frequency_hz`` and the distance
    100 (f − f_mode) / f_mode in % (signed: positive when the tone is above the mode)."""
    natural = np.asarray(natural_frequencies_hz, dtype=float)
    k = int(np.argmin(np.abs(natural - frequency_hz)))
    return mode_names[k], 100.0 * (frequency_hz - natural[k]) / natural[k]


def match_acoustic(
    predicted: Sequence[dict],
    observed: Sequence[dict],
    record: tuple[float, float] | None,
    mode_names: Sequence[str],
    natural_frequencies_hz,
    tolerance_s: float = DEFAULT_TOLERANCE_S,
) -> dict:
    """Validation of mode and frequency against squeal heard in audio (``validation.acoustic``).

    ``predicted``: the replay's episodes (``start_s``, ``end_s``, ``predicted_mode``,
    ``predicted_frequency_hz``); ``observed``: heard episodes (``start_s``, ``end_s``,
    ``frequency_hz``, ``level_db``), both sorted by start; ``record``: the span of the audio.
    Hits, misses and false alarms follow :func:`match_episodes`. Per hit (``matches``), the
    earliest matching predicted episode's mode and frequency against the heard tone and the
    wheel mode nearest it (:func:`nearest_mode`); ``frequency_error_percent`` =
    100 (f_predicted − f_observed) / f_observed. ``f1`` is over episodes: precision = matched
    predicted episodes / (those + false alarms), recall = hits / observed episodes.
    ``mode_agreement``: the share of hits whose predicted and observed modes are the same.
    """
    spans = [(e["start_s"], e["end_s"]) for e in predicted]
    heard_spans = [(e["start_s"], e["end_s"]) for e in observed]
    counts, first, hit, matched = _match(spans, heard_spans, record, tolerance_s)
    matched_predicted = int(np.count_nonzero(matched))
    matches = []
    for k in np.flatnonzero(hit).tolist():
        heard, guess = observed[k], predicted[int(first[k])]
        mode, distance = nearest_mode(heard["frequency_hz"], mode_names, natural_frequencies_hz)
        f_predicted = guess["predicted_frequency_hz"]
        matches.append(
            {
                "observed_start_s": heard["start_s"],
                "predicted_start_s": guess["start_s"],
                "predicted_frequency_hz": f_predicted,
                "observed_frequency_hz": heard["frequency_hz"],
                "frequency_error_percent": None
                if f_predicted is None
                else 100.0 * (f_predicted - heard["frequency_hz"]) / heard["frequency_hz"],
                "predicted_mode": guess["predicted_mode"],
                "observed_mode": mode,
                "observed_mode_distance_percent": distance,
            }
        )
    precision = _ratio(matched_predicted, matched_predicted + counts["false_alarms"])
    f1 = _f1(precision, _ratio(counts["hits"], len(observed)))
    agreeing = sum(m["predicted_mode"] == m["observed_mode"] for m in matches)
    return {
        "observed_episodes": [dict(e) for e in observed],
        "hits": counts["hits"],
        "misses": counts["misses"],
        "false_alarms": counts["false_alarms"],
        "f1": f1,
        "matches": matches,
        "mode_agreement": _ratio(agreeing, len(matches)),
        "tolerance_s": tolerance_s,
    }
