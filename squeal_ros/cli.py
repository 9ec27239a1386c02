"""``squeal-ros``: the command line (a thin edge over the model, the monitor and the replay).

Exit codes (:mod:`squeal_ros.usage`): 0 success, 1 an output could not be written, 2 bad usage
or configuration, 3 a recording was incomplete (replay, fleet), 130 Ctrl-C, 143 SIGTERM; every
error is one line on stderr, without traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, replace

import numpy as np

from . import parameters as params
from .bag.atomic import remove_pending
from .model.reference import REFERENCE, TABLE1_RANGES, OperatingPoint
from .model.stability import METHODS, Stability, analyse, analyse_batch
from .offline.fleet import configure_fleet_parser
from .offline.replay import add_replay_command
from .usage import (
    EXIT_OUTPUT,
    EXIT_USAGE,
    OutputError,
    UsageError,
    exit_code_of_stop,
    terminate_on_sigterm,
)

__all__ = ["main", "read_profile_csv"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2) instead of usage dumps."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


# operating-point options: option name -> (OperatingPoint field, metavar, unit, range source)
_POINT_OPTIONS = {
    "alpha": ("alpha_rad", "RAD", "rad", "inputs.alpha"),
    "speed": ("speed_m_s", "M_PER_S", "m/s", "inputs.speed"),
    "load": ("load_n", "N", "N", "inputs.load"),
    "mu-s": ("mu_s", "X", "", "friction.mu_s"),
    "gamma": ("gamma_s_per_m", "S_PER_M", "s/m", "friction.gamma_s_per_m"),
    "lateral-offset": ("lateral_offset_m", "M", "m", "operating.lateral_offset_m"),
}


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def _add_point_options(parser: argparse.ArgumentParser) -> None:
    for option, (field, metavar, unit, _source) in _POINT_OPTIONS.items():
        default = getattr(REFERENCE, field)
        parser.add_argument(
            f"--{option}",
            type=_finite_float,
            metavar=metavar,
            help=f"{field} ({unit or 'dimensionless'}; default {default:g} or the params file)",
        )
    parser.add_argument(
        "--wheel",
        metavar="FILE",
        help="wheel modal basis YAML (default: the params file's wheel_file)",
    )
    parser.add_argument(
        "--params-file",
        metavar="FILE",
        help="ROS parameter YAML (the node's config/squeal_monitor.yaml format)",
    )


@dataclass(frozen=True)
class Setup:
    """What a command analyses: parameters, wheel, contact law and the operating point."""

    values: dict
    wheel: object
    contact: object
    point: OperatingPoint


def _option_range(values: dict, source: str) -> tuple[float, float]:
    if source.startswith("inputs."):
        return values[f"{source}.min"], values[f"{source}.max"]
    spec = params.spec(source)
    return spec.minimum, spec.maximum


def check_option(values: dict, option: str, value: float) -> float:
    """``value`` if within the option's configured range, else UsageError naming it."""
    _field, _metavar, unit, source = _POINT_OPTIONS[option]
    low, high = _option_range(values, source)
    if not low <= value <= high:
        raise UsageError(
            f"--{option} = {value:g} must be within [{low:g}, {high:g}] {unit}".rstrip()
        )
    return value


def load_setup(args) -> Setup:
    """Parameters, wheel and operating point from the options (UsageError when invalid)."""
    from .wheel_file import WheelFileError, load_wheel

    try:
        values = (
            params.load_params_file(args.params_file) if args.params_file else params.defaults()
        )
        contact = params.contact_law(values)
    except params.ParameterError as error:
        raise UsageError(str(error)) from None
    try:
        wheel = load_wheel(args.wheel or values["wheel_file"])
    except (WheelFileError, FileNotFoundError) as error:
        raise UsageError(f"--wheel: {error}") from None
    point = replace(
        REFERENCE,
        mu_s=values["friction.mu_s"],
        gamma_s_per_m=values["friction.gamma_s_per_m"],
        lateral_offset_m=values["operating.lateral_offset_m"],
    )
    overrides = {}
    for option, (field, *_rest) in _POINT_OPTIONS.items():
        value = getattr(args, option.replace("-", "_"), None)
        if value is not None:
            overrides[field] = check_option(values, option, value)
    point = replace(point, **overrides)
    check_point(point, wheel)
    return Setup(values, wheel, contact, point)


