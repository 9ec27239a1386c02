"""Replay with bad stamps and gaps in log time: the monitor's clock rules on the replay path."""

import json

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from test_replay import DEFAULT_TOPICS, FAST, STEP, T0, N, V, alpha_at, params_file, run, write_bag

GAP_NS = 10**6 * 10**9  # 11.6 days of log time


def bag_with(path, gap_after=None, future_at=None, unset_at=None, ticks=200):
    """The inputs at 10 Hz (alpha above alpha_c on ticks [60, 120) and [150, 160), observed
    squeal on [65, 125)), with a gap of GAP_NS in log time after tick ``gap_after`` and an
    Odometry stamped 10^6 s ahead (or unset) at a tick."""
    messages = []
    for k in range(ticks):
        t = T0 + k * STEP + (GAP_NS if gap_after is not None and k > gap_after else 0)
        stamp = t - 2_000_000 + (GAP_NS if k == future_at else 0)
        messages += [
            ("/angle_of_attack", t, 1e3 * alpha_at(k)),
            (
                "/odom",
                t + 1,
                {
                    "header": {"stamp": 0 if k == unset_at else stamp},
                    "twist": {"twist": {"linear": {"x": V}}},
                },
            ),
            (
                "/wheel_load",
                t + 2,
                {"header": {"stamp": t - 1_000_000}, "wrench": {"force": {"z": N}}},
            ),
            ("/observed_squeal", t + 3, 65 <= k < 125),
        ]
    return write_bag(path, DEFAULT_TOPICS, messages)


def replay(tmp_path, name, **bag_options):
    bag = bag_with(tmp_path / name, **bag_options)
    config = params_file(tmp_path / "params.yaml", inputs__alpha__scale=1e-3, **FAST)
    out = tmp_path / f"out_{name}"
    assert run([bag, "--params-file", config, "--output-dir", out, "--quiet"]) == 0
    with open(out / f"{name}.results.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        diagnostics = [
            (m.log_time, d.status[0])
            for _s, _c, m, d in reader.iter_decoded_messages(topics=["/diagnostics"])
        ]
    return json.loads((out / f"{name}.summary.json").read_text()), diagnostics


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    return replay(tmp_path_factory.mktemp("plain"), "plain")


def spans(summary):
    return [
        (round(e["start_s"] - 1e-9 * T0, 2), round(e["end_s"] - 1e-9 * T0, 2))
        for e in summary["episodes"]
    ]


def test_one_stamp_far_ahead_drops_nothing_else(tmp_path, plain):
    summary, _ = replay(tmp_path, "future", future_at=50)
    assert summary["complete"] is True and summary["error"] is None
    assert (
        summary["future"] == {"alpha": 0, "speed": 1, "load": 0}
        and summary["rejected"]["speed"] == 1
    )
    assert summary["unset"] == {"alpha": 0, "speed": 0, "load": 0} and summary["resets"] == 0
    assert (
        summary["assessments"] == plain[0]["assessments"] - 1
    )  # the rejected sample alone brings none
    assert spans(summary) == spans(plain[0]) == [(6.0, 12.0), (15.0, 16.0)]
    assert (
        summary["validation"]["hits"] == 1
        and summary["validation"]["f1"] == plain[0]["validation"]["f1"]
    )


def test_unset_stamp_is_counted(tmp_path, plain):
    summary, _ = replay(tmp_path, "unset", unset_at=50)
    assert (
        summary["unset"]["speed"] == 1
        and summary["future"]["speed"] == 0
        and spans(summary) == spans(plain[0])
    )


def test_a_gap_inside_a_squeal_ends_the_episode_where_the_inputs_went_stale(tmp_path, plain):
    summary, diagnostics = replay(tmp_path, "gap", gap_after=99)
    gap_s = 1e-9 * GAP_NS
    assert summary["complete"] is True and summary["resets"] == 0
    assert spans(summary) == [
        (6.0, pytest.approx(9.9 + 0.5, abs=0.01)),
        (pytest.approx(gap_s + 10.0), pytest.approx(gap_s + 12.0)),
        (pytest.approx(gap_s + 15.0), pytest.approx(gap_s + 16.0)),
    ]
    assert summary["time_at_risk_fraction"] == pytest.approx(
        plain[0]["time_at_risk_fraction"], abs=0.05
    )
    validation = summary["validation"]
    assert (validation["observed_episodes"], validation["hits"], validation["misses"]) == (2, 2, 0)
    # diagnostics: about as many as without the gap, STALE once the inputs went stale, then the
    # tick before the next message
    assert len(diagnostics) <= len(plain[1]) + 2
    after_s = 10**9 * 10  # the first message after the gap, ns after T0 + GAP_NS
    in_gap = [
        (t, status) for t, status in diagnostics if T0 + after_s < t <= T0 + GAP_NS + after_s
    ]
    assert 1 <= len(in_gap) <= 3 and {status.level for _t, status in in_gap} == {3}  # STALE
    assert in_gap[-1][0] > T0 + GAP_NS + after_s - 10**9  # the tick just before the next message
