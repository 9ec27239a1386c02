"""The live path of one sample (Monitor.update: the model glue, the risk and alpha_c in floats)
against the arrays (Monitor.process_arrays), bit for bit, and the pieces it is made of.

Bit for bit means every field of every assessment of the same type and, for floats, the same
bits (``float.hex``: -0.0 and 0.0 differ, NaN equals NaN), over random streams that mostly
reach the model, with the default 256 draws, measured friction in place of its draws, and a
wheel whose amplitudes depend on the lateral offset.
"""

import copy
import math
import pickle
import warnings
from dataclasses import fields

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from squeal_ros.model.creep import lateral_damping
from squeal_ros.model.reference import REFERENCE
from squeal_ros.model.unstable_share import point_unstable_share, unstable_share
from squeal_ros.monitor import Monitor, Sample, Status
from squeal_ros.monitor.friction_draws import FrictionDraws, unit_sobol
from squeal_ros.monitor.monitor import Assessment
from squeal_ros.wheel_file import load_wheel

V, N = REFERENCE.speed_m_s, REFERENCE.load_n
T0 = 100.0  # s: where the streams' stamps start (a stamp 0 is unset)
OFFSET_WHEEL = "generic_metro_0p85.yaml"  # amplitudes tabulated at 7 lateral offsets
SLOW = [HealthCheck.too_slow, HealthCheck.data_too_large]


def bits(value):
    """``value`` with every float as its exact bits, the type of every item kept."""
    if isinstance(value, float):
        return "float", value.hex()
    if isinstance(value, tuple | list):
        return type(value).__name__, tuple(bits(item) for item in value)
    if isinstance(value, dict):
        return "dict", tuple((key, bits(item)) for key, item in value.items())
    return type(value).__name__, value


def assessment_bits(assessment):
    return (
        None
        if assessment is None
        else [bits(getattr(assessment, f.name)) for f in fields(assessment)]
    )


# Per sample: the input, the stamp step (s), the value kind; values mostly where the model runs.
VALUES = {
    "alpha": st.one_of(st.floats(-0.03, 0.03), st.sampled_from([0.0, -0.0, 0.0132])),
    "speed": st.one_of(st.floats(0.5 * V, 2 * V), st.sampled_from([-V, 0.1, -0.0])),
    "load": st.one_of(st.floats(2e4, 7e4), st.sampled_from([N, math.nan])),
    "mu_s": st.one_of(st.floats(0.05, 0.6), st.sampled_from([0.0, -0.0])),
    "gamma": st.one_of(st.floats(-0.5, 0.2), st.sampled_from([-0.0, 0.0, -0.1])),
    "lateral_offset": st.one_of(st.floats(-0.03, 0.03), st.sampled_from([-0.03, 0.03, 0.5])),
}
FRESH = {"alpha": 0.02, "speed": V, "load": N, "mu_s": 0.4, "gamma": -0.1, "lateral_offset": 0.0}
STEPS = st.one_of(st.floats(0.0, 0.01), st.just(0.0), st.sampled_from([-0.001, 0.3, -1.0]))


@st.composite
def streams(draw, names):
    """(sample, reference time) pairs: every input fresh first, then random ones."""
    clock, stream = T0, []
    for name in names:  # 10 ms apart: past a rate limit of 100 Hz or more
        clock += 0.01
        stream.append((Sample(clock, name, FRESH[name]), clock))
    for _ in range(draw(st.integers(10, 40))):
        name = draw(st.sampled_from(names))
        step = draw(STEPS)
        clock = max(T0, clock + step) if step >= 0 else clock
        stamp = clock if step >= 0 else clock + step  # late samples are out of order
        stream.append((Sample(stamp, name, draw(VALUES[name])), clock))
    return stream


