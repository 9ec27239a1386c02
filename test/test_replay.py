"""squeal-ros replay: round trip through an independent MCAP reader, determinism, agreement with
the live path, validation against a known answer, several bags and the topic matching rule."""

import csv
import functools
import gc
import json
import math
import sys
import tracemalloc

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from squeal_ros import cli
from squeal_ros.bag import ResultsWriter, Rosbag2Writer
from squeal_ros.model.reference import REFERENCE
from squeal_ros.model.stability import tabulate
from squeal_ros.monitor import Monitor, Sample, Status
from squeal_ros.monitor.outputs import OUTPUT_TYPES as OUTPUT_TOPICS
from squeal_ros.offline import replay
from squeal_ros.offline.replay import add_replay_command, match_topic
from squeal_ros.offline.table_format import cell_text
from squeal_ros.parameters import load_params_file
from squeal_ros.usage import EXIT_USAGE, UsageError

T0 = 1_700_000_000_000_000_000  # ns
STEP = 100_000_000  # ns: 10 Hz
V, N = REFERENCE.speed_m_s, REFERENCE.load_n  # alpha_c = 13.2 mrad
FAST = {"risk.samples": 16}
FLOAT_INPUTS = {
    f"inputs.{name}.{key}": value
    for name in ("speed", "load")
    for key, value in (("topic", name), ("type", "std_msgs/msg/Float64"), ("field", "data"))
}
F64, BOOL = "std_msgs/msg/Float64", "std_msgs/msg/Bool"


def run(argv):
    """``squeal-ros replay ...`` as cli.main runs a command: (exit code);
    usage errors print one line."""
    parser = cli._Parser(prog="squeal-ros")
    add_replay_command(
        parser.add_subparsers(dest="command", required=True, parser_class=cli._Parser)
    )
    try:
        args = parser.parse_args(["replay", *map(str, argv)])
        return args.handler(args)
    except UsageError as error:
        print(f"squeal-ros: error: {error}", file=sys.stderr)
        return EXIT_USAGE


def params_file(path, **values):
    """A ROS parameter file setting dotted ``values`` (names with '__' for '.')."""
    tree = {}
    for name, value in values.items():
        *parents, leaf = name.replace("__", ".").split(".")
        node = tree
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": tree}}))
    return path


def write_bag(path, topics, messages):
    """A rosbag2 directory (or bare .mcap when ``path`` ends in .mcap)
    of ``[(topic, log_time_ns, content)]``."""
    writer = (
        ResultsWriter(path, chunk_size=4096)
        if str(path).endswith(".mcap")
        else Rosbag2Writer(path, chunk_size=4096)
    )
    with writer:
        for topic, type_name in topics.items():
            writer.add_topic(topic, type_name)
        for topic, log_time_ns, content in messages:
            writer.write(topic, log_time_ns, content)
    return path


def alpha_at(k):
    """Angle of attack (rad) at tick k: above alpha_c on ticks [60, 120) and [150, 160)."""
    return 0.025 if 60 <= k < 120 or 150 <= k < 160 else 0.005


DEFAULT_TOPICS = {
    "/angle_of_attack": F64,
    "/odom": "nav_msgs/msg/Odometry",
    "/wheel_load": "geometry_msgs/msg/WrenchStamped",
    "/observed_squeal": BOOL,
}


def curve_bag(path, ticks=200, namespace=""):
    """The node's default inputs at 10 Hz: alpha in mrad (Float64), speed (Odometry, stamp 2 ms
    before its log time), load (WrenchStamped, stamp 1 ms before); an out-of-order load,
    a rejected alpha; observed squeal (Bool) on [65, 125)."""
    messages = []
    for k in range(ticks):
        t = T0 + k * STEP
        messages += [
            ("/angle_of_attack", t, 1e3 * alpha_at(k) if k != 30 else math.nan),
            (
                "/odom",
                t + 1,
                {"header": {"stamp": t - 2_000_000}, "twist": {"twist": {"linear": {"x": V}}}},
            ),
            (
                "/wheel_load",
                t + 2,
                {
                    "header": {"stamp": t - (1_000_000 if k != 40 else 300_000_000)},
                    "wrench": {"force": {"z": N}},
                },
            ),
            ("/observed_squeal", t + 3, 65 <= k < 125),
        ]
    topics = {namespace + topic: kind for topic, kind in DEFAULT_TOPICS.items()}
    return write_bag(path, topics, [(namespace + topic, t, m) for topic, t, m in messages])


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("replay")


