"""The squeal-ros command line: the --json contract and bad-input behaviour."""

import json
import subprocess
import sys

import pytest

from squeal_ros.cli import main

MODE_KEYS = {
    "name",
    "natural_frequency_hz",
    "frequency_hz",
    "damping",
    "critical_damping",
    "growth_rate_db_s",
    "unstable",
}
TOP_KEYS = {
    "alpha",
    "alpha_c",
    "speed",
    "load",
    "mu_s",
    "gamma",
    "lateral_offset",
    "method",
    "unstable",
    "predicted_mode",
    "predicted_frequency_hz",
    "max_growth_rate_db_s",
    "modes",
}


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object
    return json.loads(out)


def test_stability_json_contract_at_the_reference(capsys):
    result = run_json(capsys, "stability", "--json")
    assert set(result) == TOP_KEYS
    assert result["method"] == "coupled" and result["unstable"] is True
    assert result["predicted_mode"] == "0L3"
    assert result["predicted_frequency_hz"] == pytest.approx(1154, rel=1e-3)
    assert result["alpha_c"] == pytest.approx(0.0132, abs=1e-4)
    assert (
        result["speed"] == pytest.approx(20 / 3.6)
        and result["load"] == 45e3
        and result["gamma"] == -0.1
    )
    assert [m["name"] for m in result["modes"]] == [f"0L{n}" for n in range(8)]
    for mode in result["modes"]:
        assert set(mode) == MODE_KEYS
        assert mode["unstable"] == (mode["growth_rate_db_s"] > 0)
        assert 0 <= mode["critical_damping"] < 1  # a fraction, not %
    assert result["max_growth_rate_db_s"] == max(m["growth_rate_db_s"] for m in result["modes"])


def test_stable_point_has_nulls(capsys):
    result = run_json(capsys, "stability", "--json", "--alpha", "0.01", "--method", "approximate")
    assert (
        result["unstable"] is False
        and result["predicted_mode"] is None
        and result["predicted_frequency_hz"] is None
    )


def test_constant_friction_has_no_critical_angle(capsys):
    result = run_json(capsys, "stability", "--json", "--gamma", "0")
    assert result["alpha_c"] is None and result["unstable"] is False


