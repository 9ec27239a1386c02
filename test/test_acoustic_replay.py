"""Audio in the replay: bag topics and WAV files through the detector, bad audio,
validation.acoustic, the plot."""

import json
import math
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from squeal_ros import parameters as params
from squeal_ros.bag import Rosbag2Writer, open_bag
from squeal_ros.bag.audio import audio_samples, decode_cdr, iter_audio_frames, schema_definitions
from squeal_ros.cli import main
from squeal_ros.model.reference import REFERENCE
from squeal_ros.offline.curve_run import RunProfile
from squeal_ros.offline.make_bag import Microphone, ObservedSqueal, microphone_pressure
from squeal_ros.offline.validation import match_acoustic, nearest_mode

RATE = 16000
START_NS = 1_780_300_800_000_000_000
TONE = (2.0, 4.5)  # s after the start: a 0L3 squeal in the audio
F_0L3 = 1154.0


def tone_audio(duration=6.0, tone=TONE, frequency=F_0L3, seed=0):
    t = np.arange(int(duration * RATE)) / RATE
    on = (t >= tone[0]) & (t < tone[1])
    return 0.1 * np.sin(2 * np.pi * frequency * t) * on + 0.003 * np.random.default_rng(
        seed
    ).standard_normal(len(t))


def write_inputs(writer, duration=6.0, alpha=0.02):
    """The three required inputs at 100 Hz: a wheel at the reference point, unstable throughout
    (alpha 20 mrad)."""
    for topic, kind in (
        ("/angle_of_attack", "std_msgs/msg/Float64"),
        ("/odom", "nav_msgs/msg/Odometry"),
        ("/wheel_load", "geometry_msgs/msg/WrenchStamped"),
    ):
        writer.add_topic(topic, kind)
    for k in range(int(duration * 100)):
        ns = START_NS + k * 10_000_000
        writer.write("/angle_of_attack", ns, {"data": alpha})
        writer.write(
            "/odom",
            ns,
            {"header": {"stamp": ns}, "twist": {"twist": {"linear": {"x": REFERENCE.speed_m_s}}}},
        )
        writer.write(
            "/wheel_load", ns, {"header": {"stamp": ns}, "wrench": {"force": {"z": 45e3}}}
        )


def write_audio_bag(path, frames, kind="std_msgs/msg/Int16MultiArray"):
    """A bag of inputs and ``frames`` = [(log time ns of the last sample, samples at full scale 1)]
    on /audio."""
    with Rosbag2Writer(path, compression="zstd") as writer:
        write_inputs(writer)
        writer.add_topic("/audio", kind)
        for log_ns, samples in frames:
            data = (
                np.round(np.clip(samples, -1, 1) * 32767).astype(np.int16)
                if "Int16" in kind
                else np.asarray(samples, np.float32)
            )
            writer.write("/audio", log_ns, {"data": data})
    return path


def framed(audio, size=1600):
    return [
        (START_NS + int(round((k + size - 1) / RATE * 1e9)), audio[k : k + size])
        for k in range(0, len(audio), size)
    ]


def replay(bag, out, *options):
    code = main(["replay", str(bag), "--output-dir", str(out), "--quiet", *map(str, options)])
    name = bag.name if bag.is_dir() else bag.stem
    summary = json.loads((out / f"{name}.summary.json").read_text()) if code in (0, 3) else None
    return code, summary


def params_file(tmp_path, **changes):
    values = params.defaults()
    values.update(changes)
    path = tmp_path / "params.yaml"
    path.write_text(params.render_params_yaml(values))
    return path


# -- the shipped bag -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    out = tmp_path_factory.mktemp("shipped")
    code, summary = replay(
        Path(__file__).resolve().parent.parent / "bags" / "curve_r80_audio",
        out,
        "--plot",
        out / "figure.png",
    )
    return code, summary, out


