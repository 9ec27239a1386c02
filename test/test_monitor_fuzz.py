"""Random and hostile samples (hypothesis): no exception, never a NaN risk, counts right.

200 sequences of at least 50 samples each: at least 10 000 samples in all, with NaN,
inf, huge, negative, unset (0), backward-jumping and out-of-order stamps and values.
"""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from squeal_ros.model.reference import REFERENCE
from squeal_ros.monitor import Monitor, Sample, Status
from squeal_ros.parameters import INPUTS

EXAMPLES, MIN_SAMPLES = 200, 50
RANGES = {name: spec[4] for name, spec in INPUTS.items()}
PLAUSIBLE = {
    "alpha": (-0.03, 0.03),
    "speed": (-2 * REFERENCE.speed_m_s, 2 * REFERENCE.speed_m_s),
    "load": (2e4, 7e4),
}
HOSTILE = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 5e-324])

names = st.sampled_from(["alpha", "speed", "load"])
steps = st.one_of(st.floats(0.0, 0.05), st.floats(-1.0, 0.0), HOSTILE)  # forward, late, absurd (s)


@st.composite
def sample_steps(draw):
    name = draw(names)
    value = draw(
        st.one_of(
            st.floats(*PLAUSIBLE[name]), st.floats(allow_nan=True, allow_infinity=True), HOSTILE
        )
    )
    return name, draw(steps), value


def stamped(steps_list):
    """Samples from (name, step, value):
    forward steps advance the clock, late and absurd ones stay single."""
    clock, samples = 0.0, []
    for name, step, value in steps_list:
        stamp = clock + step if math.isfinite(step) else step
        clock = max(clock, stamp) if math.isfinite(step) and step >= 0 else clock
        samples.append(Sample(stamp, name, value))
    return samples


class Reference:
    """The documented stamp and counting rules, written out independently of the monitor
    (no reference times)."""

    def __init__(self, tolerance_s):
        self.tolerance_s = tolerance_s
        self.latest = {name: -math.inf for name in PLAUSIBLE}
        self.rejected = dict.fromkeys(PLAUSIBLE, 0)
        self.out_of_order = dict.fromkeys(PLAUSIBLE, 0)
        self.unset = dict.fromkeys(PLAUSIBLE, 0)
        self.resets = 0

    def take(self, name, stamp, value) -> bool:
        """Count one sample; whether it is in order (it may bring an assessment)."""
        if not math.isfinite(stamp) or stamp == 0.0:
            self.rejected[name] += 1
            self.unset[name] += stamp == 0.0
            return False
        if stamp < self.latest[name] - self.tolerance_s:  # time went back: a reset
            self.latest = dict.fromkeys(self.latest, -math.inf)
            self.resets += 1
        if stamp < self.latest[name]:
            self.out_of_order[name] += 1
            return False
        self.latest[name] = stamp
        low, high = RANGES[name]
        if not (math.isfinite(value) and low <= value <= high):
            self.rejected[name] += 1
        return True


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(st.lists(sample_steps(), min_size=MIN_SAMPLES, max_size=80), st.booleans())
def test_hostile_streams(steps_list, rate_limited):
    monitor = Monitor({"risk.samples": 16, "monitor.max_rate_hz": 100.0 if rate_limited else 0.0})
    reference = Reference(monitor.values["monitor.time_jump_tolerance_s"])
    for sample in stamped(steps_list):
        in_order = reference.take(sample.name, sample.stamp_s, sample.value)
        assessment = monitor.update(sample)
        assert monitor.resets == reference.resets
        if assessment is None:
            assert rate_limited or not in_order
            continue
        assert in_order
        assert assessment.unset == reference.unset and assessment.resets == reference.resets
        assert assessment.future == dict.fromkeys(
            PLAUSIBLE, 0
        )  # no reference times: no future stamps
        assert assessment.risk is None or 0.0 <= assessment.risk <= 1.0
        assert (assessment.risk is None) == (
            assessment.status is Status.STALE or assessment.message.startswith("outside")
        )
        assert math.isfinite(assessment.stamp_s)
        assert (
            assessment.rejected == reference.rejected
            and assessment.out_of_order == reference.out_of_order
        )
        if assessment.status is not Status.STALE:
            for name_ in PLAUSIBLE:
                low, high = RANGES[name_]
                assert (
                    low
                    <= getattr(
                        assessment,
                        {"alpha": "alpha_rad", "speed": "speed_m_s", "load": "load_n"}[name_],
                    )
                    <= high
                )
    final = monitor.current(math.inf)
    assert final.status is Status.STALE and final.risk is None


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(sample_steps(), min_size=MIN_SAMPLES, max_size=80))
def test_hostile_streams_batched_equal_live(steps_list):
    samples = stamped(steps_list)
    live = Monitor({"risk.samples": 16})
    assert Monitor({"risk.samples": 16}).process(samples) == [
        a for a in map(live.update, samples) if a is not None
    ]