def test_options_override_the_params_file(capsys, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    friction:\n      mu_s: 0.3\n")
    result = run_json(
        capsys, "stability", "--json", "--params-file", str(params), "--load", "30000"
    )
    assert result["mu_s"] == 0.3 and result["load"] == 30000


def test_readable_table(capsys):
    assert main(["stability"]) == 0
    out = capsys.readouterr().out
    assert "13.20 mrad" in out and "SQUEAL predicted: mode 0L3" in out


def test_study_follows_table1_by_default(capsys):
    result = run_json(capsys, "study", "--param", "speed", "--json")
    assert result["values"] == pytest.approx([10 / 3.6, 20 / 3.6, 40 / 3.6])
    alpha_c = [r["alpha_c"] for r in result["results"]]
    assert alpha_c[0] > alpha_c[1] > alpha_c[2]  # Table 6: alpha_c falls with V_x
    assert all(9e-3 < a < 16e-3 for a in alpha_c)  # Section 4.1: 9 to 16 mrad
    assert main(["study", "--param", "gamma"]) == 0
    assert "0L7" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["stability", "--alpha", "nan"], "--alpha"),
        (["stability", "--alpha", "0.5"], "--alpha = 0.5 must be within [-0.2, 0.2] rad"),
        (["stability", "--speed", "0"], "--speed = 0 must be positive"),
        (["stability", "--load", "-1"], "--load = -1 must be within"),
        (["stability", "--mu-s", "3"], "--mu-s = 3 must be within [0.05, 1]"),
        (["stability", "--gamma", "0.2"], "--gamma = 0.2 must be within [-5, 0] s/m"),
        (["stability", "--gamma", "-5", "--speed", "50", "--alpha", "0.2"], "must stay positive"),
        (["stability", "--wheel", "missing.yaml"], "--wheel: missing.yaml: no such file"),
        (
            ["stability", "--wheel", "/nonexistent.yaml"],
            "--wheel: /nonexistent.yaml: no such file\n",
        ),
        (["stability", "--params-file", "missing.yaml"], "cannot read parameter file"),
        (["stability", "--method", "exact"], "invalid choice"),
        (["study", "--param", "load", "--values", "1e9"], "--load = 1e+09 must be within"),
        (["bogus"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, fragment):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert fragment in captured.err and captured.err.count("\n") == 1 and not captured.out


def test_console_entry_point_runs_as_a_module():
    done = subprocess.run(
        [sys.executable, "-m", "squeal_ros", "stability", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(done.stdout)["predicted_mode"] == "0L3"


def test_map_json_marks_squeal_above_the_critical_angle(capsys):
    result = run_json(capsys, "map", "--json", "--points", "12")
    growth = result["max_growth_rate_db_s"]
    assert len(growth) == 12 and len(growth[0]) == 12
    for j, alpha_c in enumerate(result["alpha_c"]):
        for i, alpha in enumerate(result["alpha"]):
            if alpha < alpha_c:
                assert growth[i][j] < 0 and result["predicted_mode"][i][j] is None
    assert growth[-1][-1] > 0 and result["predicted_mode"][-1][-1] is not None


@pytest.mark.parametrize(
    "argv",
    [
        ["map", "--points", "1"],
        ["map", "--speed-range", "5", "2"],
        ["map", "--alpha-range", "0", "0.9"],
    ],
)
def test_map_bad_ranges(capsys, argv):
    assert main(argv) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize(
    "argv", [["stability"], ["study", "--param", "load"], ["map", "--points", "10"]]
)
def test_plots_are_written(tmp_path, capsys, argv):
    pytest.importorskip("matplotlib")
    path = tmp_path / "plot.png"
    assert main(argv + ["--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    out = capsys.readouterr().out
    assert out.endswith(f"plot written to {path}\n") and out.count("\n") > 1  # the results too


def test_study_says_which_units_it_shows(capsys):
    assert main(["study", "--param", "speed", "--values", "5", "10"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "speed shown in km/h (--values in m/s)" in out[0]
    assert [line.split()[0] for line in out[2:]] == ["18", "36"]


def test_replay_line_carries_the_validation():
    from squeal_ros.offline.replay import summary_line

    episode = {
        "predicted_mode": "0L3",
        "predicted_frequency_hz": 1153.97,
        "max_growth_rate_db_s": 80.0,
    }
    quiet = {
        "predicted_mode": "0L2",
        "predicted_frequency_hz": 447.0,
        "max_growth_rate_db_s": 20.0,
    }
    summary = {
        "assessments": 10,
        "episodes": [quiet, episode],
        "time_at_risk_fraction": 0.5,
        "validation": None,
    }
    assert summary_line(summary) == (
        "10 assessments, 2 episodes (mode 0L3 at 1154 Hz), 50.0% time at risk, "
        "no observed squeal to validate against"
    )
    summary["validation"] = {
        "topic": "/observed_squeal",
        "hits": 1,
        "observed_episodes": 2,
        "misses": 1,
        "false_alarms": 0,
        "f1": 0.8929,
        "median_onset_lead_s": 1.37,
    }
    assert summary_line(summary).endswith(
        "; against /observed_squeal: 1 of 2 squeals predicted, 1 missed, 0 false alarms, "
        "F1 0.89, onset lead 1.37 s (median)"
    )


SIMULATE_KEYS = {
    "limit_cycle",
    "time_to_limit_cycle_s",
    "dominant_mode",
    "fundamental_hz",
    "vy_amplitude_m_s",
    "vy_level_db",
    "mean_force_ratio",
    "harmonics",
    "modal_rms",
}


def test_simulate_json_contract(capsys):
    result = run_json(capsys, "simulate", "--json", "--duration", "0.6")
    assert SIMULATE_KEYS <= set(result)
    assert result["limit_cycle"] is True and result["dominant_mode"] == "0L3"
    assert result["fundamental_hz"] == pytest.approx(1154, rel=0.01)
    assert set(result["modal_rms"]) == {f"0L{n}" for n in range(8)}
    assert all(set(h) == {"frequency_hz", "level_db_re_peak"} for h in result["harmonics"])


def test_simulate_stable_point_decays(capsys):
    result = run_json(capsys, "simulate", "--json", "--duration", "0.2", "--alpha", "0.008")
    assert result["limit_cycle"] is False and result["level_slope_db_s"] < 0


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["--duration", "0"], "--duration = 0 must be within"),
        (["--initial", "mode:9L9"], "unknown mode '9L9'"),
        (["--initial", "random"], "must be 'paper' or 'mode:NAME'"),
    ],
)
def test_simulate_bad_input(capsys, argv, fragment):
    assert main(["simulate"] + argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1


def test_simulate_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    path = tmp_path / "sim.png"
    assert main(["simulate", "--duration", "0.2", "--plot", str(path)]) == 0
    assert path.stat().st_size > 20_000


def test_params_command_prints_a_loadable_file(capsys, tmp_path):
    assert main(["params"]) == 0
    path = tmp_path / "p.yaml"
    path.write_text(capsys.readouterr().out)
    from squeal_ros import parameters

    assert parameters.load_params_file(path) == parameters.defaults()


def test_plot_into_a_missing_folder_is_refused_before_computing(tmp_path, capsys):
    assert (
        main(["simulate", "--duration", "5", "--plot", str(tmp_path / "missing" / "x.png")]) == 2
    )
    assert "does not exist" in capsys.readouterr().err


def test_wheel_given_as_a_directory(capsys, tmp_path):
    assert main(["stability", "--wheel", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