def test_shipped_bag_validates_mode_and_frequency_from_its_audio(shipped):
    code, summary, out = shipped
    assert code == 0
    validation = summary["validation"]
    assert (
        validation["reference"] == "topic"
    )  # the observed_squeal topic wins for the top-level fields
    acoustic = validation["acoustic"]
    assert len(acoustic["observed_episodes"]) == 1
    assert (acoustic["hits"], acoustic["misses"], acoustic["false_alarms"]) == (1, 0, 0)
    (match,) = acoustic["matches"]
    assert (
        match["predicted_mode"] == match["observed_mode"] == "0L3"
        and acoustic["mode_agreement"] == 1.0
    )
    assert abs(match["observed_frequency_hz"] - F_0L3) < 0.002 * F_0L3
    assert abs(match["frequency_error_percent"]) < 0.2
    audio = acoustic["audio"]
    assert audio["source"] == "/audio" and audio["sample_rate_hz"] == RATE and audio["gaps"] == 0
    assert (
        audio["implied_sample_rate_hz"] == pytest.approx(RATE, rel=1e-3)
        and not audio["rate_mismatch"]
    )
    assert all(
        audio[name] == 0
        for name in ("empty", "non_finite", "wrong_rate", "undecodable", "out_of_order", "clipped")
    )
    heard = acoustic["observed_episodes"][0]
    bool_episode = validation[
        "observed_episodes"
    ]  # the Bool topic's count: one episode, heard within a second of it
    assert bool_episode == 1 and heard["end_s"] - heard["start_s"] > 5.0


