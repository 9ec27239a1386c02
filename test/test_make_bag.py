"""Synthetic curve runs and the sample-bag generator."""

import json

import numpy as np
import pytest

from squeal_ros import parameters as params
from squeal_ros.bag import iter_samples, open_bag
from squeal_ros.cli import main
from squeal_ros.model.reference import REFERENCE
from squeal_ros.offline.curve_run import CurveRun, RunProfile
from squeal_ros.offline.make_bag import observed_squeal, write_run_bag

SHORT = dict(curve_length_m=25.0, transition_length_m=8.0, straight_length_m=8.0)


def test_curve_kinematics():
    run = CurveRun(radius_m=40.0, **SHORT)
    profile = run.profile(100.0)
    in_curve = run.curvature_fraction(profile.position_m) == 1.0
    assert profile.alpha_rad[in_curve] == pytest.approx(
        1.0 / 40.0 + 0.005 / 2.0
    )  # b/R + sigma/(2b)
    on_straight = run.curvature_fraction(profile.position_m) == 0.0
    assert np.all(profile.alpha_rad[on_straight] == 0) and np.all(
        profile.load_n[on_straight] == 45e3
    )
    assert np.all(profile.load_n[in_curve] > 45e3)  # cant deficiency loads the outer wheel
    assert profile.speed_m_s[in_curve] == pytest.approx(run.curve_speed_m_s)
    assert profile.position_m[-1] >= run.length_m
    np.testing.assert_allclose(np.diff(profile.position_m), profile.speed_m_s[:-1] / 100.0)


def test_invalid_run_is_an_error():
    with pytest.raises(ValueError, match="radius_m"):
        CurveRun(radius_m=-5.0)


def constant_profile(alpha, duration):
    t = np.arange(0.0, duration, 0.01)
    return RunProfile(
        t,
        t * REFERENCE.speed_m_s,
        np.full_like(t, REFERENCE.speed_m_s),
        np.full_like(t, alpha),
        np.full_like(t, 45e3),
    )


def test_observed_squeal_needs_time_to_grow(wheel, contact):
    short = observed_squeal(
        constant_profile(0.02, 0.25),
        wheel,
        contact,
        REFERENCE,
        check_period_s=0.05,
        max_growth_s=0.3,
    )
    assert not short.observed[0]  # linearly unstable, but the vibration has not grown yet
    assert short.observed[-1] and np.all(
        np.diff(short.level_db) > 0
    )  # it grows while the wheel stays unstable
    stable = observed_squeal(
        constant_profile(0.010, 1.0), wheel, contact, REFERENCE, check_period_s=0.25
    )
    assert not stable.observed.any()


@pytest.fixture(scope="module")
def tight_bag(tmp_path_factory, wheel, contact):
    path = tmp_path_factory.mktemp("bags") / "r40"
    description = write_run_bag(
        path,
        CurveRun(radius_m=40.0, **SHORT),
        params.defaults(),
        wheel,
        contact,
        seed=3,
        check_period_s=0.25,
        max_growth_s=0.5,
    )
    return path, description


def test_bag_has_the_configured_topics(tight_bag):
    path, description = tight_bag
    info = open_bag(path)
    values = params.defaults()
    expected = {
        "/" + values[f"inputs.{n}.topic"]: values[f"inputs.{n}.type"]
        for n in ("alpha", "speed", "load")
    }
    expected["/observed_squeal"] = "std_msgs/msg/Bool"
    expected["/gps"] = "sensor_msgs/msg/NavSatFix"
    assert {t: i.type for t, i in info.topics.items()} == expected
    assert (path / "metadata.yaml").is_file() and sum(
        f.stat().st_size for f in path.iterdir()
    ) < 2e6
    assert description["observed_squeal_s"] > 0


def test_bag_samples_have_rates_noise_and_one_dropout(tight_bag):
    path, description = tight_bag
    samples = list(
        iter_samples(
            path,
            {
                "alpha": ("/angle_of_attack", None, "data"),
                "load": ("/wheel_load", None, "wrench.force.z"),
            },
        )
    )
    alpha_t = np.array([s.log_time_ns for s in samples if s.input_name == "alpha"]) * 1e-9
    gaps = np.diff(alpha_t)
    assert np.median(gaps) == pytest.approx(0.01, rel=1e-3)
    assert np.sum(gaps > 0.5) == 1 and gaps.max() == pytest.approx(1.0, abs=0.02)  # the dropout
    loads = np.array([s.value for s in samples if s.input_name == "load"])
    assert loads.std() > 100.0  # noise is there
    stamps = [s for s in samples if s.input_name == "load"]
    assert all(s.log_time_ns - s.stamp_ns == 2_000_000 for s in stamps)  # 2 ms latency


def test_observed_squeal_only_in_the_curve(tight_bag):
    path, description = tight_bag
    heard = [
        (s.log_time_ns * 1e-9, s.value)
        for s in iter_samples(path, {"heard": ("/observed_squeal", None, "data")})
    ]
    start = heard[0][0]
    curve_start, curve_end = description["curve_s"]
    assert not heard[0][1] and not heard[-1][1] and any(value for _t, value in heard)
    for t, value in heard:
        if value:
            assert curve_start - 1.5 < t - start < curve_end + 1.5  # transitions included


def test_make_bag_command(tmp_path, capsys):
    out = tmp_path / "run"
    argv = [
        "make-bag",
        str(out),
        "--radius",
        "300",
        "--curve-length",
        "10",
        "--transition-length",
        "5",
        "--straight-length",
        "5",
        "--json",
    ]
    assert main(argv) == 0
    description = json.loads(capsys.readouterr().out)
    assert description["observed_squeal_s"] == 0  # a wide curve does not squeal
    assert main(argv) == 2 and "already exists" in capsys.readouterr().err
    assert main(["make-bag", str(tmp_path / "x"), "--radius", "-1"]) == 2


@pytest.mark.parametrize(
    "extra,fragment",
    [
        (["--check-period", "0"], "--check-period = 0 must be within"),
        (["--max-growth", "-1"], "--max-growth = -1 must be within"),
        (["--seed", "-1"], "--seed = -1 must be within"),
        (["--curve-speed", "1e9"], "--curve-speed = 1e+09 must be within [0.1, 60] m/s"),
    ],
)
def test_make_bag_bad_options(tmp_path, capsys, extra, fragment):
    assert main(["make-bag", str(tmp_path / "bag")] + extra) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and not (tmp_path / "bag").exists()


def test_make_bag_needs_an_existing_folder(tmp_path, capsys):
    assert main(["make-bag", str(tmp_path / "missing" / "bag")]) == 2
    assert "does not exist" in capsys.readouterr().err