def check_point(point: OperatingPoint, wheel) -> None:
    """Physical validity of an operating point for the analysis (UsageError)."""
    if point.speed_m_s <= 0:
        raise UsageError(f"--speed = {point.speed_m_s:g} must be positive (m/s) for the analysis")
    mu = point.mu_s + point.gamma_s_per_m * point.speed_m_s * abs(point.alpha_rad)
    if mu <= 0:
        raise UsageError(
            f"friction coefficient mu = mu_s + gamma V_x |alpha| = {mu:.3g} must stay positive:"
            " lower |gamma|, --speed or --alpha"
        )
    low, high = wheel.offset_range_m
    if not low <= point.lateral_offset_m <= high:
        raise UsageError(
            f"--lateral-offset = {point.lateral_offset_m:g} must be within [{low:g}, {high:g}] m"
            " for this wheel"
        )


def _none_if_nan(value):
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else value


def stability_json(result: Stability) -> dict:
    """The ``stability --json`` contract (SI units; damping as fractions)."""
    p = result.operating_point
    return {
        "alpha": p.alpha_rad,
        "alpha_c": _none_if_nan(result.alpha_c_rad),
        "speed": p.speed_m_s,
        "load": p.load_n,
        "mu_s": p.mu_s,
        "gamma": p.gamma_s_per_m,
        "lateral_offset": p.lateral_offset_m,
        "method": result.method,
        "unstable": result.is_unstable,
        "predicted_mode": result.predicted_mode,
        "predicted_frequency_hz": result.predicted_frequency_hz,
        "max_growth_rate_db_s": result.max_growth_rate_db_s,
        "modes": [
            {
                "name": name,
                "natural_frequency_hz": float(result.natural_frequency_hz[i]),
                "frequency_hz": float(result.frequency_hz[i]),
                "damping": float(result.damping[i]),
                "critical_damping": float(result.critical_damping[i]),
                "growth_rate_db_s": float(result.growth_rate_db_s[i]),
                "unstable": bool(result.unstable[i]),
            }
            for i, name in enumerate(result.names)
        ],
    }


def _mrad(value) -> str:
    return "none" if value is None else f"{1e3 * value:.2f} mrad"


def _print_stability(result: Stability) -> None:
    p = result.operating_point
    print(
        f"alpha {_mrad(p.alpha_rad)}, V_x {p.speed_m_s:.3f} m/s ({3.6 * p.speed_m_s:.1f} km/h), "
        f"N {p.load_n / 1e3:.1f} kN, "
        f"mu_s {p.mu_s:g}, gamma {p.gamma_s_per_m:g} s/m, u_y+ {p.lateral_offset_m:g} m"
    )
    print(
        f"critical angle of attack alpha_c: {_mrad(result.alpha_c_rad)}; method: {result.method}"
    )
    print(
        f"{'mode':<6}{'f_n (Hz)':>10}{'f (Hz)':>10}{'eta (%)':>10}{'eta_c (%)':>11}"
        f"{'growth (dB/s)':>15}  "
    )
    for i, name in enumerate(result.names):
        mark = "unstable" if result.unstable[i] else ""
        print(
            f"{name:<6}{result.natural_frequency_hz[i]:>10.1f}{result.frequency_hz[i]:>10.1f}"
            f"{100 * result.damping[i]:>10.3f}{100 * result.critical_damping[i]:>11.3f}"
            f"{result.growth_rate_db_s[i]:>15.1f}  {mark}"
        )
    if result.is_unstable:
        print(
            f"SQUEAL predicted: mode {result.predicted_mode} at "
            f"{result.predicted_frequency_hz:.1f} Hz, {result.max_growth_rate_db_s:.1f} dB/s"
        )
    else:
        print("stable: no squeal predicted")


def _cmd_stability(args) -> int:
    setup = load_setup(args)
    result = analyse(setup.wheel, setup.contact, setup.point, args.method)
    if args.plot:
        from .plots import plot_stability

        plot_stability(result, args.plot)
    if args.json:
        print(json.dumps(stability_json(result)))
        return 0
    _print_stability(result)
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


_SI_UNITS = {
    field: unit or "dimensionless" for field, _metavar, unit, _source in _POINT_OPTIONS.values()
}