CASES = st.sampled_from(
    [
        ({}, "metro_0p85.yaml"),  # the defaults: 256 approximate draws, coupled nominal analysis
        ({"inputs.mu_s.topic": "mu"}, "metro_0p85.yaml"),  # measured mu_s, drawn gamma
        ({"inputs.mu_s.topic": "mu", "inputs.gamma.topic": "g"}, "metro_0p85.yaml"),  # no draws
        ({"risk.samples": 0, "analysis.method": "approximate"}, "metro_0p85.yaml"),
        ({"risk.samples": 3, "risk.method": "coupled"}, "metro_0p85.yaml"),
        ({"inputs.lateral_offset.topic": "u", "risk.samples": 64}, OFFSET_WHEEL),
        ({"monitor.max_rate_hz": 200.0, "status.min_hold_s": 0.005}, "metro_0p85.yaml"),
    ]
)
WHEELS = {}


def wheel_of(name):
    if name not in WHEELS:
        WHEELS[name] = load_wheel(name)
    return WHEELS[name]


@settings(max_examples=50, deadline=None, suppress_health_check=SLOW)
@given(st.data(), CASES, st.booleans())
def test_update_equals_process_arrays_bit_for_bit(data, case, with_reference):
    values, wheel_name = case
    live = Monitor(values, wheel_of(wheel_name))
    stream = data.draw(streams(live.inputs))
    references = [reference for _, reference in stream] if with_reference else None
    one_by_one = [
        assessment_bits(a)
        for a in (live.update(s, r if with_reference else None) for s, r in stream)
        if a is not None
    ]
    batch = Monitor(values, wheel_of(wheel_name))
    samples = [sample for sample, _ in stream]
    columns, _ = batch.process_arrays(
        [s.stamp_s for s in samples],
        [batch.inputs.index(s.name) for s in samples],
        [s.value for s in samples],
        reference_s=references,
    )
    assert [assessment_bits(columns.row(k)) for k in range(len(columns))] == one_by_one
    modelled = [a for a in one_by_one if a[_FIELD["growth_rate_db_s"]][1] is not None]
    assert modelled  # the streams reach the model
    end = stream[-1][1]
    assert assessment_bits(batch.current(end)) == assessment_bits(live.current(end))
    # one monitor through both paths in turn (they share the held state and the alpha_c cache)
    mixed, cut = Monitor(values, wheel_of(wheel_name)), data.draw(st.integers(0, len(stream)))
    turns = [mixed.update(s, r if with_reference else None) for s, r in stream[:cut]]
    rest, _ = mixed.process_arrays(
        [s.stamp_s for s in samples[cut:]],
        [mixed.inputs.index(s.name) for s in samples[cut:]],
        [s.value for s in samples[cut:]],
        reference_s=references[cut:] if with_reference else None,
    )
    turns += [rest.row(k) for k in range(len(rest))]
    turns += [mixed.update(s, r if with_reference else None) for s, r in stream[:3]]
    live_again = [live.update(s, r if with_reference else None) for s, r in stream[:3]]
    assert [assessment_bits(a) for a in turns if a is not None] == one_by_one + [
        assessment_bits(a) for a in live_again if a is not None
    ]


_FIELD = {f.name: k for k, f in enumerate(fields(Assessment))}


