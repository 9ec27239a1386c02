"""The monitor without ROS:
sequences, validation, staleness, stationary, hysteresis, rate limit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from squeal_ros.model.reference import REFERENCE
from squeal_ros.monitor import Monitor, Sample, Status
from squeal_ros.monitor.outputs import OUTPUT_TYPES, diagnostic_status, output_columns, outputs
from squeal_ros.monitor.status import StatusLatch, Thresholds
from squeal_ros.parameters import ParameterError

V, N = REFERENCE.speed_m_s, REFERENCE.load_n  # 20 km/h, 45 kN: alpha_c = 13.2 mrad
FAST = {"risk.samples": 32}
T0 = 100.0  # s: the stamp the tests' times count from (a stamp 0 is unset)


def feed(monitor, stamp_s, **values):
    """Samples at one stamp (s after T0), in the order given; the last assessment."""
    assessment = None
    for name, value in values.items():
        assessment = monitor.update(Sample(T0 + stamp_s, name, value))
    return assessment


def test_stale_until_every_required_input_has_a_valid_sample(wheel):
    monitor = Monitor(FAST, wheel)
    assert monitor.inputs == ("alpha", "speed", "load")
    first = feed(monitor, 0.0, alpha=0.02)
    assert first.status is Status.STALE and first.risk is None
    assert "no valid speed sample" in first.message and "no valid load sample" in first.message
    assert feed(monitor, 0.0, speed=V).status is Status.STALE
    assessment = feed(monitor, 0.0, load=N)
    assert assessment.status is not Status.STALE and assessment.risk is not None


def test_assessment_below_and_above_alpha_c(wheel):
    monitor = Monitor(FAST, wheel)
    below = feed(monitor, 0.0, speed=V, load=N, alpha=0.005)
    assert below.status is Status.OK and below.risk == 0.0 and below.unstable is False
    assert below.alpha_c_rad == pytest.approx(0.0132, abs=1e-4)
    assert below.margin_rad == pytest.approx(0.005 - below.alpha_c_rad)
    assert below.predicted_mode is None and below.predicted_frequency_hz is None
    assert (
        len(below.growth_rate_db_s) == len(below.mode_names) == 8
        and max(below.growth_rate_db_s) < 0
    )
    assert below.max_growth_rate_db_s == max(below.growth_rate_db_s)
    above = feed(monitor, 1.0, speed=V, load=N, alpha=0.025)
    assert above.status is Status.ERROR and above.risk == 1.0 and above.unstable is True
    index = above.mode_names.index(above.predicted_mode)
    assert above.max_growth_rate_db_s == above.growth_rate_db_s[index] > 0
    assert above.predicted_frequency_hz == pytest.approx(
        wheel.natural_frequency_hz[index], rel=0.01
    )
    assert above.predicted_frequency_hz != wheel.natural_frequency_hz[index]  # damped, coupled
    assert above.predicted_mode in above.message and "risk 1.00" in above.message
    assert (above.alpha_rad, above.speed_m_s, above.load_n) == (0.025, V, N)
    assert (above.mu_s, above.gamma_s_per_m, above.lateral_offset_m) == (0.4, -0.1, 0.0)


def test_signs_of_speed_and_angle_of_attack(wheel):
    reference = feed(Monitor(FAST, wheel), 0.0, speed=V, load=N, alpha=0.015)
    for speed, alpha in ((-V, 0.015), (V, -0.015), (-V, -0.015)):
        mirrored = feed(Monitor(FAST, wheel), 0.0, speed=speed, load=N, alpha=alpha)
        assert (mirrored.speed_m_s, mirrored.alpha_rad) == (speed, alpha)
        assert mirrored.risk == reference.risk and mirrored.margin_rad == reference.margin_rad
        assert mirrored.growth_rate_db_s == pytest.approx(reference.growth_rate_db_s)


def test_invalid_samples_are_counted_and_the_last_good_value_kept(wheel):
    monitor = Monitor(FAST, wheel)
    feed(monitor, 0.0, speed=V, load=N, alpha=0.005)
    bad = [math.nan, math.inf, -math.inf, 0.3, -0.3, 1e308, "x", None]
    for k, value in enumerate(bad):
        assessment = monitor.update(Sample(T0 + 0.01 * (k + 1), "alpha", value))
        assert assessment.alpha_rad == 0.005 and assessment.risk == 0.0
    assert assessment.rejected == {"alpha": len(bad), "speed": 0, "load": 0}
    feed(monitor, 0.1, speed=100.0, load=-5.0)
    assessment = feed(monitor, 0.1, load=500.0)  # below inputs.load.min = 1 kN
    assert assessment.rejected == {"alpha": len(bad), "speed": 1, "load": 2}
    assert (assessment.speed_m_s, assessment.load_n) == (V, N)
    assert (
        monitor.update(Sample(math.nan, "alpha", 0.01)) is None
    )  # an invalid stamp brings no assessment
    assert feed(monitor, 0.2, alpha=0.01).rejected["alpha"] == len(bad) + 1


def test_out_of_order_samples_are_dropped_per_input(wheel):
    monitor = Monitor(FAST, wheel)
    feed(monitor, 0.8, speed=V)
    feed(monitor, 1.0, load=N, alpha=0.01)
    assert monitor.update(Sample(T0 + 0.9, "alpha", 0.02)) is None  # out of order: no assessment
    same = feed(monitor, 1.0, alpha=0.005)  # equal stamps are in order (sim time steps)
    assert same.out_of_order == {"alpha": 1, "speed": 0, "load": 0} and same.alpha_rad == 0.005
    assert same.stamp_s == T0 + 1.0 and monitor.resets == 0  # the monitor clock did not go back
    other = feed(monitor, 0.9, speed=V)  # older than alpha, but in order for speed
    assert other.out_of_order["speed"] == 0 and other.stamp_s == T0 + 1.0


def test_staleness_and_recovery(wheel):
    monitor = Monitor({**FAST, "monitor.stale_timeout_s": 0.5}, wheel)
    fresh = feed(monitor, 0.0, speed=V, load=N, alpha=0.025)
    assert fresh.status is Status.ERROR
    assert feed(monitor, 0.5, alpha=0.025).status is Status.ERROR  # exactly the timeout: fresh
    stale = feed(monitor, 0.6, alpha=0.025)
    assert stale.status is Status.STALE and stale.risk is None and stale.unstable is None
    assert (
        "speed 0.6 s old" in stale.message
        and "load 0.6 s old" in stale.message
        and "alpha" not in stale.message
    )
    assert (stale.speed_m_s, stale.load_n) == (V, N)  # the last good values, still reported
    assert feed(monitor, 0.7, speed=V).status is Status.STALE  # load still stale
    recovered = feed(monitor, 0.7, load=N)
    assert recovered.status is Status.ERROR and recovered.risk == 1.0  # no hold after STALE


def test_rejected_samples_let_an_input_go_stale(wheel):
    monitor = Monitor(FAST, wheel)
    feed(monitor, 0.0, speed=V, load=N, alpha=0.01)
    for k in range(1, 8):
        assessment = feed(monitor, 0.1 * k, speed=V, load=N, alpha=math.nan)
    assert assessment.status is Status.STALE and "alpha 0.7 s old" in assessment.message
    assert assessment.rejected["alpha"] == 7


def test_stationary_gives_risk_zero_and_ok_at_once(wheel):
    monitor = Monitor(FAST, wheel)
    assert feed(monitor, 0.0, speed=V, load=N, alpha=0.03).status is Status.ERROR
    for speed in (0.2, -0.2, 0.0):
        stopped = feed(monitor, 0.1, speed=speed)
        assert stopped.stationary and stopped.risk == 0.0 and stopped.status is Status.OK
        assert (
            stopped.unstable is False
            and stopped.alpha_c_rad is None
            and stopped.growth_rate_db_s is None
        )
        assert stopped.message.startswith("stationary")
    zero_threshold = Monitor({**FAST, "monitor.stationary_speed_m_s": 0.0}, wheel)
    assert feed(
        zero_threshold, 0.0, speed=0.0, load=N, alpha=0.03
    ).stationary  # the model needs V_x > 0
    assert not feed(zero_threshold, 0.0, speed=0.2).stationary


def test_outside_the_model_when_friction_vanishes(wheel):
    monitor = Monitor(FAST, wheel)
    assessment = feed(monitor, 0.0, speed=50.0, load=N, alpha=0.15)  # 0.4 - 0.1 * 50 * 0.15 < 0
    assert assessment.status is Status.ERROR and assessment.risk is None
    assert assessment.message.startswith("outside the model")


def test_thresholds_and_latch():
    thresholds = Thresholds(warn_on=0.3, warn_off=0.2, error_on=0.7, error_off=0.6)
    assert [thresholds.level(Status.OK, r) for r in (0.29, 0.3, 0.69, 0.7)] == [
        Status.OK,
        Status.WARN,
        Status.WARN,
        Status.ERROR,
    ]
    assert [thresholds.level(Status.WARN, r) for r in (0.19, 0.2, 0.7)] == [
        Status.OK,
        Status.WARN,
        Status.ERROR,
    ]
    assert [thresholds.level(Status.ERROR, r) for r in (0.59, 0.6, 0.1)] == [
        Status.WARN,
        Status.ERROR,
        Status.OK,
    ]
    assert thresholds.level(Status.STALE, 0.65) is Status.WARN
    latch = StatusLatch()
    assert (
        latch.run([-1], [0.9], [0.0], thresholds, 0.5).tolist() == [Status.ERROR]
        and latch.status is Status.ERROR
    )  # from STALE: at once
    assert (
        latch.run([-1], [0.0], [0.4], thresholds, 0.5).tolist() == [Status.ERROR]
        and latch.status is Status.ERROR
    )  # held
    assert (
        latch.run([-1], [0.0], [0.5], thresholds, 0.5).tolist() == [Status.OK]
        and latch.status is Status.OK
    )
    assert latch.run([Status.STALE], [math.nan], [0.6], thresholds, 0.5).tolist() == [Status.STALE]
    assert latch.status is Status.STALE and latch.since_s == 0.6


def _latch_one_by_one(imposed, risks, stamps, thresholds, hold_s):
    """The latch's rule written out assessment by assessment
    (the reference for StatusLatch.run)."""
    status, since, statuses = Status.STALE, -math.inf, []
    for forced, risk, now in zip(imposed, risks, stamps):
        if forced >= 0:
            if forced != status:
                status, since = Status(forced), now
        else:
            target = thresholds.level(status, risk)
            if target != status and (status is Status.STALE or now - since >= hold_s):
                status, since = target, now
        statuses.append(status)
    return statuses, status, since


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([-1, -1, -1, 0, 2, 3]),
            st.sampled_from([0.0, 0.1, 0.25, 0.3, 0.65, 0.7, 1.0]),
            st.floats(0.0, 0.3),
        ),
        max_size=400,
    ),
    st.sampled_from([0.0, 0.2, 1.0]),
    st.integers(1, 400),
)
def test_latch_run_equals_one_by_one(steps, hold_s, split):
    """Long sequences (the windowed search between changes),
    in one call, cut in two or step by step, as the rule one by one."""
    thresholds = Thresholds(warn_on=0.3, warn_off=0.2, error_on=0.7, error_off=0.6)
    imposed = [forced for forced, _, _ in steps]
    risks = [risk for _, risk, _ in steps]
    stamps = np.cumsum([0.0] + [step for _, _, step in steps])[1:]
    expected, status, since = _latch_one_by_one(imposed, risks, stamps, thresholds, hold_s)
    whole = StatusLatch()
    assert whole.run(imposed, risks, stamps, thresholds, hold_s).tolist() == expected
    assert (whole.status, whole.since_s) == (status, since)
    parts = StatusLatch()
    first = parts.run(imposed[:split], risks[:split], stamps[:split], thresholds, hold_s)
    second = parts.run(imposed[split:], risks[split:], stamps[split:], thresholds, hold_s)
    assert first.tolist() + second.tolist() == expected and (parts.status, parts.since_s) == (
        status,
        since,
    )
    steps_ = StatusLatch()  # one at a time, as the live path
    assert [
        steps_.step(forced, risk, now, thresholds, hold_s)
        for forced, risk, now in zip(imposed, risks, stamps.tolist())
    ] == expected
    assert (steps_.status, steps_.since_s) == (status, since)


def test_hysteresis_does_not_chatter_around_alpha_c(wheel):
    rng = np.random.default_rng(1)
    stamps = np.arange(0.0, 20.0, 0.01)
    alphas = 0.011 + 0.0015 * rng.standard_normal(stamps.size)  # risk jitters around 0.3-0.7

    def changes(values):
        monitor = Monitor({**FAST, **values}, wheel)
        feed(monitor, 0.0, speed=V, load=N)
        statuses = [
            (t, feed(monitor, t, alpha=a, speed=V, load=N).status) for t, a in zip(stamps, alphas)
        ]
        return [
            (t, s) for (t, s), (_, previous) in zip(statuses[1:], statuses) if s is not previous
        ]

    plain = changes({"status.min_hold_s": 0.0, "status.warn_off": 0.3, "status.error_off": 0.7})
    latched = changes({})
    assert len(plain) > 200 and len(latched) < len(plain) / 5
    assert np.all(np.diff([t for t, _ in latched]) >= 0.5 - 1e-9)


def test_rate_limit(wheel):
    monitor = Monitor({**FAST, "monitor.max_rate_hz": 10.0}, wheel)
    samples = [
        Sample(T0 + 1e-3 * k, name, value)
        for k in range(1000)
        for name, value in (("speed", V), ("load", N), ("alpha", 0.005 + 1e-5 * k))
    ]
    assessments = [a for a in map(monitor.update, samples) if a is not None]
    assert len(assessments) == 10
    gaps = np.diff([a.stamp_s for a in assessments])
    assert np.all((gaps >= 0.1 - 1e-12) & (gaps <= 0.1 + 1e-3 + 1e-12))
    last = assessments[-1]  # due on a speed sample: the alpha of the step before
    assert last.alpha_rad == pytest.approx(0.005 + 1e-5 * (round(1e3 * (last.stamp_s - T0)) - 1))


def test_current_reports_staleness_without_changing_the_state(wheel):
    monitor, twin = Monitor(FAST, wheel), Monitor(FAST, wheel)
    feed(twin, 0.0, speed=V, load=N, alpha=0.025)
    last = feed(monitor, 0.0, speed=V, load=N, alpha=0.025)
    assert monitor.current(T0 + 0.3) is last
    stale = monitor.current(T0 + 2.0)
    assert stale.status is Status.STALE and stale.risk is None and stale.stamp_s == T0 + 2.0
    assert feed(monitor, 0.4, alpha=0.005) == feed(twin, 0.4, alpha=0.005)


def test_optional_inputs_with_a_topic_are_required_and_replace_their_draws(wheel):
    values = {**FAST, "inputs.mu_s.topic": "mu", "risk.gamma_range_s_per_m": [-0.1, -0.1]}
    monitor = Monitor(values, wheel)
    assert monitor.inputs == ("alpha", "speed", "load", "mu_s")
    assert feed(monitor, 0.0, speed=V, load=N, alpha=0.0135).status is Status.STALE
    measured = feed(monitor, 0.0, mu_s=0.4)
    assert (
        measured.mu_s == 0.4 and measured.risk == 1.0 and measured.unstable
    )  # one value, no draws
    assert feed(monitor, 0.0, mu_s=0.5).risk == 0.0  # alpha_c grows with mu_s
    with pytest.raises(ValueError, match="not in use"):
        monitor.update(Sample(0.0, "gamma", -0.1))
    with pytest.raises(ValueError, match="not in use"):
        monitor.update(Sample(0.0, "speedd", 1.0))


def test_lateral_offset_parameter_and_range(wheel):
    monitor = Monitor(
        {**FAST, "operating.lateral_offset_m": 0.01, "inputs.lateral_offset.topic": "offset"},
        wheel,
    )
    assessment = feed(monitor, 0.0, speed=V, load=N, alpha=0.01, lateral_offset=0.06)
    assert assessment.rejected["lateral_offset"] == 1 and assessment.status is Status.STALE
    assert feed(monitor, 0.0, lateral_offset=-0.02).lateral_offset_m == -0.02


def test_reconfigure_is_all_or_nothing(wheel):
    monitor, twin = Monitor(FAST, wheel), Monitor(FAST, wheel)
    for m in (monitor, twin):
        feed(m, 0.0, speed=V, load=N, alpha=0.011)
    before = monitor.values
    for changes, reason in (
        ({"status.warn_off": 0.9}, "warn_off must not exceed"),
        ({"risk.mu_s_range": [0.5, 0.3]}, "low must not exceed high"),
        ({"friction.mu_s": 2.0}, "within"),
        ({"status.min_hold_s": 1.0, "monitor.max_rate_hz": -1.0}, "max_rate_hz"),
        ({"risk.samples": 8}, "read-only"),
        ({"nonsense": 1}, "unknown parameter"),
    ):
        with pytest.raises(ParameterError, match=reason):
            monitor.reconfigure(changes)
        assert monitor.values == before
    assert feed(monitor, 0.1, alpha=0.012) == feed(twin, 0.1, alpha=0.012)
    monitor.reconfigure({"risk.mu_s_range": [0.4, 0.4], "risk.gamma_range_s_per_m": [-0.1, -0.1]})
    assert monitor.values["risk.mu_s_range"] == [0.4, 0.4]
    assert (
        feed(monitor, 0.2, alpha=0.012).risk == 0.0 and feed(monitor, 0.3, alpha=0.014).risk == 1.0
    )


def test_invalid_construction(wheel):
    with pytest.raises(ParameterError, match="inputs.alpha.topic"):
        Monitor({"inputs.alpha.topic": ""}, wheel)
    with pytest.raises(ParameterError, match="status.error_on"):
        Monitor({"status.error_on": 1.5}, wheel)


def random_stream(count, seed):
    """Interleaved samples at ~1 kHz around alpha_c, with invalid and late ones."""
    rng = np.random.default_rng(seed)
    names = rng.choice(["alpha", "speed", "load"], count, p=[0.6, 0.2, 0.2])
    stamps = np.cumsum(rng.exponential(1e-3, count))
    stamps[rng.random(count) < 0.03] -= 0.05
    typical = {"alpha": (0.012, 0.004), "speed": (V, 2.0), "load": (N, 5e3)}
    values = np.array([rng.normal(*typical[name]) for name in names])
    values[rng.random(count) < 0.03] = np.nan
    values[np.flatnonzero(names == "speed")[::97]] = 0.1  # brief stops
    return [Sample(float(t), str(n), float(v)) for t, n, v in zip(stamps, names, values)]


@pytest.mark.parametrize(
    "values",
    [
        FAST,
        {"risk.samples": 256, "monitor.max_rate_hz": 200.0, "monitor.stale_timeout_s": 0.02},
        {"risk.samples": 0, "analysis.method": "approximate"},
        {"risk.samples": 4, "risk.method": "coupled"},
    ],
    ids=["default", "rate-limited", "nominal-only", "coupled-risk"],
)
def test_process_equals_updates_one_by_one(wheel, values):
    samples = random_stream(1500, seed=4)
    live = Monitor(values, wheel)
    one_by_one = [a for a in map(live.update, samples) if a is not None]
    offline = Monitor(values, wheel)
    batched = offline.process(samples[:700]) + offline.process(samples[700:])
    assert batched == one_by_one
    assert {a.status for a in batched} >= {Status.OK, Status.STALE}
    assert offline.current(samples[-1].stamp_s) == live.current(samples[-1].stamp_s)


def test_outputs_published_for_each_kind_of_assessment(wheel):
    monitor = Monitor(FAST, wheel)
    stale = feed(monitor, 0.0, alpha=0.025)
    assert outputs(stale) == []
    assert diagnostic_status(stale, "/m", "w")["message"].startswith(
        "STALE: stale: no valid speed sample"
    )
    stable = dict(outputs(feed(monitor, 0.0, speed=V, load=N, alpha=0.005)))
    assert (
        stable["squeal/risk"] == 0.0
        and stable["squeal/predicted_mode"] == ""
        and stable["squeal/predicted_frequency"] == 0.0
    )
    rates = stable["squeal/growth_rates"]
    assert len(rates["data"]) == 8 and rates["layout"]["dim"] == [
        {"label": ",".join(wheel.names), "size": 8, "stride": 8}
    ]
    assert stable["squeal/critical_angle"] == pytest.approx(0.0132, abs=1e-4)
    unstable = feed(monitor, 1.0, alpha=0.025, speed=V, load=N)
    published = dict(outputs(unstable))
    assert published["squeal/predicted_mode"] == unstable.predicted_mode
    assert published["squeal/predicted_frequency"] == unstable.predicted_frequency_hz
    assert published["squeal/max_growth_rate"] == max(published["squeal/growth_rates"]["data"])
    assert [topic for topic, _ in outputs(feed(monitor, 1.1, speed=0.1))] == [
        "squeal/risk",
        "squeal/predicted_mode",
    ]
    assert outputs(feed(monitor, 1.2, speed=50.0, alpha=0.15)) == []  # outside the model
    status = diagnostic_status(unstable, "/ns/squeal_monitor", "axle1_left")
    assert (
        status["level"] == 2
        and status["hardware_id"] == "axle1_left"
        and status["name"] == "/ns/squeal_monitor: squeal"
    )
    keys = {pair["key"]: pair["value"] for pair in status["values"]}
    assert (
        keys["unstable"] == "true"
        and keys["status"] == "ERROR"
        and keys["growth_rate_db_s.0L3"] != ""
    )
    assert keys["rejected.alpha"] == "0" and float(keys["risk"]) == 1.0
    stale_keys = {
        pair["key"]: pair["value"] for pair in diagnostic_status(stale, "/m", "w")["values"]
    }
    assert stale_keys["risk"] == "" and len(stale_keys) == len(keys)


def as_arrays(monitor, samples):
    """Samples as the arrays of Monitor.process_arrays."""
    index = [monitor.inputs.index(sample.name) for sample in samples]
    return [sample.stamp_s for sample in samples], index, [sample.value for sample in samples]


def test_process_arrays_gives_the_assessments_of_process_as_columns(wheel):
    samples = random_stream(900, seed=6)
    columns, _ = Monitor(FAST, wheel).process_arrays(*as_arrays(Monitor(FAST, wheel), samples))
    assessments = Monitor(FAST, wheel).process(samples)
    assert [columns.row(k) for k in range(len(columns))] == assessments
    assert np.all(np.diff(columns.trigger) > 0)
    assert [a.stamp_s for a in assessments] == [
        max(s.stamp_s for s in samples[: k + 1] if math.isfinite(s.stamp_s))
        for k in columns.trigger
    ]


def test_output_columns_apply_the_rules_of_outputs(wheel):
    monitor = Monitor(FAST, wheel)
    samples = random_stream(900, seed=7)
    columns, _ = monitor.process_arrays(*as_arrays(monitor, samples))
    expected = {}
    for k in range(len(columns)):
        for topic, content in outputs(columns.row(k)):
            expected.setdefault(topic, []).append((k, content))
    got = output_columns(columns)
    assert set(expected) == set(got)
    for topic, (published, values) in got.items():
        rows, values = np.flatnonzero(published), values[published]
        assert rows.tolist() == [k for k, _ in expected[topic]], topic
        if topic == "squeal/predicted_mode":
            values = [wheel.names[i] if i >= 0 else "" for i in values.tolist()]
        elif topic == "squeal/growth_rates":
            assert all(
                content["layout"]["dim"][0]["label"] == ",".join(wheel.names)
                for _, content in expected[topic]
            )
            expected[topic] = [(k, content["data"]) for k, content in expected[topic]]
        assert [v for _, v in expected[topic]] == (
            values.tolist() if hasattr(values, "tolist") else values
        ), topic
    assert (
        0 < got["squeal/growth_rates"][0].sum() < got["squeal/risk"][0].sum() < len(columns)
    )  # stationary and stale rows
    assert list(got) == list(OUTPUT_TYPES)  # publishing order


def test_probes_are_what_current_gives_after_the_first_k_samples(wheel):
    samples = random_stream(900, seed=8)
    probes = [
        (0, -1.0),
        (1, samples[0].stamp_s),
        (250, 0.3),
        (250, 5.0),
        (600, samples[599].stamp_s + 0.01),
        (900, 100.0),
    ]
    monitor = Monitor(FAST, wheel)
    columns, probed = monitor.process_arrays(*as_arrays(monitor, samples), probes=probes)
    for (k, now_s), got in zip(probes, probed):
        live = Monitor(FAST, wheel)
        for sample in samples[:k]:
            live.update(sample)
        assert got == live.current(now_s), (k, now_s)
    assert {a.status for a in probed} >= {Status.STALE} and len({a.status for a in probed}) > 1
    assert probed[0].status is Status.STALE and monitor.current(100.0) == probed[-1]