# study parameters: CLI name -> (OperatingPoint field, Table 1 key, display unit, display scale)
_STUDY = {
    "alpha": ("alpha_rad", "alpha_rad", "mrad", 1e3),
    "speed": ("speed_m_s", "speed_m_s", "km/h", 3.6),
    "load": ("load_n", "load_n", "kN", 1e-3),
    "mu-s": ("mu_s", "mu_s", "", 1.0),
    "gamma": ("gamma_s_per_m", "gamma_s_per_m", "s/m", 1.0),
    "lateral-offset": ("lateral_offset_m", "lateral_offset_m", "m", 1.0),
}


def run_study(setup: Setup, name: str, values, method: str) -> list[Stability]:
    """One stability result per value of the swept parameter (SI values)."""
    field = _STUDY[name][0]
    results = []
    for value in values:
        point = replace(setup.point, **{field: float(value)})
        check_point(point, setup.wheel)
        results.append(analyse(setup.wheel, setup.contact, point, method))
    return results


_STUDY_PLOT_POINTS = 61  # the default plot's sweep between Table 1's minimum and maximum


def _cmd_study(args) -> int:
    setup = load_setup(args)
    field, table_key, unit, scale = _STUDY[args.param]
    values = args.values if args.values else list(TABLE1_RANGES[table_key])
    for value in values:
        check_option(setup.values, args.param, value)
    results = run_study(setup, args.param, values, args.method)
    if args.plot:
        from .plots import plot_study

        if args.values:
            plot_study(args.param, values, results, args.plot, unit, scale)
        else:  # a curve through Table 1's range, its three values marked
            sweep = np.linspace(values[0], values[-1], _STUDY_PLOT_POINTS)
            marked = list(zip(values, ("min", "ref", "max")))
            plot_study(
                args.param,
                sweep,
                run_study(setup, args.param, sweep, args.method),
                args.plot,
                unit,
                scale,
                marked,
            )
    if args.json:
        print(
            json.dumps(
                {
                    "param": args.param,
                    "values": list(map(float, values)),
                    "method": args.method,
                    "results": [stability_json(r) for r in results],
                }
            )
        )
        return 0
    labels = ["min", "ref", "max"] if not args.values else [""] * len(values)
    header = f"{args.param + (f' ({unit})' if unit else ''):<22}{'alpha_c (mrad)':>15}" + "".join(
        f"{n:>8}" for n in setup.wheel.names
    )
    shown = (
        f"; {args.param} shown in {unit} (--values in {_SI_UNITS[field]})" if scale != 1.0 else ""
    )
    print(f"growth rates (dB/s), method {args.method}; others at the reference{shown}")
    print(header)
    for label, value, result in zip(labels, values, results):
        cells = "".join(f"{g:>8.1f}" for g in result.growth_rate_db_s)
        alpha_c = "none" if result.alpha_c_rad is None else f"{1e3 * result.alpha_c_rad:.1f}"
        print(f"{(label + ' ' if label else '') + f'{value * scale:g}':<22}{alpha_c:>15}{cells}")
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def run_map(setup: Setup, alpha, speed, method: str) -> dict:
    """Largest growth rate and predicted mode over the grid α × V_x (batch API); α_c per speed."""
    grid_alpha, grid_speed = np.meshgrid(alpha, speed, indexing="ij")
    p = setup.point
    batch = analyse_batch(
        setup.wheel,
        setup.contact,
        grid_alpha.ravel(),
        grid_speed.ravel(),
        p.load_n,
        p.mu_s,
        p.gamma_s_per_m,
        p.lateral_offset_m,
        method,
    )
    predicted = batch.predicted_index.reshape(grid_alpha.shape)
    names = np.array(setup.wheel.names + ("",), dtype=object)
    return {
        "alpha": list(map(float, alpha)),
        "speed": list(map(float, speed)),
        "alpha_c": [
            _none_if_nan(float(a)) for a in batch.alpha_c_rad.reshape(grid_alpha.shape)[0]
        ],
        "max_growth_rate_db_s": batch.max_growth_rate_db_s.reshape(grid_alpha.shape).tolist(),
        "predicted_mode": [[names[k] or None for k in row] for row in predicted],
        "method": method,
    }