@pytest.fixture(scope="module")
def curve(folder):
    """The curve bag, its parameter file, and one replay of it (CSV rows, summary)."""
    bag = curve_bag(folder / "curve")
    config = params_file(folder / "curve.yaml", inputs__alpha__scale=1e-3, **FAST)
    out = folder / "out"
    assert run([bag, "--params-file", config, "--output-dir", out, "--quiet"]) == 0
    return bag, config, out


def csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def summary_of(path):
    return json.loads(path.read_text())


def test_round_trip_through_the_official_mcap_reader(curve, capsys):
    _bag, _config, out = curve
    header, *rows = csv_rows(out / "curve.assessments.csv")
    column = {name: i for i, name in enumerate(header)}
    with open(out / "curve.results.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        decoded = [
            (c.topic, m.log_time, d)
            for _s, c, m, d in reader.iter_decoded_messages(log_time_order=True)
        ]
    assert types == {
        **{"/" + t: kind for t, kind in OUTPUT_TOPICS.items()},
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    by_topic = {}
    for topic, log_time, message in decoded:
        by_topic.setdefault(topic, []).append((log_time, message))
    with_risk = [r for r in rows if r[column["risk"]]]
    assert len(with_risk) < len(rows)  # STALE at the start: no risk message then
    assert [(t, m.data) for t, m in by_topic["/squeal/risk"]] == [
        (int(r[0]), float(r[column["risk"]])) for r in with_risk
    ]
    assert all(math.isfinite(m.data) for _t, m in by_topic["/squeal/risk"])
    assert [m.data for _t, m in by_topic["/squeal/predicted_mode"]] == [
        r[column["predicted_mode"]] for r in with_risk
    ]
    assert {m.data for _t, m in by_topic["/squeal/predicted_mode"]} == {"", "0L3"}
    modes = [name.split(".", 1)[1] for name in header if name.startswith("growth_rate_db_s.")]
    rates = by_topic["/squeal/growth_rates"]
    assert rates[0][1].layout.dim[0].label == ",".join(modes) and rates[0][1].layout.dim[
        0
    ].size == len(modes)
    assert [[cell_text("real", x) for x in m.data] for _t, m in rates] == [
        [r[column[f"growth_rate_db_s.{mode}"]] for mode in modes]
        for r in rows
        if r[column["growth_rate_db_s.0L0"]]
    ]
    unstable = [m.data for _t, m in by_topic["/squeal/predicted_frequency"] if m.data]
    assert unstable and all(abs(f - 1154) < 5 for f in unstable)
    diagnostics = by_topic["/diagnostics"]
    assert [t for t, _m in diagnostics] == [
        T0 + k * 1_000_000_000 for k in range(1, 20)
    ]  # every second of log time
    status = diagnostics[-1][1].status[0]
    assert (
        status.hardware_id == "wheel"
        and status.name == "/squeal_monitor: squeal"
        and status.message.startswith("OK: risk 0.00")
    )
    assert {kv.key: kv.value for kv in status.values}["risk_samples"] == "16"
    assert diagnostics[7][1].status[0].message.startswith("ERROR: risk 1.00")
    assert diagnostics[7][1].header.stamp.sec == T0 // 10**9 + 8
    assert capsys.readouterr().out == ""  # --quiet


def test_summary_contents(curve):
    bag, _config, out = curve
    summary = summary_of(out / "curve.summary.json")
    rows = csv_rows(out / "curve.assessments.csv")[1:]
    assert summary["bag"] == str(bag) and summary["complete"] is True and summary["error"] is None
    assert summary["samples"] == {"alpha": 200, "speed": 200, "load": 200}
    assert summary["rejected"] == {"alpha": 1, "speed": 0, "load": 0}  # NaN alpha
    assert summary["out_of_order"] == {"alpha": 0, "speed": 0, "load": 1}
    assert (
        summary["assessments"] == len(rows) == 599
    )  # one per sample in order (no rate limit), STALE ones included
    assert summary["duration_s"] == pytest.approx(19.9, abs=1e-8)
    assert (
        len(repr(summary["duration_s"]).split(".")[1]) <= 9
    )  # from the integer ns: no float-seconds tail
    starts = [round(e["start_s"] - T0 * 1e-9, 2) for e in summary["episodes"]]
    ends = [round(e["end_s"] - T0 * 1e-9, 2) for e in summary["episodes"]]
    assert (starts, ends) == ([6.0, 15.0], [12.0, 16.0])
    for episode in summary["episodes"]:
        assert episode["peak_risk"] == 1.0 and episode["predicted_mode"] == "0L3"
        assert (
            abs(episode["predicted_frequency_hz"] - 1154) < 5
            and episode["max_growth_rate_db_s"] > 0
        )
    assert summary["time_at_risk_fraction"] == pytest.approx(7.0 / 19.9, abs=1e-3)
    validation = summary["validation"]
    assert validation["topic"] == "/observed_squeal" and validation["observed_episodes"] == 1
    assert (validation["hits"], validation["misses"], validation["false_alarms"]) == (1, 0, 1)
    assert validation["median_onset_lead_s"] == pytest.approx(0.5, abs=1e-3)


def test_two_replays_write_identical_summaries_and_tables(curve, folder):
    bag, config, out = curve
    again = folder / "again"
    assert run([bag, "--params-file", config, "--output-dir", again, "--quiet"]) == 0
    for suffix in (".summary.json", ".assessments.csv"):
        assert (again / f"curve{suffix}").read_bytes() == (out / f"curve{suffix}").read_bytes()
    assert sorted(p.name for p in again.iterdir()) == [
        "curve.assessments.csv",
        "curve.results.mcap",
        "curve.summary.json",
    ]
    assert oct((again / "curve.summary.json").stat().st_mode & 0o777) != oct(
        0o600
    )  # not mkstemp's private mode


def csv_text(name, value):
    """A field of an assessment as the replay's CSV writes it (README: replay outputs)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Status):
        return value.name
    if isinstance(value, (int, str)):
        return str(value)
    return "%.9f" % value if name == "stamp_s" else cell_text("real", value)


def live_rows(mcap_path, values, wheel):
    """The assessment rows of Monitor.update fed message by message, read with mcap_ros2
    (independent of the replay)."""
    monitor = Monitor(values, wheel)
    inputs = {"/" + values[f"inputs.{name}.topic"]: name for name in monitor.inputs}
    fields = {name: values[f"inputs.{name}.field"].split(".") for name in monitor.inputs}
    rows, stamps_ns = [], {}  # stamp in s of each sample so far → its ns
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, ros_msg in reader.iter_decoded_messages(
            topics=list(inputs), log_time_order=True
        ):
            name = inputs[channel.topic]
            value = ros_msg
            for part in fields[name]:
                value = getattr(value, part)
            header = getattr(ros_msg, "header", None)
            stamp = (
                header.stamp.sec + 1e-9 * header.stamp.nanosec
                if header
                else 1e-9 * message.log_time
            )
            ns = header.stamp.sec * 10**9 + header.stamp.nanosec if header else message.log_time
            stamps_ns[stamp] = max(
                ns, stamps_ns.get(stamp, ns)
            )  # stamps a float cannot tell apart: the latest
            assessment = monitor.update(
                Sample(stamp, name, values[f"inputs.{name}.scale"] * value),
                1e-9 * message.log_time,
            )
            if assessment is not None:
                texts = {key: csv_text(key, field) for key, field in assessment.flat().items()}
                stamp_ns = stamps_ns[
                    assessment.stamp_s
                ]  # the monitor's clock is a sample's stamp: written from its ns
                texts["stamp_s"] = f"{stamp_ns // 10**9}.{stamp_ns % 10**9:09d}"
                rows.append([str(message.log_time), *texts.values()])
    return rows


@pytest.mark.parametrize("rate_hz", [0.0, 7.0])
def test_replay_and_the_live_path_agree_sample_for_sample(curve, folder, wheel, rate_hz):
    bag, _config, _out = curve
    config = params_file(
        folder / f"rate{rate_hz}.yaml",
        inputs__alpha__scale=1e-3,
        monitor__max_rate_hz=rate_hz,
        **FAST,
    )
    out = folder / f"rate{rate_hz}"
    assert run([bag, "--params-file", config, "--output-dir", out, "--quiet"]) == 0
    expected = live_rows(bag / "curve_0.mcap", load_params_file(config), wheel)
    rows = csv_rows(out / "curve.assessments.csv")[1:]
    assert len(rows) == len(expected) > 0
    assert rows == expected


def test_every_input_type_of_the_node(tmp_path, wheel):
    kinds = {
        "alpha": ("std_msgs/msg/Float32", "data"),
        "speed": ("geometry_msgs/msg/TwistStamped", "twist.linear.x"),
        "load": ("geometry_msgs/msg/Vector3Stamped", "vector.z"),
    }
    values = {
        f"inputs.{name}.{key}": value
        for name, (kind, field) in kinds.items()
        for key, value in (("topic", name), ("type", kind), ("field", field))
    }
    messages = []
    for k in range(40):
        t = T0 + k * STEP
        messages += [
            ("/alpha", t, 0.025 if k >= 20 else 0.005),
            (
                "/speed",
                t + 1,
                {"header": {"stamp": t - 5_000_000}, "twist": {"linear": {"x": 3.6 * V}}},
            ),
            ("/load", t + 2, {"header": {"stamp": t - 1}, "vector": {"z": N}}),
        ]
    bag = write_bag(
        tmp_path / "kinds", {f"/{name}": kind for name, (kind, _field) in kinds.items()}, messages
    )
    config = params_file(tmp_path / "p.yaml", inputs__speed__scale=1 / 3.6, **values, **FAST)
    assert run([bag, "--params-file", config, "--output-dir", tmp_path, "--quiet"]) == 0
    rows = csv_rows(tmp_path / "kinds.assessments.csv")[1:]
    assert rows == live_rows(bag / "kinds_0.mcap", load_params_file(config), wheel)
    assert {row[2] for row in rows} == {"STALE", "OK", "ERROR"}


def known_answer_bag(path, level):
    """600 ticks of 0.1 s, three Float64 inputs per tick; alarm on ticks [100, 200) and [300, 320);
    observed squeal on [105, 210) and [400, 420) (Bool, or a Float64 level 0.8 against 0.1)."""
    topics = {
        "/angle_of_attack": F64,
        "/speed": F64,
        "/load": F64,
        "/observed": F64 if level else BOOL,
    }
    messages = []
    for k in range(600):
        t = T0 + k * STEP
        heard = 105 <= k < 210 or 400 <= k < 420
        alpha = 0.025 if 100 <= k < 200 or 300 <= k < 320 else 0.005
        messages += [
            ("/angle_of_attack", t, alpha),
            ("/speed", t, V),
            ("/load", t, N),
            ("/observed", t, (0.8 if heard else 0.1) if level else heard),
        ]
    return write_bag(path, topics, messages)


@pytest.mark.parametrize("level", [False, True])
def test_validation_against_a_known_answer(tmp_path, level):
    bag = known_answer_bag(tmp_path / "known", level)
    config = params_file(
        tmp_path / "p.yaml",
        validation__topic="observed",
        validation__type=F64 if level else BOOL,
        **FLOAT_INPUTS,
        **FAST,
    )
    assert run([bag, "--params-file", config, "--output-dir", tmp_path, "--quiet"]) == 0
    summary = summary_of(tmp_path / "known.summary.json")
    per_tick = {"tp": 95, "fp": 5 + 20, "fn": 10 + 20}
    per_tick["tn"] = 600 - sum(per_tick.values())
    validation = summary["validation"]
    assert {key: validation[key] for key in per_tick} == {
        key: 3 * count for key, count in per_tick.items()
    }
    assert validation["precision"] == pytest.approx(95 / 120) and validation[
        "recall"
    ] == pytest.approx(95 / 125)
    assert validation["f1"] == pytest.approx(2 * 95 / (120 + 125))
    assert (
        validation["observed_episodes"],
        validation["hits"],
        validation["misses"],
        validation["false_alarms"],
    ) == (2, 1, 1, 1)
    assert validation["median_onset_lead_s"] == pytest.approx(0.5, abs=1e-6)
    assert [
        (round(e["start_s"] - 1e-9 * T0, 6), round(e["end_s"] - 1e-9 * T0, 6))
        for e in summary["episodes"]
    ] == [(10.0, 20.0), (30.0, 32.0)]
    assert summary["time_at_risk_fraction"] == pytest.approx(12.0 / 59.9)


def test_several_bags_in_one_call_print_json_lines(curve, tmp_path, capsys):
    bag, config, _out = curve
    other = curve_bag(
        tmp_path / "train2.mcap", ticks=40, namespace="/train2"
    )  # bare .mcap, namespaced topics
    assert (
        run([bag, other, "--params-file", config, "--output-dir", tmp_path / "both", "--json"])
        == 0
    )
    lines = capsys.readouterr().out.splitlines()
    assert [json.loads(line)["bag"] for line in lines] == [str(bag), str(other)]
    assert json.loads(lines[1]) == summary_of(tmp_path / "both" / "train2.summary.json")
    assert json.loads(lines[1])["validation"]["topic"] == "/train2/observed_squeal"


def test_without_the_validation_topic_there_is_no_validation(tmp_path):
    bag = known_answer_bag(tmp_path / "plain", level=False)
    config = params_file(tmp_path / "p.yaml", **FLOAT_INPUTS, **FAST)
    assert (
        run([bag, "--params-file", config, "--output-dir", tmp_path, "--quiet"]) == 0
    )  # default topic observed_squeal: absent
    assert summary_of(tmp_path / "plain.summary.json")["validation"] is None


def test_memory_does_not_grow_with_bag_length(tmp_path, monkeypatch):
    """Peak Python memory of a replay of 1500 vs 6000 samples, with 64 KiB result chunks and CSV
    rows formatted 512 at a time (both bags span many)."""
    monkeypatch.setattr(
        replay, "ResultsWriter", functools.partial(replay.ResultsWriter, chunk_size=1 << 16)
    )
    monkeypatch.setattr(replay, "_ROWS_PER_FORMAT", 512)
    config = replay.load_config(
        str(params_file(tmp_path / "p.yaml", **FLOAT_INPUTS, risk__samples=0))
    )
    tabulate(
        config.wheel
    )  # the model's tables, built once whatever the bag, are not the bag's memory

    def peak(ticks):
        messages = []
        for k in range(
            ticks
        ):  # moving (the model runs) one tick in ten, alpha across alpha_c every 250 ticks
            t = T0 + k * STEP
            messages += [
                ("/angle_of_attack", t, 0.025 if k // 250 % 2 else 0.005),
                ("/speed", t + 1, V if k % 10 == 0 else 0.1),
                ("/load", t + 2, N),
            ]
        bag = write_bag(
            tmp_path / f"b{ticks}.mcap",
            {"/angle_of_attack": F64, "/speed": F64, "/load": F64},
            messages,
        )
        folder, (plan,) = replay.plan_bags([str(bag)], config, tmp_path)
        gc.collect()  # garbage of earlier tests is not this replay's
        tracemalloc.start()
        summary = replay.replay_bag(plan, config, folder)
        used = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert summary["assessments"] == 3 * ticks
        return used

    short, long = peak(500), peak(2000)
    assert long < 1.2 * short + 100_000, (short, long)


def test_topic_matching_rule():
    topics = [
        "/odom",
        "/a/wheel_load",
        "/b/wheel_load",
        "/train/angle_of_attack",
        "/angle_of_attack_raw",
    ]
    assert match_topic("odom", topics) == "/odom" and match_topic("/odom", topics) == "/odom"
    assert match_topic("angle_of_attack", topics) == "/train/angle_of_attack"
    assert match_topic("train/angle_of_attack", topics) == "/train/angle_of_attack"
    assert match_topic("/angle_of_attack", topics) is None and match_topic("speed", topics) is None
    with pytest.raises(LookupError, match="/a/wheel_load, /b/wheel_load"):
        match_topic("wheel_load", topics)
    assert (
        match_topic("wheel_load", topics + ["/wheel_load"]) == "/wheel_load"
    )  # the exact name wins


def test_the_cli_runs_replay_once_hooked_in(curve, tmp_path):
    if "replay" not in cli._build_parser().format_help():
        pytest.skip("squeal_ros.cli does not register replay yet")
    bag, config, out = curve
    assert (
        cli.main(
            [
                "replay",
                str(bag),
                "--params-file",
                str(config),
                "--output-dir",
                str(tmp_path),
                "--quiet",
            ]
        )
        == 0
    )
    assert (tmp_path / "curve.summary.json").read_bytes() == (
        out / "curve.summary.json"
    ).read_bytes()
