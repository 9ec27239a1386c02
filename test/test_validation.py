"""Validation metrics (squeal_ros.offline.validation) on constructed data with known answers."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from squeal_ros.offline.validation import EpisodeTracker, confusion_counts, match_episodes, rates

# 0.1 s steps; active on [1.0, 2.0) and [3.0, 3.2) and again from 5.0 to the end (5.5)
STAMPS = np.round(np.arange(0.0, 5.6, 0.1), 10)
ACTIVE = ((STAMPS >= 1.0) & (STAMPS < 2.0)) | ((STAMPS >= 3.0) & (STAMPS < 3.2)) | (STAMPS >= 5.0)


@pytest.mark.parametrize("cuts", [[], [10], [1, 19, 20, 31, 32], list(range(1, len(STAMPS)))])
def test_episodes_do_not_depend_on_how_the_samples_are_batched(cuts):
    tracker = EpisodeTracker()
    indices = np.concatenate(
        [tracker.add(s, a) for s, a in zip(np.split(STAMPS, cuts), np.split(ACTIVE, cuts))]
    )
    assert tracker.episodes() == [
        (1.0, 2.0),
        (3.0, 3.2),
        (5.0, 5.5),
    ]  # the last one ends at the last sample
    expected = np.select(
        [(STAMPS >= 1.0) & (STAMPS < 2.0), (STAMPS >= 3.0) & (STAMPS < 3.2), STAMPS >= 5.0],
        [0, 1, 2],
        -1,
    )
    np.testing.assert_array_equal(indices, expected)
    assert (tracker.first_s, tracker.last_s) == (0.0, 5.5)


def test_state_at_is_the_latest_value_at_or_before_each_time():
    tracker = EpisodeTracker()
    tracker.add(STAMPS, ACTIVE)
    times = [-1.0, 0.0, 0.99, 1.0, 1.5, 1.99, 2.0, 3.1, 3.2, 4.99, 5.0, 5.5, 100.0]
    assert tracker.state_at(times).tolist() == [
        -1,
        0,
        0,
        1,
        1,
        1,
        0,
        1,
        0,
        0,
        1,
        1,
        1,
    ]  # active after the end: still on
    assert EpisodeTracker().state_at([0.0, 1.0]).tolist() == [-1, -1]


def test_a_flip_within_one_stamp_is_an_empty_episode_and_the_later_value_holds():
    tracker = EpisodeTracker()
    tracker.add([0.0, 1.0, 1.0, 2.0], [False, True, False, False])
    assert tracker.episodes() == [(1.0, 1.0)]
    assert tracker.state_at([1.0, 1.5]).tolist() == [0, 0]


def test_out_of_order_samples_are_dropped():
    tracker = EpisodeTracker()
    tracker.add_in_order(
        [0.0, 1.0, 0.5, 2.0], [False, True, False, False]
    )  # 0.5 is older than 1.0
    tracker.add_in_order(
        [1.5, 2.0, 3.0], [True, True, False]
    )  # 1.5 is older than 2.0; 2.0 equal: kept
    assert tracker.episodes() == [(1.0, 2.0), (2.0, 3.0)]


def test_confusion_counts_and_rates():
    predicted = [True, True, False, False, True, False, True]
    observed = [1, 0, 1, 0, -1, -1, 1]  # -1: no observation yet
    counts = confusion_counts(predicted, observed)
    assert counts == {"tp": 2, "fp": 1, "fn": 1, "tn": 1}
    assert rates(counts) == {
        "precision": pytest.approx(2 / 3),
        "recall": pytest.approx(2 / 3),
        "f1": pytest.approx(2 / 3),
    }
    assert rates({"tp": 0, "fp": 0, "fn": 3, "tn": 5}) == {
        "precision": None,
        "recall": 0.0,
        "f1": None,
    }
    assert rates({"tp": 0, "fp": 2, "fn": 3, "tn": 5}) == {
        "precision": 0.0,
        "recall": 0.0,
        "f1": 0.0,
    }
    assert rates({"tp": 3, "fp": 1, "fn": 0, "tn": 0})["f1"] == pytest.approx(2 * 0.75 / 1.75)


def test_episode_matching_with_tolerance():
    observed = [(10.0, 20.0), (40.0, 42.0), (60.0, 61.0), (80.0, 85.0)]
    predicted = [
        (9.0, 12.0),  # hit of (10, 20): lead 1.0
        (15.0, 16.0),  # also overlaps (10, 20): not a false alarm, not a second hit
        (30.0, 32.0),  # false alarm
        (42.5, 43.0),  # 0.5 s after (40, 42) ends: within the tolerance, hit with a lag of 2.5
        (62.0, 63.0),  # exactly the tolerance after (60, 61): hit, lag 2.0
        (150.0, 151.0),  # after the observed record ends: not compared
    ]
    result = match_episodes(predicted, observed, (0.0, 100.0), tolerance_s=1.0)
    assert result == {
        "observed_episodes": 4,
        "hits": 3,
        "misses": 1,
        "false_alarms": 1,
        "median_onset_lead_s": -2.0,
    }
    assert (
        match_episodes(predicted, observed, (0.0, 149.5), 1.0)["false_alarms"] == 2
    )  # within the tolerance of the record
    tight = match_episodes(predicted, observed, (0.0, 100.0), tolerance_s=0.4)
    assert (tight["hits"], tight["misses"], tight["false_alarms"]) == (1, 3, 3)
    assert tight["median_onset_lead_s"] == 1.0


def test_matching_without_episodes_or_observations():
    empty = {
        "observed_episodes": 0,
        "hits": 0,
        "misses": 0,
        "false_alarms": 0,
        "median_onset_lead_s": None,
    }
    assert match_episodes([], [], (0.0, 5.0)) == empty
    assert match_episodes([(1.0, 2.0)], [], (0.0, 5.0))["false_alarms"] == 1
    assert (
        match_episodes([(1.0, 2.0)], [], None) == empty
    )  # no observed sample at all: nothing to compare with
    assert match_episodes([], [(1.0, 2.0)], (0.0, 5.0))["misses"] == 1


def _episodes_one_by_one(stamps, active, expiry):
    """The episode rule with expiries written out sample by sample (the reference for
    EpisodeTracker)."""
    episodes, held = [], 0.0
    for k, (stamp, on) in enumerate(zip(stamps, active)):
        if k:
            until = min(stamp, expiry[k - 1])
            held += max(0.0, until - stamps[k - 1])
            if active[k - 1] and not (on and expiry[k - 1] >= stamp):
                episodes[-1][1] = until
            if on and not (active[k - 1] and expiry[k - 1] >= stamp):
                episodes.append([stamp, None])
        elif on:
            episodes.append([stamp, None])
    return [(start, stamps[-1] if end is None else end) for start, end in episodes], held


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 2.0), st.booleans(), st.floats(0.0, 1.5)), min_size=1, max_size=60
    ),
    st.lists(st.integers(1, 59), max_size=4),
)
def test_episodes_end_at_the_expiry_of_their_last_sample(steps, cuts):
    """A gap longer than a sample's hold ends its episode there (a pause inside a squeal is no
    episode), in any batches."""
    stamps = np.cumsum([step for step, _, _ in steps])
    active = np.array([on for _, on, _ in steps])
    expiry = stamps + np.array([hold for _, _, hold in steps])
    expected, held = _episodes_one_by_one(stamps.tolist(), active.tolist(), expiry.tolist())
    tracker = EpisodeTracker()
    cuts = sorted({cut for cut in cuts if cut < len(steps)})
    for part in zip(np.split(stamps, cuts), np.split(active, cuts), np.split(expiry, cuts)):
        tracker.add(*part)
    assert tracker.episodes() == expected and tracker.held_s == pytest.approx(held)


def test_a_long_pause_inside_an_episode():
    tracker = EpisodeTracker()
    tracker.add([0.0, 1.0, 3601.0, 3602.0], [True, True, True, False], [0.5, 1.5, 3601.5, 3602.5])
    assert (
        tracker.episodes() == [(0.0, 0.5), (1.0, 1.5), (3601.0, 3601.5)] and tracker.held_s == 1.5
    )
    observed = EpisodeTracker()
    observed.add_in_order([0.0, 0.1, 3600.0], [True, True, False], hold_s=0.5)
    assert observed.episodes() == [(0.0, 0.6)]