def _cmd_map(args) -> int:
    setup = load_setup(args)
    for option, (low, high) in (("alpha", args.alpha_range), ("speed", args.speed_range)):
        check_option(setup.values, option, low)
        check_option(setup.values, option, high)
        if not low < high:
            raise UsageError(f"--{option}-range: low {low:g} must be below high {high:g}")
    if args.speed_range[0] <= 0:
        raise UsageError("--speed-range must be positive (m/s)")
    if not 2 <= args.points <= 1000:
        raise UsageError(f"--points = {args.points} must be within [2, 1000]")
    alpha = np.linspace(*args.alpha_range, args.points)
    speed = np.linspace(*args.speed_range, args.points)
    check_point(
        replace(setup.point, alpha_rad=max(abs(alpha[0]), abs(alpha[-1])), speed_m_s=speed[-1]),
        setup.wheel,
    )
    result = run_map(setup, alpha, speed, args.method)
    if args.plot:
        from .plots import plot_map

        alpha_c = np.array([np.nan if a is None else a for a in result["alpha_c"]])
        p = setup.point
        title = (
            f"stability map ({args.method}): N = {p.load_n / 1e3:.1f} kN, μs = {p.mu_s:g}, "
            f"γ = {p.gamma_s_per_m:g} s/m"
        )
        plot_map(alpha, speed, np.array(result["max_growth_rate_db_s"]), alpha_c, args.plot, title)
    if args.json:
        print(json.dumps(result))
        return 0
    growth = np.array(result["max_growth_rate_db_s"])
    alpha_c = [a for a in result["alpha_c"] if a is not None]
    print(
        f"{(growth > 0).mean():.0%} of the {growth.size} grid points squeal "
        f"(largest growth rate {growth.max():.1f} dB/s); "
        + (
            f"alpha_c from {_mrad(min(alpha_c))} to {_mrad(max(alpha_c))}"
            if alpha_c
            else "no alpha_c (gamma >= 0)"
        )
    )
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def _initial_condition(text: str, wheel) -> str:
    if text == "paper":
        return text
    if text.startswith("mode:"):
        try:
            wheel.index(text[5:])
        except ValueError as error:
            raise UsageError(f"--initial: {error}") from None
        return text
    raise UsageError(f"--initial = {text!r} must be 'paper' or 'mode:NAME'")


def _cmd_simulate(args) -> int:
    from .model.timedomain import simulate
    from .progress import ProgressBar

    setup = load_setup(args)
    if not 0.01 <= args.duration <= 60:
        raise UsageError(f"--duration = {args.duration:g} must be within [0.01, 60] s")
    initial = _initial_condition(args.initial, setup.wheel)
    bar = ProgressBar("simulating", enabled=args.duration >= 0.5)
    try:
        result = simulate(
            setup.wheel,
            setup.contact,
            setup.point,
            args.duration,
            initial,
            args.vertical,
            progress=bar,
        )
    finally:
        bar.close()
    if args.plot:
        from .plots import plot_simulation

        plot_simulation(result, args.plot)
    if args.json:
        print(json.dumps(result.to_dict()))
        return 0
    summary = result.to_dict()
    state = (
        "limit cycle"
        if result.limit_cycle
        else ("decays to equilibrium" if result.level_slope_db_s < 0 else "no settled cycle")
    )
    print(
        f"{state} after {result.simulated_s:.3f} s simulated"
        + (f" (settled at {result.time_to_limit_cycle_s:.3f} s)" if result.limit_cycle else "")
    )
    if result.dominant_mode:
        print(
            f"dominant mode {result.dominant_mode}, "
            f"fundamental {summary['fundamental_hz'] or 0:.1f} Hz"
        )
    print(
        f"v_y amplitude {result.vy_amplitude_m_s:.4f} m/s "
        f"(level {result.vy_level_db:.1f} dB re 1e-9 m/s); "
        f"mean f_y / T_y = {result.mean_force_ratio:.4f}"
    )
    for frequency, level in result.harmonics[:3]:
        print(f"  harmonic {frequency:8.1f} Hz: {level:6.1f} dB re peak")
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def _cmd_params(args) -> int:
    try:
        values = (
            params.load_params_file(args.params_file) if args.params_file else params.defaults()
        )
    except params.ParameterError as error:
        raise UsageError(str(error)) from None
    sys.stdout.write(params.render_params_yaml(values))
    return 0