def draws(count):
    return FrictionDraws(unit_sobol(count, 5), (0.2, 0.6), (-0.5, 0.1))


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-0.04, 0.04),
    st.floats(0.5, 40.0),
    st.floats(1e3, 2e5),
    st.floats(-0.03, 0.03),
    st.sampled_from([1, 7, 256]),
    st.sampled_from(["draws", "mu_s", "gamma", "both"]),
    st.sampled_from(["metro_0p85.yaml", OFFSET_WHEEL]),
)
def test_point_unstable_share_is_unstable_share_of_one_point_bit_for_bit(
    contact, alpha, speed, load, offset, count, measured, wheel_name
):
    wheel, d = wheel_of(wheel_name), draws(count)
    mu = 0.35 if measured in ("mu_s", "both") else None
    gamma = -0.2 if measured in ("gamma", "both") else None
    point = point_unstable_share(
        wheel,
        contact,
        alpha,
        speed,
        load,
        offset,
        d.mu_s if mu is None else mu,
        d.gamma_s_per_m if gamma is None else gamma,
    )
    # the same point inside a batch of others
    batch = unstable_share(
        wheel,
        contact,
        np.array([0.01, alpha, 0.02]),
        np.array([V, speed, 3.0]),
        np.array([N, load, 6e4]),
        np.array([0.0, offset, 0.01]),
        d.mu_s[None] if mu is None else np.full((3, 1), mu),
        d.gamma_s_per_m[None] if gamma is None else np.full((3, 1), gamma),
    )
    assert type(point) is float and point.hex() == float(batch[1]).hex()
    # c_yy itself, draw by draw: the point as floats against it as a (P, 1) column
    floats = lateral_damping(
        alpha, speed, load, d.mu_s if mu is None else mu, d.gamma_s_per_m, contact
    )
    columns = lateral_damping(
        np.array([[0.01], [alpha]]),
        np.array([[V], [speed]]),
        np.array([[N], [load]]),
        d.mu_s[None] if mu is None else np.full((2, 1), mu),
        d.gamma_s_per_m[None],
        contact,
    )
    assert floats.tobytes() == columns[1].tobytes()


def test_a_constructed_assessment_is_the_dataclass_one(wheel):
    """The live path's assessments (made without the dataclass __init__, the message of a
    modelled one written when first read) compare, print, pickle and copy as the dataclass's."""
    monitor = Monitor({"risk.samples": 16}, wheel)
    made = {}
    for name, value in (("speed", V), ("load", N), ("alpha", 0.02)):
        made["modelled"] = monitor.update(Sample(T0, name, value))
    made["stationary"] = monitor.update(Sample(T0, "speed", 0.1))
    made["stale"] = monitor.current(T0 + 10.0)
    for kind, assessment in made.items():
        for copied in (
            pickle.loads(pickle.dumps(assessment)),
            copy.copy(assessment),
            copy.deepcopy(assessment),
        ):
            assert copied == assessment and repr(copied) == repr(assessment), kind
        plain = Assessment(**{f.name: getattr(assessment, f.name) for f in fields(Assessment)})
        assert plain == assessment and repr(plain) == repr(assessment), kind
        assert pickle.dumps(plain) == pickle.dumps(assessment), kind
        assert list(vars(plain)) == [f.name for f in fields(Assessment)]
    modelled = made["modelled"]
    assert modelled.status is Status.ERROR and modelled.message.startswith("risk 1.00, ")
    assert made["stationary"].message.startswith("stationary: ")
    assert made["stale"].message.startswith("stale: ")
    try:
        modelled.no_such_field  # noqa: B018
    except AttributeError as error:
        assert "no_such_field" in str(error)
    else:
        raise AssertionError("an unknown attribute must raise AttributeError")


@settings(max_examples=20, deadline=None, suppress_health_check=SLOW)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["alpha", "speed", "load"]),
            st.sampled_from([1e308, -1e308, 5e-324, -5e-324, 1.0, math.inf]),
        ),
        min_size=5,
        max_size=30,
    ),
    st.sampled_from([None, 1e308, -1e308]),
)
def test_hostile_stamps_under_a_rate_limit_warn_nothing(samples, reference):
    """Stamps ±1e308 differ by more than the largest float: an intended ±inf, no RuntimeWarning,
    on both paths alike."""
    values = {"risk.samples": 4, "monitor.max_rate_hz": 10.0}
    plausible = {"alpha": 0.02, "speed": V, "load": N}
    stream = [Sample(stamp, name, plausible[name]) for name, stamp in samples]
    references = None if reference is None else [reference] * len(stream)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        live = Monitor(values)
        one_by_one = [
            assessment_bits(a)
            for a in (live.update(s, reference) for s in stream)
            if a is not None
        ]
        batched = Monitor(values).process(stream, references)
    assert [assessment_bits(a) for a in batched] == one_by_one
