"""The monitor's clock: reference times, future and unset stamps, time going back, gaps.

Hypothesis streams (as the node sees them: a reference time per sample) are checked against
the rules written out independently, and one sample at a time against whole arrays, bit for bit.
"""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from squeal_ros.model.reference import REFERENCE
from squeal_ros.monitor import Monitor, Sample, Status

V, N = REFERENCE.speed_m_s, REFERENCE.load_n
FAST = {"risk.samples": 16}
NAMES = ("alpha", "speed", "load")
T0 = 1000.0  # s: where the streams' reference clock starts
MAX_FUTURE_S, TOLERANCE_S = 0.5, 0.25  # the parameters' defaults


def fresh(monitor, now_s, alpha=0.02):
    """One sample of each input stamped and received at ``now_s``; the last assessment."""
    assessment = None
    for name, value in (("speed", V), ("load", N), ("alpha", alpha)):
        assessment = monitor.update(Sample(now_s, name, value), now_s)
    return assessment


# -- the cases of the issue, one by one ----------------------------------------------------


def test_one_stamp_far_in_the_future_is_rejected_and_the_fresh_inputs_stay_fresh(wheel):
    monitor = Monitor(FAST, wheel)
    fresh(monitor, T0)
    assert (
        monitor.update(Sample(T0 + 3600.0, "speed", V), T0 + 0.01) is None
    )  # an Odometry 1 h ahead
    after = monitor.update(Sample(T0 + 0.02, "speed", V), T0 + 0.02)
    assert after is not None and after.status is Status.ERROR and after.stamp_s == T0 + 0.02
    assert after.future == {"alpha": 0, "speed": 1, "load": 0} and after.rejected["speed"] == 1
    assert after.out_of_order["speed"] == 0 and monitor.resets == 0
    for k in range(1, 10):  # the following samples are taken as usual
        assert fresh(monitor, T0 + 0.02 + 0.01 * k).status is Status.ERROR
    assert monitor.current(T0 + 0.2).status is Status.ERROR  # never adopted as the clock


def test_a_stamp_ahead_within_max_future_is_taken(wheel):
    monitor = Monitor(FAST, wheel)
    fresh(monitor, T0)
    ahead = monitor.update(Sample(T0 + MAX_FUTURE_S, "alpha", 0.005), T0)
    assert (
        ahead.future["alpha"] == 0
        and ahead.alpha_rad == 0.005
        and ahead.stamp_s == T0 + MAX_FUTURE_S
    )


def test_unset_stamps_are_rejected_and_counted(wheel):
    monitor = Monitor(FAST, wheel)
    fresh(monitor, T0)
    assert monitor.update(Sample(0.0, "load", N), T0 + 0.01) is None
    assert monitor.update(Sample(0.0, "load", N)) is None  # without a reference time too
    later = fresh(monitor, T0 + 0.02)
    assert later.unset == {"alpha": 0, "speed": 0, "load": 2} and later.rejected["load"] == 2
    assert later.status is Status.ERROR
    only_unset = Monitor(FAST, wheel)
    for k in range(5):
        assessment = only_unset.update(Sample(T0 + 0.01 * k, "speed", V), T0 + 0.01 * k)
        only_unset.update(Sample(T0 + 0.01 * k, "alpha", 0.01), T0 + 0.01 * k)
        only_unset.update(Sample(0.0, "load", N), T0 + 0.01 * k)
    assert assessment.status is Status.STALE and "no valid load sample" in assessment.message
    assert only_unset.current(T0 + 0.05).unset["load"] == 5


def test_clock_going_back_resets_and_never_republishes_the_old_assessment(wheel):
    """/clock jumping back 100 s (ros2 bag play --loop): a reset, STALE, then fresh assessments."""
    monitor = Monitor(FAST, wheel)
    before = fresh(monitor, T0, alpha=0.025)
    assert before.status is Status.ERROR and monitor.resets == 0
    back = T0 - 100.0
    first = monitor.update(Sample(back, "alpha", 0.005), back)
    assert monitor.resets == 1 and first.resets == 1
    assert (
        first.status is Status.STALE
        and first.stamp_s == back
        and "no valid speed sample" in first.message
    )
    assert first.out_of_order == {"alpha": 0, "speed": 0, "load": 0}
    again = fresh(monitor, back + 0.01, alpha=0.005)
    assert again.status is Status.OK and again.stamp_s == back + 0.01 and again.alpha_rad == 0.005
    assert monitor.current(back + 0.02) == again and monitor.current(back + 0.02).resets == 1


def test_a_clock_step_back_within_the_tolerance_drops_samples_without_a_reset(wheel):
    monitor = Monitor(FAST, wheel)
    fresh(monitor, T0)
    for k in range(5):  # the clock stepped back by 0.2 s: samples out of order, no assessment
        now = T0 - 0.2 + 0.01 * k
        assert monitor.update(Sample(now, "alpha", 0.01), now) is None
    assert monitor.resets == 0
    assert fresh(monitor, T0 + 0.01).out_of_order["alpha"] == 5


def test_stamps_going_back_reset_without_a_reference_time(wheel):
    monitor = Monitor(FAST, wheel)
    for name, value in (("speed", V), ("load", N), ("alpha", 0.025)):
        monitor.update(Sample(T0, name, value))
    reset = monitor.update(Sample(T0 - 10.0, "speed", V))
    assert monitor.resets == 1 and reset.status is Status.STALE and reset.stamp_s == T0 - 10.0