def _cmd_make_bag(args) -> int:
    from .offline.curve_run import CurveRun
    from .offline.make_bag import write_run_bag

    setup = load_setup(args)
    if os.path.exists(args.output):
        raise UsageError(f"{args.output} already exists; choose a new bag directory")
    parent = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(parent):
        raise UsageError(f"{args.output}: folder {parent} does not exist")
    for option, value, low, high, unit in (
        ("--radius", args.radius, 1.0, 1e5, "m"),
        ("--curve-length", args.curve_length, 1.0, 1e5, "m"),
        ("--transition-length", args.transition_length, 0.0, 1e5, "m"),
        ("--straight-length", args.straight_length, 0.0, 1e5, "m"),
        ("--curve-speed", args.curve_speed, 0.1, 60.0, "m/s"),
        ("--straight-speed", args.straight_speed, 0.1, 60.0, "m/s"),
        ("--lateral-play", args.lateral_play, 0.0, 0.05, "m"),
        ("--check-period", args.check_period, 0.01, 10.0, "s"),
        ("--max-growth", args.max_growth, 0.01, 10.0, "s"),
        ("--seed", args.seed, 0, 2**32 - 1, ""),
    ):
        if not low <= value <= high:
            raise UsageError(
                f"{option} = {value:g} must be within [{low:g}, {high:g}] {unit}".rstrip()
            )
    if setup.values["validation.topic"] and setup.values["validation.type"] != "std_msgs/msg/Bool":
        raise UsageError(
            "make-bag writes the observed squeal as std_msgs/msg/Bool: set validation.type to it"
            " (or validation.topic to '')"
        )
    try:
        run = CurveRun(
            radius_m=args.radius,
            curve_length_m=args.curve_length,
            transition_length_m=args.transition_length,
            straight_length_m=args.straight_length,
            curve_speed_m_s=args.curve_speed,
            straight_speed_m_s=args.straight_speed,
            lateral_play_m=args.lateral_play,
            static_load_n=setup.point.load_n,
        )
    except ValueError as error:
        raise UsageError(str(error)) from None
    microphone = None
    if args.audio:
        from .offline.make_bag import Microphone

        if not 0.5 <= args.mic_distance <= 1000.0:
            raise UsageError(
                f"--mic-distance = {args.mic_distance:g} must be within [0.5, 1000] m"
            )
        if not setup.values["validation.audio.topic"]:
            raise UsageError(
                "make-bag --audio writes validation.audio.topic: set it (it is empty)"
            )
        microphone = Microphone(
            distance_m=args.mic_distance,
            sample_rate_hz=setup.values["validation.audio.sample_rate_hz"],
        )
    description = write_run_bag(
        args.output,
        run,
        setup.values,
        setup.wheel,
        setup.contact,
        seed=args.seed,
        check_period_s=args.check_period,
        max_growth_s=args.max_growth,
        microphone=microphone,
    )
    print(
        json.dumps({"bag": args.output, **description})
        if args.json
        else f"wrote {args.output}: {description['duration_s']:.1f} s, "
        f"peak angle of attack {1e3 * description['max_alpha_rad']:.1f} mrad, "
        f"observed squeal {description['observed_squeal_s']:.1f} s"
    )
    return 0


def read_profile_csv(path: str):
    """The ``r_m,z_m`` CSV of a cross-section ('#' lines are comments) as a validated Profile."""
    from .wheel_fem.profile import Profile

    with open(path, encoding="utf-8") as lines:
        rows = [
            line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")
        ]
    if not rows or [c.strip() for c in rows[0].split(",")] != ["r_m", "z_m"]:
        raise UsageError(f"{path}: needs a header line 'r_m,z_m' then one point per line")
    points = []
    for number, row in enumerate(rows[1:], start=1):
        try:
            r_m, z_m = (float(cell) for cell in row.split(","))
        except ValueError:
            raise UsageError(
                f"{path}: data row {number} {row!r} must be two numbers r_m,z_m"
            ) from None
        points.append((r_m, z_m))
    return Profile.from_points([p[0] for p in points], [p[1] for p in points], where=path)