def test_shipped_bag_plot_is_written(shipped):
    _code, _summary, out = shipped
    png = (out / "figure.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 50_000


# -- audio in a bag ------------------------------------------------------------------------


def test_audio_alone_is_the_reference(tmp_path):
    bag = write_audio_bag(tmp_path / "b", framed(tone_audio()))
    code, summary = replay(
        bag, tmp_path / "out", "--params-file", params_file(tmp_path, **{"validation.topic": ""})
    )
    assert code == 0
    validation = summary["validation"]
    assert validation["reference"] == "audio" and validation["topic"] == "/audio"
    (heard,) = validation["acoustic"]["observed_episodes"]
    assert (
        abs(heard["start_s"] - (1e-9 * START_NS + TONE[0])) < 0.05
        and abs(heard["end_s"] - (1e-9 * START_NS + TONE[1])) < 0.05
    )
    assert heard["level_db"] == pytest.approx(20 * math.log10(0.1), abs=0.3)  # dBFS
    assert (
        validation["observed_episodes"] == 1 and validation["tp"] > 0 and validation["fp"] > 0
    )  # predicted all along
    assert validation["acoustic"]["matches"][0]["observed_mode"] == "0L3"


def test_float32_audio_and_calibration(tmp_path):
    bag = write_audio_bag(tmp_path / "b", framed(tone_audio()), "std_msgs/msg/Float32MultiArray")
    options = params_file(
        tmp_path,
        **{
            "validation.audio.type": "std_msgs/msg/Float32MultiArray",
            "validation.audio.pa_per_unit": 20.0,
        },
    )
    code, summary = replay(bag, tmp_path / "out", "--params-file", options)
    assert code == 0
    (heard,) = summary["validation"]["acoustic"]["observed_episodes"]
    assert heard["level_db"] == pytest.approx(
        20 * math.log10(0.1 * 20 / math.sqrt(2) / 20e-6), abs=0.3
    )
    assert summary["validation"]["acoustic"]["audio"]["level_unit"] == "dB re 20 uPa"


def test_bad_audio_is_counted_and_named_and_never_stops_the_replay(tmp_path):
    frames = framed(tone_audio())
    nan = frames[5][1].copy()
    nan[7] = np.nan
    frames[5] = (frames[5][0], nan)  # NaN: dropped
    frames[8] = (frames[8][0], np.zeros(0))  # empty: dropped
    frames[30] = (frames[30][0], np.full(1600, 1.0))  # clipped: kept
    frames.insert(
        11, (frames[10][0], frames[10][1])
    )  # the same frame twice: overlaps, out of order
    del frames[50:53]  # 0.3 s of silence on the wire: a gap
    bag = write_audio_bag(tmp_path / "b", frames, "std_msgs/msg/Float32MultiArray")
    options = params_file(tmp_path, **{"validation.audio.type": "std_msgs/msg/Float32MultiArray"})
    code, summary = replay(bag, tmp_path / "out", "--params-file", options)
    assert code == 0 and summary["complete"]
    audio = summary["validation"]["acoustic"]["audio"]
    assert (audio["non_finite"], audio["empty"], audio["clipped"], audio["out_of_order"]) == (
        1,
        1,
        1,
        1,
    )
    assert audio["gaps"] == 3  # after the NaN frame, after the empty one, and the cut
    assert set(audio["first_problem_s"]) == {
        "non_finite",
        "empty",
        "clipped",
    }  # times of the frame checks
    heard = summary["validation"]["acoustic"]["observed_episodes"]
    assert (
        len(heard) == 2
    )  # the squeal (2.0-4.5 s) is cut by the clipped frame at 3.0 s (no tone in it)
    assert heard[0]["end_s"] < heard[1]["start_s"]


def test_audio_logged_at_another_rate_than_configured_is_named(tmp_path):
    audio = tone_audio(3.0)
    slow = [
        (START_NS + int(round((k + 1599) / 8000 * 1e9)), audio[k : k + 1600])
        for k in range(0, len(audio), 1600)
    ]  # 8 kHz pace
    code, summary = replay(write_audio_bag(tmp_path / "b", slow), tmp_path / "out")
    audio_summary = summary["validation"]["acoustic"]["audio"]
    assert code == 0 and audio_summary["rate_mismatch"]
    assert audio_summary["implied_sample_rate_hz"] == pytest.approx(8000, rel=0.01)


def test_audio_topic_of_another_type_is_a_usage_error(tmp_path, capsys):
    bag = write_audio_bag(
        tmp_path / "b", framed(tone_audio(1.0)), "std_msgs/msg/Float32MultiArray"
    )
    code, _ = replay(bag, tmp_path / "out")
    assert code == 2
    assert "validation.audio.type" in capsys.readouterr().err


def test_unsupported_audio_type_names_the_supported_ones(tmp_path, capsys):
    code, _ = replay(
        tmp_path / "nothing",
        tmp_path / "out",
        "--params-file",
        params_file(tmp_path, **{"validation.audio.type": "sensor_msgs/msg/Image"}),
    )
    assert code == 2
    assert "validation.audio.type" in capsys.readouterr().err


# -- audio_common_msgs, decoded from the schema the bag carries -------------------------------

AUDIO_STAMPED_SCHEMA = """std_msgs/Header header
audio_common_msgs/Audio audio
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: audio_common_msgs/Audio
audio_common_msgs/AudioData audio_data
audio_common_msgs/AudioInfo info
================================================================================
MSG: audio_common_msgs/AudioData
float32[] float32_data
int32[] int32_data
int16[] int16_data
int8[] int8_data
uint8[] uint8_data
================================================================================
MSG: audio_common_msgs/AudioInfo
int8 format
int32 channels
int32 rate
int32 chunk
"""


def cdr_audio_stamped(int16_samples, channels, rate):
    """An AudioStamped CDR payload, encoded by hand (independent of the decoder)."""
    body = bytearray()

    def align(n):
        body.extend(b"\0" * (-len(body) % n))

    body += struct.pack("<iI", 1, 2)
    body += struct.pack("<I", 4) + b"mic\0"
    for values, code, size in (
        (np.zeros(0, np.float32), "f", 4),
        (np.zeros(0, np.int32), "i", 4),
        (int16_samples, "h", 2),
        (np.zeros(0, np.int8), "b", 1),
        (np.zeros(0, np.uint8), "B", 1),
    ):
        align(4)
        body += struct.pack("<I", len(values))
        if len(values):
            align(size)
            body += struct.pack(f"<{len(values)}{code}", *values.tolist())
    body += struct.pack("<b", 1)
    align(4)
    body += struct.pack("<iii", channels, rate, 1600)
    return b"\x00\x01\x00\x00" + bytes(body)


def test_audio_stamped_decoded_from_the_schema_first_channel():
    stereo = np.array([[100, -7], [200, -7], [-300, -7]], np.int16).ravel()
    definitions = schema_definitions("audio_common_msgs/msg/AudioStamped", AUDIO_STAMPED_SCHEMA)
    message = decode_cdr(
        cdr_audio_stamped(stereo, 2, 44100), "audio_common_msgs/msg/AudioStamped", definitions
    )
    samples, rate = audio_samples(message, "audio_common_msgs/msg/AudioStamped")
    np.testing.assert_array_equal(samples * 32768, [100, 200, -300])
    assert rate == 44100.0 and message["header"]["frame_id"] == "mic"


def test_audio_data_raw_bytes_are_16_bit_little_endian_pcm():
    definitions = schema_definitions("audio_common_msgs/msg/AudioData", "uint8[] data\n")
    pcm = np.array([1, -2, 32767], "<i2").tobytes()
    message = decode_cdr(
        b"\x00\x01\x00\x00" + struct.pack("<I", len(pcm)) + pcm,
        "audio_common_msgs/msg/AudioData",
        definitions,
    )
    samples, rate = audio_samples(message, "audio_common_msgs/msg/AudioData")
    np.testing.assert_array_equal(samples * 32768, [1, -2, 32767])
    assert rate is None


def test_audio_stamped_bag_written_by_the_mcap_library(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "stamped.mcap"
    audio = np.round(tone_audio(3.0, (0.5, 2.5)) * 32767).astype(np.int16)
    with path.open("wb") as handle:
        writer = Writer(handle)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(
            "audio_common_msgs/msg/AudioStamped", "ros2msg", AUDIO_STAMPED_SCHEMA.encode()
        )
        channel = writer.register_channel("/audio", "cdr", schema)
        for k in range(0, len(audio), 1600):
            rate = 8000 if k == 16000 else RATE  # one frame declares another rate
            log_ns = START_NS + int(round((k + 1599) / RATE * 1e9))
            writer.add_message(
                channel, log_ns, cdr_audio_stamped(audio[k : k + 1600], 1, rate), log_ns
            )
        writer.add_message(
            channel, START_NS + 4 * 10**9, b"\x00\x01\x00\x00\x05", START_NS + 4 * 10**9
        )  # cut short
        writer.finish()
    from squeal_ros.offline.audio_input import listen_bag

    heard = listen_bag(open_bag(path), "/audio", params.defaults())
    assert heard.check.counts["wrong_rate"] == 1 and heard.check.counts["undecodable"] == 1
    assert heard.check.frames == len(list(iter_audio_frames(open_bag(path), "/audio")))
    assert [round(e.frequency_hz) for e in heard.episodes] == [
        1154,
        1154,
    ]  # split where the wrong-rate frame was dropped


# -- WAV beside the bag ----------------------------------------------------------------------


@pytest.fixture()
def inputs_bag(tmp_path):
    path = tmp_path / "inputs"
    with Rosbag2Writer(path, compression="zstd") as writer:
        write_inputs(writer)
    return path


@pytest.mark.parametrize(
    "dtype, scale", [(np.int16, 32767), (np.int32, 2**31 - 1), (np.float32, 1.0)]
)
def test_wav_beside_the_bag_with_offset_or_start(tmp_path, inputs_bag, dtype, scale):
    audio = tone_audio(4.0, (1.0, 3.0))
    stereo = np.stack([audio, np.zeros_like(audio)], axis=1)  # the first channel is read
    wav = tmp_path / "mic.wav"
    wavfile.write(wav, RATE, (stereo * scale).astype(dtype))
    code, by_offset = replay(inputs_bag, tmp_path / "a", "--audio", wav, "--audio-offset", 1.5)
    assert code == 0
    (heard,) = by_offset["validation"]["acoustic"]["observed_episodes"]
    assert abs(heard["start_s"] - (1e-9 * START_NS + 1.5 + 1.0)) < 0.05
    assert by_offset["validation"]["reference"] == "audio" and by_offset["validation"][
        "topic"
    ] == str(wav)
    code, by_start = replay(
        inputs_bag, tmp_path / "b", "--audio", wav, "--audio-start", "2026-06-01T08:00:01.5Z"
    )
    assert (
        by_start["validation"]["acoustic"]["observed_episodes"]
        == by_offset["validation"]["acoustic"]["observed_episodes"]
    )


@pytest.mark.parametrize(
    "options, words",
    [
        (["--audio-start", "yesterday"], "ISO 8601"),
        (["--audio-offset", "1"], None),
    ],
)
def test_wav_option_errors(tmp_path, inputs_bag, capsys, options, words):
    wav = tmp_path / "mic.wav"
    wavfile.write(wav, RATE, np.zeros(RATE, np.int16))
    if words is None:  # --audio-offset without --audio
        code, _ = replay(inputs_bag, tmp_path / "out", *options)
        assert code == 2 and "--audio" in capsys.readouterr().err
        return
    code, _ = replay(inputs_bag, tmp_path / "out", "--audio", wav, *options)
    assert code == 2 and words in capsys.readouterr().err


def test_not_a_wav_and_two_bags_are_usage_errors(tmp_path, inputs_bag, capsys):
    text = tmp_path / "notes.wav"
    text.write_text("not audio")
    assert replay(inputs_bag, tmp_path / "out", "--audio", text)[0] == 2
    assert "not a readable WAV" in capsys.readouterr().err
    wav = tmp_path / "mic.wav"
    wavfile.write(wav, RATE, np.zeros(RATE, np.int16))
    other = tmp_path / "other"
    shutil.copytree(inputs_bag, other)
    code = main(
        [
            "replay",
            str(inputs_bag),
            str(other),
            "--output-dir",
            str(tmp_path / "o"),
            "--audio",
            str(wav),
            "--quiet",
        ]
    )
    assert code == 2 and "one bag" in capsys.readouterr().err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


# -- validation.acoustic by hand ---------------------------------------------------------------


def test_match_acoustic_counts_modes_and_frequencies():
    names, natural = ("0L2", "0L3", "0L4"), (444.0, 1154.0, 2153.0)
    predicted = [
        {"start_s": 0.0, "end_s": 10.0, "predicted_mode": "0L3", "predicted_frequency_hz": 1150.0},
        {
            "start_s": 20.0,
            "end_s": 25.0,
            "predicted_mode": "0L2",
            "predicted_frequency_hz": 440.0,
        },  # nothing heard: false alarm
        {
            "start_s": 40.0,
            "end_s": 45.0,
            "predicted_mode": "0L3",
            "predicted_frequency_hz": 1150.0,
        },
    ]
    observed = [
        {"start_s": 1.0, "end_s": 9.0, "frequency_hz": 1160.0, "level_db": -20.0},
        {"start_s": 30.0, "end_s": 35.0, "frequency_hz": 600.0, "level_db": -25.0},  # missed
        {
            "start_s": 45.5,
            "end_s": 50.0,
            "frequency_hz": 2150.0,
            "level_db": -22.0,
        },  # hit, but another mode
    ]
    result = match_acoustic(predicted, observed, (0.0, 60.0), names, natural)
    assert (result["hits"], result["misses"], result["false_alarms"]) == (2, 1, 1)
    assert result["f1"] == pytest.approx(
        2 * (2 / 3) * (2 / 3) / (4 / 3)
    )  # precision 2/3, recall 2/3
    first, second = result["matches"]
    assert first["observed_mode"] == "0L3" and first[
        "observed_mode_distance_percent"
    ] == pytest.approx(100 * 6 / 1154)
    assert first["frequency_error_percent"] == pytest.approx(100 * (1150 - 1160) / 1160)
    assert second["observed_mode"] == "0L4" and second["predicted_mode"] == "0L3"
    assert result["mode_agreement"] == 0.5
    assert [e["frequency_hz"] for e in result["observed_episodes"]] == [1160.0, 600.0, 2150.0]
    assert nearest_mode(600.0, names, natural) == ("0L2", pytest.approx(100 * 156 / 444))


def test_match_acoustic_without_anything_heard():
    result = match_acoustic(
        [
            {
                "start_s": 0.0,
                "end_s": 1.0,
                "predicted_mode": "0L3",
                "predicted_frequency_hz": 1154.0,
            }
        ],
        [],
        (0.0, 5.0),
        ("0L3",),
        (1154.0,),
    )
    assert (result["hits"], result["misses"], result["false_alarms"]) == (0, 0, 1)
    assert result["f1"] is None and result["mode_agreement"] is None and result["matches"] == []


# -- the synthetic microphone ----------------------------------------------------------------


def test_microphone_pressure_follows_the_radiation_model():
    duration, level_db = 2.0, 150.0  # v_y rms 1e-9 * 10^(150/20) = 0.0316 m/s
    times = np.arange(0.0, duration, 0.2)
    observed = ObservedSqueal(
        times,
        np.ones(len(times), bool),
        np.full(len(times), level_db),
        tuple(((1000.0, 0.0), (2000.0, -6.0)) for _ in times),
    )
    t = np.arange(0.0, duration + 0.01, 0.01)
    profile = RunProfile(
        t, 5.0 * t, np.full_like(t, 5.0), np.full_like(t, 0.02), np.full_like(t, 45e3)
    )
    quiet = Microphone(rolling_level_db=-100.0, sensor_noise_db=-100.0)
    _, pressure = microphone_pressure(observed, profile, quiet, 0.425, np.random.default_rng(0))
    expected = (
        415.0
        / 1.0
        * math.sqrt(1.0 * 0.5 * math.pi * 0.425**2 / (2 * math.pi))
        / 7.5
        * 1e-9
        * 10 ** (level_db / 20)
    )
    expected *= 1.2 * 343.0 / 415.0  # ρc of the model's air
    assert np.sqrt(np.mean(pressure[RATE // 2 :] ** 2)) == pytest.approx(expected, rel=0.01)
    silent = ObservedSqueal(
        times, np.zeros(len(times), bool), np.full(len(times), -np.inf), tuple(() for _ in times)
    )
    rolling = Microphone(sensor_noise_db=-100.0)
    _, noise = microphone_pressure(silent, profile, rolling, 0.425, np.random.default_rng(0))
    level = 20 * np.log10(np.sqrt(np.mean(noise**2)) / 20e-6)
    assert level == pytest.approx(
        rolling.rolling_level_db + 30 * math.log10(5.0 / rolling.rolling_reference_speed_m_s),
        abs=0.1,
    )


def test_read_wav_24_bit(tmp_path):
    import wave

    from squeal_ros.offline.audio_input import read_wav

    values = np.array([0, 1, -1, 2**23 - 1, -(2**23), 4096], np.int32)
    path = tmp_path / "mic24.wav"
    with wave.open(
        str(path), "wb"
    ) as handle:  # the standard library writes 24-bit PCM; scipy cannot
        handle.setnchannels(1)
        handle.setsampwidth(3)
        handle.setframerate(48000)
        handle.writeframes(b"".join(int(v).to_bytes(3, "little", signed=True) for v in values))
    rate, samples = read_wav(str(path))
    assert rate == 48000.0
    np.testing.assert_allclose(samples, values / 2**23, atol=1e-12)