def test_current_after_the_clock_went_back_is_stale(wheel):
    """The node's diagnostics timer after /clock jumped back, before the next sample:
    no old assessment."""
    monitor = Monitor(FAST, wheel)
    fresh(monitor, T0, alpha=0.025)
    stale = monitor.current(T0 - 100.0)
    assert stale.status is Status.STALE and "stamped 100 s ahead" in stale.message
    assert monitor.resets == 0 and monitor.current(T0 + 0.1).status is Status.ERROR  # read-only


def test_a_gap_costs_nothing_and_goes_stale(wheel):
    monitor = Monitor(FAST, wheel)
    fresh(monitor, T0, alpha=0.025)
    after = fresh(monitor, T0 + 1e6, alpha=0.025)  # all three fresh again after 11.6 days
    assert after.status is Status.ERROR and monitor.resets == 0
    assert monitor.current(T0 + 5e5).status is Status.STALE


# -- hypothesis streams --------------------------------------------------------------------

# Per sample: which input, how the reference clock moves, how the stamp relates to it, the value.
CLOCK_STEPS = st.one_of(
    st.floats(0.0, 0.02),
    st.floats(0.0, 0.02),
    st.floats(-0.2, 0.0),
    st.sampled_from([-100.0, -1.0, 1e6, 3600.0]),
)
STAMP_KINDS = st.sampled_from(
    ["now", "now", "now", "lag", "ahead", "future", "far_future", "unset", "nan", "back"]
)
VALUES = {
    "alpha": st.floats(0.0, 0.03),
    "speed": st.sampled_from([V, -V, 0.1, 100.0]),
    "load": st.sampled_from([N, 500.0, math.nan]),
}


@st.composite
def streams(draw):
    now, steps = T0, []
    for _ in range(draw(st.integers(20, 60))):
        name = draw(st.sampled_from(NAMES))
        now += draw(CLOCK_STEPS)
        kind = draw(STAMP_KINDS)
        stamp = {
            "now": now,
            "lag": now - 0.1,
            "ahead": now + 0.4,
            "future": now + 0.6,
            "far_future": now + 1e6,
            "unset": 0.0,
            "nan": math.nan,
            "back": now - 5.0,
        }[kind]
        steps.append((Sample(stamp, name, draw(VALUES[name])), now))
    return steps


class Rules:
    """The README's rules for stamps and reference times, one sample at a time."""

    def __init__(self):
        self.latest = dict.fromkeys(NAMES, -math.inf)
        self.reference = -math.inf
        self.clock = -math.inf
        self.resets = 0
        self.counts = {
            kind: dict.fromkeys(NAMES, 0)
            for kind in ("rejected", "out_of_order", "future", "unset")
        }

    def reset(self):
        self.latest, self.reference, self.clock = (
            dict.fromkeys(NAMES, -math.inf),
            -math.inf,
            -math.inf,
        )
        self.resets += 1

    def take(self, sample: Sample, reference_s: float) -> bool:
        name, stamp = sample.name, sample.stamp_s
        if reference_s < self.reference - TOLERANCE_S:
            self.reset()
        self.reference = max(self.reference, reference_s)
        reason = (
            "unset" if stamp == 0.0 else "future" if stamp - reference_s > MAX_FUTURE_S else None
        )
        if reason or not math.isfinite(stamp):
            self.counts["rejected"][name] += 1
            if reason:
                self.counts[reason][name] += 1
            return False
        if stamp < self.latest[name] - TOLERANCE_S:
            self.reset()
            self.reference = reference_s  # the reset's sample starts the reference clock afresh
        if stamp < self.latest[name]:
            self.counts["out_of_order"][name] += 1
            return False
        self.latest[name] = stamp
        self.clock = max(self.clock, stamp)
        low, high = {"alpha": (-0.2, 0.2), "speed": (-60.0, 60.0), "load": (1e3, 3e5)}[name]
        if not low <= sample.value <= high:
            self.counts["rejected"][name] += 1
        return True


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(streams())
def test_streams_follow_the_rules(stream):
    monitor, rules = Monitor(FAST), Rules()
    for sample, reference_s in stream:
        in_order = rules.take(sample, reference_s)
        assessment = monitor.update(sample, reference_s)
        assert monitor.resets == rules.resets
        assert (assessment is not None) == in_order
        if assessment is None:
            continue
        assert (
            assessment.stamp_s == rules.clock <= rules.reference + MAX_FUTURE_S
        )  # never a future stamp
        assert assessment.resets == rules.resets
        for kind, counts in rules.counts.items():
            assert getattr(assessment, kind) == counts, kind
        assert assessment.risk is None or 0.0 <= assessment.risk <= 1.0


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(streams(), st.lists(st.integers(0, 60), max_size=3), st.booleans())
def test_one_by_one_equals_arrays_bit_for_bit(stream, cuts, rate_limited):
    values = {**FAST, "monitor.max_rate_hz": 50.0 if rate_limited else 0.0}
    samples = [sample for sample, _ in stream]
    references = [reference for _, reference in stream]
    live = Monitor(values)
    one_by_one = [a for a in (live.update(s, r) for s, r in stream) if a is not None]
    batched, monitor, start = [], Monitor(values), 0
    for stop in sorted({min(cut, len(stream)) for cut in cuts}) + [len(stream)]:
        part = slice(start, stop)
        index = [monitor.inputs.index(sample.name) for sample in samples[part]]
        columns, _ = monitor.process_arrays(
            [s.stamp_s for s in samples[part]],
            index,
            [s.value for s in samples[part]],
            reference_s=references[part],
        )
        assert np.all(np.diff(columns.trigger) > 0)
        batched += [columns.row(k) for k in range(len(columns))]
        start = stop
    assert batched == one_by_one and monitor.resets == live.resets
    assert Monitor(values).process(samples, references) == one_by_one
    end = references[-1] + 0.1
    assert monitor.current(end) == live.current(end)