def _cmd_wheel_modes(args) -> int:
    import yaml

    try:
        from .wheel_fem import Material, compute_wheel_modes
    except ImportError as error:
        raise UsageError(
            f"wheel-modes needs the fem extra ({error}): pip install 'squeal_ros[fem]'"
        ) from None
    from .wheel_fem.report import assign_damping, modes_json, wheel_file_header, wheel_file_modes
    from .wheel_file import format_wheel, write_wheel

    profile = read_profile_csv(args.profile)
    per_mode = None
    if args.damping_file:
        try:
            with open(args.damping_file, encoding="utf-8") as text:
                per_mode = yaml.safe_load(text)
        except yaml.YAMLError:
            per_mode = None
        if not isinstance(per_mode, dict):
            raise UsageError(
                f"--damping-file {args.damping_file}: needs a mapping of mode name (or 'default')"
                " to eta"
            )
    material = Material(args.young_modulus, args.poisson_ratio, args.density)
    result = compute_wheel_modes(
        profile,
        material,
        bore=args.bore,
        max_frequency_hz=args.max_frequency_hz,
        harmonics=args.harmonics,
        contact_z_m=args.contact_z,
        lateral_offsets_m=args.lateral_offsets,
        mesh_size_m=args.mesh_size,
    )
    damping = assign_damping(
        result, args.damping, {str(k): v for k, v in (per_mode or {}).items()}
    )
    if args.output:
        name = os.path.splitext(os.path.basename(args.output))[0]
        header = wheel_file_header(
            result, os.path.basename(args.profile), "scipy.sparse.linalg.eigsh, shift-invert"
        )
        text = format_wheel(
            name,
            f"Axisymmetric FE modes of {os.path.basename(args.profile)}",
            wheel_file_modes(result, damping),
            result.lateral_offsets_m,
            header,
        )
        write_wheel(args.output, text)
    if args.plot:
        from .plots import plot_wheel_modes

        plot_wheel_modes(result, args.plot)
    if args.json:
        print(json.dumps(modes_json(result, damping)))
    else:
        centre = int(np.argmin(np.abs(result.lateral_offsets_m)))
        print(
            f"{'mode':8s} {'n':>3s} {'f (Hz)':>9s} {'phi_y':>9s} {'phi_z':>9s}  "
            f"({result.mass_kg:.1f} kg, bore {result.bore})"
        )
        for mode in result.modes:
            print(
                f"{mode.name:8s} {mode.harmonic:3d} {mode.natural_frequency_hz:9.1f} "
                f"{mode.phi_y[centre]:9.5f} {mode.phi_z[centre]:9.5f}"
            )
    return 0


def _add_outputs(parser: argparse.ArgumentParser, plot_help: str) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", metavar="FILE.png", help=plot_help + " (needs matplotlib)")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="squeal-ros",
        description="Physics-based railway curve squeal prediction (Chiello et al. 2006).",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    stability = commands.add_parser(
        "stability", help="linear stability of every wheel mode at one operating point"
    )
    _add_point_options(stability)
    stability.add_argument(
        "--method",
        choices=METHODS,
        default="coupled",
        help="coupled eigenvalues of eq. (10) (default) or eq. (14)",
    )
    _add_outputs(stability, "bar chart of the growth rates")
    stability.set_defaults(handler=_cmd_stability)

    study = commands.add_parser(
        "study", help="one-parameter sweep in the layout of the paper's Tables 2-4"
    )
    study.add_argument("--param", required=True, choices=list(_STUDY), help="parameter to sweep")
    study.add_argument(
        "--values",
        nargs="+",
        type=_finite_float,
        metavar="V",
        help="values in SI units: rad, m/s, N, -, s/m, m (default: Table 1 min, reference, max);"
        " shown in mrad, km/h, kN",
    )
    _add_point_options(study)
    study.add_argument(
        "--method",
        choices=METHODS,
        default="approximate",
        help="approximate (default, as Tables 2-4) or coupled",
    )
    _add_outputs(study, "alpha_c and growth rates against the parameter")
    study.set_defaults(handler=_cmd_study)

    simulate = commands.add_parser(
        "simulate",
        help="nonlinear time-domain simulation of eq. (9): limit cycle, level, spectrum",
    )
    _add_point_options(simulate)
    simulate.add_argument(
        "--duration",
        type=_finite_float,
        default=1.5,
        metavar="S",
        help="simulated time in s (default 1.5)",
    )
    simulate.add_argument(
        "--initial",
        default="paper",
        metavar="paper|mode:NAME",
        help="initial condition (default: the paper's)",
    )
    simulate.add_argument(
        "--vertical",
        action="store_true",
        help="with vertical dynamics (Hertz f_z, loss of contact)",
    )
    _add_outputs(simulate, "time history, modal levels, limit cycle and spectrum")
    simulate.set_defaults(handler=_cmd_simulate)

    make_bag = commands.add_parser(
        "make-bag", help="write a synthetic curve-run recording (rosbag2 directory)"
    )
    make_bag.add_argument("output", help="new bag directory")
    make_bag.add_argument(
        "--radius",
        type=_finite_float,
        default=80.0,
        metavar="M",
        help="curve radius in m (default 80)",
    )
    make_bag.add_argument(
        "--curve-length",
        type=_finite_float,
        default=60.0,
        metavar="M",
        help="circular curve length in m (default 60)",
    )
    make_bag.add_argument(
        "--transition-length",
        type=_finite_float,
        default=20.0,
        metavar="M",
        help="each transition in m (default 20)",
    )
    make_bag.add_argument(
        "--straight-length",
        type=_finite_float,
        default=30.0,
        metavar="M",
        help="straight before and after in m (default 30)",
    )
    make_bag.add_argument(
        "--curve-speed",
        type=_finite_float,
        default=20 / 3.6,
        metavar="M_PER_S",
        help="speed in the curve (default 5.556 = 20 km/h)",
    )
    make_bag.add_argument(
        "--straight-speed",
        type=_finite_float,
        default=30 / 3.6,
        metavar="M_PER_S",
        help="speed on the straights (default 8.333 = 30 km/h)",
    )
    make_bag.add_argument(
        "--lateral-play",
        type=_finite_float,
        default=0.005,
        metavar="M",
        help="lateral play used by the bogie yaw in m (default 0.005)",
    )
    make_bag.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    make_bag.add_argument(
        "--check-period",
        type=_finite_float,
        default=0.2,
        metavar="S",
        help="observed-squeal check period in s (default 0.2)",
    )
    make_bag.add_argument(
        "--max-growth",
        type=_finite_float,
        default=1.5,
        metavar="S",
        help="longest simulated growth in s (default 1.5)",
    )
    make_bag.add_argument(
        "--load", type=_finite_float, metavar="N", help="static wheel load in N (default 45000)"
    )
    make_bag.add_argument("--wheel", metavar="FILE", help="wheel modal basis YAML")
    make_bag.add_argument(
        "--params-file", metavar="FILE", help="ROS parameter YAML: topics, types, fields, friction"
    )
    make_bag.add_argument(
        "--json", action="store_true", help="print one JSON object describing the bag"
    )
    make_bag.add_argument(
        "--audio",
        action="store_true",
        help="also record a wayside microphone (validation.audio.topic, type and sample rate)",
    )
    make_bag.add_argument(
        "--mic-distance",
        type=_finite_float,
        default=7.5,
        metavar="M",
        help="microphone distance from the wheel in m (default 7.5)",
    )
    make_bag.set_defaults(handler=_cmd_make_bag)

    add_replay_command(commands)
    configure_fleet_parser(
        commands.add_parser(
            "fleet",
            help="replay many recordings in parallel on Dask: fleet tables of runs and episodes",
        )
    )

    params_command = commands.add_parser(
        "params", help="print the parameter file (defaults, or --params-file completed with them)"
    )
    params_command.add_argument(
        "--params-file", metavar="FILE", help="ROS parameter YAML to validate and complete"
    )
    params_command.set_defaults(handler=_cmd_params)

    stability_map = commands.add_parser(
        "map", help="stability map over angle of attack x speed (batch API)"
    )
    _add_point_options(stability_map)
    stability_map.add_argument(
        "--alpha-range",
        nargs=2,
        type=_finite_float,
        default=[0.0, 0.03],
        metavar=("LO", "HI"),
        help="rad (default 0 0.03)",
    )
    stability_map.add_argument(
        "--speed-range",
        nargs=2,
        type=_finite_float,
        default=[1.0, 15.0],
        metavar=("LO", "HI"),
        help="m/s (default 1 15)",
    )
    stability_map.add_argument(
        "--points", type=int, default=100, help="grid points per axis (default 100)"
    )
    stability_map.add_argument("--method", choices=METHODS, default="coupled")
    _add_outputs(stability_map, "colour map of the largest growth rate with the alpha_c line")
    stability_map.set_defaults(handler=_cmd_map)

    wheel_modes = commands.add_parser(
        "wheel-modes",
        help="a wheel file from a cross-section by axisymmetric finite elements (fem extra)",
    )
    wheel_modes.add_argument(
        "profile", metavar="PROFILE.csv", help="cross-section polygon, columns r_m,z_m"
    )
    wheel_modes.add_argument("--output", metavar="WHEEL.yaml", help="wheel file to write")
    # the wheel's steel is the contact's: one declaration of E and nu (parameters.py)
    young_modulus = params.spec("contact.young_modulus_pa").default
    poisson_ratio = params.spec("contact.poisson_ratio").default
    wheel_modes.add_argument(
        "--young-modulus",
        type=_finite_float,
        default=young_modulus,
        metavar="PA",
        help=f"Pa (default {young_modulus:g}, contact.young_modulus_pa)",
    )
    wheel_modes.add_argument(
        "--poisson-ratio",
        type=_finite_float,
        default=poisson_ratio,
        metavar="X",
        help=f"(default {poisson_ratio:g}, contact.poisson_ratio)",
    )
    wheel_modes.add_argument(
        "--density",
        type=_finite_float,
        default=7850.0,
        metavar="KG_M3",
        help="kg/m^3 (default 7850)",
    )
    wheel_modes.add_argument(
        "--bore",
        choices=("clamped", "free"),
        default="clamped",
        help="bore fixed (on the axle, default) or free",
    )
    wheel_modes.add_argument(
        "--harmonics",
        type=int,
        metavar="N",
        help="Fourier harmonics n = 0..N (default: until one has no mode below the cut-off)",
    )
    wheel_modes.add_argument(
        "--max-frequency-hz",
        type=_finite_float,
        default=6000.0,
        metavar="F",
        help="cut-off in Hz (default 6000)",
    )
    wheel_modes.add_argument(
        "--contact-z",
        type=_finite_float,
        metavar="M",
        help="contact z on the tread in m (default: 70 mm from the rim's flange-side face)",
    )
    wheel_modes.add_argument(
        "--lateral-offsets",
        nargs="+",
        type=_finite_float,
        default=[-0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03],
        metavar="M",
        help="offsets u_y+ along z in m (default -0.03 .. 0.03 by 0.01)",
    )
    damping = wheel_modes.add_mutually_exclusive_group()
    damping.add_argument(
        "--damping",
        type=_finite_float,
        metavar="ETA",
        help="structural damping factor of every mode (default: the paper's)",
    )
    damping.add_argument(
        "--damping-file", metavar="F", help="YAML mapping mode name (or 'default') to eta"
    )
    wheel_modes.add_argument(
        "--mesh-size",
        type=_finite_float,
        default=0.01,
        metavar="M",
        help="element edge in m (default 0.01)",
    )
    _add_outputs(wheel_modes, "mesh and mode shapes")
    wheel_modes.set_defaults(handler=_cmd_wheel_modes)
    return parser


def main(argv=None) -> int:
    parser = _build_parser()
    terminate_on_sigterm()
    try:
        args = parser.parse_args(argv)
        plot = getattr(args, "plot", None)
        if plot and not os.path.isdir(os.path.dirname(os.path.abspath(plot))):
            raise UsageError(
                f"--plot {plot}: folder {os.path.dirname(os.path.abspath(plot))} does not exist"
            )
        return args.handler(args)
    except OutputError as error:
        print(f"squeal-ros: error: {error.strerror}", file=sys.stderr)
        return EXIT_OUTPUT
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except KeyboardInterrupt as stop:  # Ctrl-C or SIGTERM
        remove_pending()  # the commands abort their outputs; this takes what a signal cut short
        print(
            f"squeal-ros: {str(stop) or 'interrupted (Ctrl-C)'}; no partial output left",
            file=sys.stderr,
        )
        return exit_code_of_stop(stop)
    except (UsageError, ImportError, ValueError, OSError) as error:
        # bad usage, an optional extra that is not installed (plots, fleet), an invalid value or
        # file
        print(f"squeal-ros: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
