"""The one configuration of squeal_ros: every parameter, declared once.

The ``squeal_monitor`` node declares these as ROS parameters (with descriptions, ranges
and read-only flags); the CLI, the replay and the fleet job read the same ROS
parameter YAML (``/**: ros__parameters:``) through :func:`load_params_file`. Physical
defaults come from :mod:`squeal_ros.model.reference` and
:class:`squeal_ros.model.contact.ContactGeometry`. SI units inside; the unit is in each
name or description.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .model.contact import ContactGeometry, ContactLaw, hertz_contact
from .model.reference import REFERENCE, TABLE1_RANGES

__all__ = [
    "INPUTS",
    "PARAMETERS",
    "ParameterError",
    "ParameterSpec",
    "contact_law",
    "defaults",
    "load_params_file",
    "validate",
]


class ParameterError(ValueError):
    """An invalid parameter value or parameter file (the message is one line)."""


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: ROS name, default, description (with units) and valid values."""

    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False

    @property
    def kind(self) -> type:
        return list if isinstance(self.default, list) else type(self.default)

    def valid_range(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        low = "-inf" if self.minimum is None else f"{self.minimum:g}"
        high = "inf" if self.maximum is None else f"{self.maximum:g}"
        what = {bool: "true or false", str: "a string"}.get(self.kind)
        return what or f"within [{low}, {high}]"


_REFERENCE_GEOMETRY = ContactGeometry()
_REFERENCE_CONTACT = hertz_contact(_REFERENCE_GEOMETRY, REFERENCE.load_n)

# Inputs of the monitor: name -> (default topic, type, field, scale, valid range SI, required)
INPUTS = {
    "alpha": ("angle_of_attack", "std_msgs/msg/Float64", "data", 1.0, (-0.2, 0.2), True),
    "speed": ("odom", "nav_msgs/msg/Odometry", "twist.twist.linear.x", 1.0, (-60.0, 60.0), True),
    "load": (
        "wheel_load",
        "geometry_msgs/msg/WrenchStamped",
        "wrench.force.z",
        1.0,
        (1e3, 3e5),
        True,
    ),
    "lateral_offset": ("", "std_msgs/msg/Float64", "data", 1.0, (-0.05, 0.05), False),
    "mu_s": ("", "std_msgs/msg/Float64", "data", 1.0, (0.05, 1.0), False),
    "gamma": ("", "std_msgs/msg/Float64", "data", 1.0, (-5.0, 0.0), False),
}
_INPUT_UNITS = {
    "alpha": "rad",
    "speed": "m/s",
    "load": "N",
    "lateral_offset": "m",
    "mu_s": "",
    "gamma": "s/m",
}
_SCALE_EXAMPLES = {
    "alpha": "0.001 for mrad",
    "speed": "1/3.6 for km/h",
    "load": "1000 for kN",
    "lateral_offset": "0.001 for mm",
    "mu_s": "0.01 for percent",
    "gamma": "0.001 for s/km",
}


def _input_specs():
    specs = []
    for name, (topic, type_name, field, scale, (low, high), required) in INPUTS.items():
        unit = _INPUT_UNITS[name]
        target, within = (
            (f"{name} in {unit}", f"in {unit}")
            if unit
            else (f"the dimensionless {name}", "(dimensionless)")
        )
        need = "required" if required else "optional; empty = use the parameter value"
        specs += [
            ParameterSpec(
                f"inputs.{name}.topic",
                topic,
                f"Topic of the {name} input ({need}); relative names follow the namespace",
                read_only=True,
            ),
            ParameterSpec(
                f"inputs.{name}.type",
                type_name,
                f"Message type of the {name} input",
                read_only=True,
            ),
            ParameterSpec(
                f"inputs.{name}.field",
                field,
                f"Field path of the {name} value in the message, e.g. twist.twist.linear.x",
                read_only=True,
            ),
            ParameterSpec(
                f"inputs.{name}.scale",
                scale,
                f"Factor from the message value to {target} (e.g. {_SCALE_EXAMPLES[name]})",
                -1e9,
                1e9,
                read_only=True,
            ),
            ParameterSpec(
                f"inputs.{name}.min",
                low,
                f"Smallest valid {name} {within}; smaller samples are rejected",
                -1e12,
                1e12,
            ),
            ParameterSpec(
                f"inputs.{name}.max",
                high,
                f"Largest valid {name} {within}; larger samples are rejected",
                -1e12,
                1e12,
            ),
        ]
    return specs


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "wheel_id",
        "wheel",
        "Wheel identifier: hardware_id in /diagnostics, wheel column of fleet tables",
        read_only=True,
    ),
    ParameterSpec(
        "vehicle_id",
        "",
        "Vehicle identifier for fleet tables (empty: from the bag's name)",
        read_only=True,
    ),
    ParameterSpec(
        "wheel_file",
        "metro_0p85.yaml",
        "Wheel modal basis YAML; a bare name is looked up in the package's config/wheels",
        read_only=True,
    ),
    ParameterSpec(
        "analysis.method",
        "coupled",
        "Nominal stability analysis: coupled eigenvalues of eq. (10) or the approximate "
        "criterion eq. (14)",
        choices=("coupled", "approximate"),
    ),
    ParameterSpec(
        "contact.model",
        "geometry",
        "Contact from Hertz/Kalker geometry, or from a known creep coefficient",
        choices=("geometry", "creep_coefficient"),
        read_only=True,
    ),
    ParameterSpec(
        "contact.wheel_rolling_radius_m",
        _REFERENCE_GEOMETRY.wheel_rolling_radius_m,
        "Wheel rolling radius R_xxw in m",
        0.05,
        5.0,
        read_only=True,
    ),
    ParameterSpec(
        "contact.wheel_transverse_radius_m",
        _REFERENCE_GEOMETRY.wheel_transverse_radius_m,
        "Wheel transverse profile radius R_yyw in m (negative: concave; .inf: straight); "
        "default calibrated to alpha_c = 13.2 mrad",
        -math.inf,
        math.inf,
        read_only=True,
    ),
    ParameterSpec(
        "contact.rail_longitudinal_radius_m",
        _REFERENCE_GEOMETRY.rail_longitudinal_radius_m,
        "Rail longitudinal radius R_xxr in m (.inf: straight track)",
        -math.inf,
        math.inf,
        read_only=True,
    ),
    ParameterSpec(
        "contact.rail_transverse_radius_m",
        _REFERENCE_GEOMETRY.rail_transverse_radius_m,
        "Rail head transverse radius R_yyr in m",
        -math.inf,
        math.inf,
        read_only=True,
    ),
    ParameterSpec(
        "contact.young_modulus_pa",
        _REFERENCE_GEOMETRY.young_modulus_pa,
        "Young's modulus of wheel and rail steel in Pa",
        1e9,
        1e12,
        read_only=True,
    ),
    ParameterSpec(
        "contact.poisson_ratio",
        _REFERENCE_GEOMETRY.poisson_ratio,
        "Poisson ratio of wheel and rail steel",
        0.0,
        0.5,
        read_only=True,
    ),
    ParameterSpec(
        "contact.creep_coefficient_n",
        _REFERENCE_CONTACT.creep_coefficient_n,
        "Creep coefficient K = G a b C22 in N at contact.reference_load_n "
        "(contact.model = creep_coefficient)",
        1e3,
        1e10,
        read_only=True,
    ),
    ParameterSpec(
        "contact.static_penetration_m",
        _REFERENCE_CONTACT.static_penetration_m,
        "Static penetration delta_s in m at contact.reference_load_n "
        "(contact.model = creep_coefficient)",
        1e-7,
        1e-2,
        read_only=True,
    ),
    ParameterSpec(
        "contact.reference_load_n",
        REFERENCE.load_n,
        "Load in N at which contact.creep_coefficient_n and contact.static_penetration_m hold "
        "(both scale as N^(2/3))",
        1.0,
        1e7,
        read_only=True,
    ),
    ParameterSpec(
        "friction.mu_s",
        REFERENCE.mu_s,
        "Friction coefficient mu_s at zero sliding velocity, eq. (7)",
        0.05,
        1.0,
    ),
    ParameterSpec(
        "friction.gamma_s_per_m",
        REFERENCE.gamma_s_per_m,
        "Friction slope gamma in s/m (<= 0: velocity weakening), eq. (7)",
        -5.0,
        0.0,
    ),
    ParameterSpec(
        "operating.lateral_offset_m",
        REFERENCE.lateral_offset_m,
        "Lateral offset u_y+ of the contact point in m when no lateral_offset input is given",
        -0.05,
        0.05,
    ),
    *_input_specs(),
    ParameterSpec(
        "monitor.stale_timeout_s",
        0.5,
        "An input older than this (s) makes the assessment STALE",
        0.001,
        3600.0,
    ),
    ParameterSpec(
        "monitor.stationary_speed_m_s",
        0.5,
        "Below this speed (m/s) the wheel is stationary: risk 0, status OK",
        0.0,
        100.0,
    ),
    ParameterSpec(
        "monitor.max_rate_hz",
        0.0,
        "Most assessments per second (0: one per input sample)",
        0.0,
        1e6,
    ),
    ParameterSpec(
        "monitor.max_future_s",
        0.5,
        "A sample stamped more than this (s) after its reference time (node clock on receipt; "
        "log time offline) is rejected",
        0.0,
        3600.0,
    ),
    ParameterSpec(
        "monitor.time_jump_tolerance_s",
        0.25,
        "Time going back by more than this (s), reference time or an input's stamps, "
        "resets the monitor",
        0.001,
        3600.0,
    ),
    ParameterSpec(
        "risk.samples",
        256,
        "Number of (mu_s, gamma) samples for the risk (0: risk from the nominal result only)",
        0,
        65536,
        read_only=True,
    ),
    ParameterSpec(
        "risk.seed", 0, "Seed of the scrambled Sobol sample set", 0, 2**31 - 1, read_only=True
    ),
    ParameterSpec(
        "risk.method",
        "approximate",
        "Stability method for the risk samples",
        choices=("approximate", "coupled"),
    ),
    ParameterSpec(
        "risk.mu_s_range",
        [TABLE1_RANGES["mu_s"][0], TABLE1_RANGES["mu_s"][2]],
        "Range [low, high] of mu_s for the risk (Table 1)",
        0.05,
        1.0,
    ),
    ParameterSpec(
        "risk.gamma_range_s_per_m",
        [TABLE1_RANGES["gamma_s_per_m"][2], TABLE1_RANGES["gamma_s_per_m"][0]],
        "Range [low, high] of gamma in s/m for the risk (Table 1)",
        -5.0,
        0.0,
    ),
    ParameterSpec("status.warn_on", 0.3, "Risk at or above which the status turns WARN", 0.0, 1.0),
    ParameterSpec("status.warn_off", 0.2, "Risk below which a WARN status clears", 0.0, 1.0),
    ParameterSpec(
        "status.error_on", 0.7, "Risk at or above which the status turns ERROR", 0.0, 1.0
    ),
    ParameterSpec(
        "status.error_off", 0.6, "Risk below which an ERROR status falls back to WARN", 0.0, 1.0
    ),
    ParameterSpec(
        "status.min_hold_s",
        0.5,
        "Minimum time (s) a status is held before it may change again",
        0.0,
        3600.0,
    ),
    ParameterSpec(
        "diagnostics.period_s", 1.0, "Period of /diagnostics messages in s", 0.01, 3600.0
    ),
    ParameterSpec(
        "validation.topic",
        "observed_squeal",
        "Observed-squeal reference topic for replay validation (empty: none; absent from a bag: "
        "no validation)",
        read_only=True,
    ),
    ParameterSpec(
        "validation.type",
        "std_msgs/msg/Bool",
        "Message type of the observed-squeal reference (Bool, or Float64 level)",
        read_only=True,
    ),
    ParameterSpec(
        "validation.field", "data", "Field path of the observed-squeal value", read_only=True
    ),
    ParameterSpec(
        "validation.threshold",
        0.5,
        "A Float64 level at or above this is observed squeal (Bool: true)",
        -1e12,
        1e12,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.topic",
        "audio",
        "Microphone audio topic for acoustic validation (empty: none; absent from a bag: no "
        "acoustic validation)",
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.type",
        "std_msgs/msg/Int16MultiArray",
        "Message type of the audio: std_msgs/msg/Int16MultiArray or Float32MultiArray "
        "(mono PCM), audio_common_msgs/msg/AudioData, AudioDataStamped or AudioStamped",
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.sample_rate_hz",
        16000.0,
        "Sample rate of the audio in Hz (the message types without a rate field)",
        1000.0,
        384000.0,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.pa_per_unit",
        0.0,
        "Microphone calibration: Pa per sample unit at full scale 1.0 "
        "(0: levels in dBFS, else dB re 20 uPa)",
        0.0,
        1e6,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.frame_s",
        0.1,
        "Analysis window of the short-time spectra in s (Hann, half overlap)",
        0.01,
        2.0,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.band_low_hz",
        400.0,
        "Lowest squeal frequency searched in Hz",
        200.0,
        100000.0,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.band_high_hz",
        10000.0,
        "Highest squeal frequency searched in Hz (also limited by the Nyquist frequency)",
        200.0,
        100000.0,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.prominence_db",
        9.0,
        "ECMA-418-1 prominence ratio in dB a tone must exceed above 1 kHz "
        "(+10 lg(1 kHz/f) up to 1 kHz)",
        0.0,
        60.0,
        read_only=True,
    ),
    ParameterSpec(
        "validation.audio.min_duration_s",
        0.3,
        "Shortest run of prominent-tone frames in s that counts as squeal",
        0.0,
        60.0,
        read_only=True,
    ),
    ParameterSpec(
        "position.topic",
        "gps",
        "Position topic for fleet episode tables (NavSatFix or Odometry; empty or absent from a "
        "bag: none)",
        read_only=True,
    ),
    ParameterSpec(
        "position.type",
        "sensor_msgs/msg/NavSatFix",
        "Message type of the position topic",
        read_only=True,
    ),
)

_BY_NAME = {spec.name: spec for spec in PARAMETERS}


def defaults() -> dict[str, Any]:
    """Every parameter at its default value."""
    return {
        spec.name: (list(spec.default) if isinstance(spec.default, list) else spec.default)
        for spec in PARAMETERS
    }


def spec(name: str) -> ParameterSpec:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ParameterError(f"unknown parameter {name!r}") from None


def validate(name: str, value: Any) -> Any:
    """The value converted to the parameter's type, or ParameterError naming the valid range."""
    s = spec(name)
    kind = s.kind
    if kind is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{name} = {value!r} must be true or false")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ParameterError(f"{name} = {value!r} must be a string")
        if s.choices and value not in s.choices:
            raise ParameterError(f"{name} = {value!r} must be {s.valid_range()}")
        return value
    if kind is list:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ParameterError(
                f"{name} = {value!r} must be a list [low, high] {s.valid_range()}"
            )
        pair = [_number(name, v, s, float) for v in value]
        if pair[0] > pair[1]:
            raise ParameterError(f"{name} = {value!r}: low must not exceed high")
        return pair
    return _number(name, value, s, kind)


def _number(name, value, s: ParameterSpec, kind):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {value!r} must be a number {s.valid_range()}")
    if kind is int:
        if not float(value).is_integer():
            raise ParameterError(f"{name} = {value!r} must be a whole number {s.valid_range()}")
        value = int(value)
    else:
        value = float(value)
    infinite_ok = s.minimum == -math.inf or s.maximum == math.inf
    if math.isnan(value) or (math.isinf(value) and not infinite_ok):
        raise ParameterError(f"{name} = {value!r} must be finite and {s.valid_range()}")
    if (s.minimum is not None and value < s.minimum) or (
        s.maximum is not None and value > s.maximum
    ):
        raise ParameterError(f"{name} = {value!r} must be {s.valid_range()}")
    return value


def _flatten(tree, prefix=""):
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, name + ".")
        else:
            yield name, value


def load_params_file(path, node_name: str = "squeal_monitor") -> dict[str, Any]:
    """Read a ROS 2 parameter YAML and return every parameter (defaults where absent).

    Takes the ``ros__parameters`` of ``/**`` and then of ``node_name`` (or ``/node_name``),
    later ones overriding; nested keys become dotted names. Unknown names, wrong types
    and out-of-range values raise ParameterError naming the file and the parameter.
    """
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as error:
        raise ParameterError(f"cannot read parameter file {path}: {error.strerror}") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ParameterError(f"parameter file {path} is not valid YAML{where}") from None
    if not isinstance(document, dict):
        raise ParameterError(f"parameter file {path} must map node names to ros__parameters")
    values = defaults()
    sections = [key for key in ("/**", node_name, "/" + node_name) if key in document]
    if not sections:
        raise ParameterError(f"parameter file {path} has no '/**' or '{node_name}' section")
    for key in sections:
        block = document[key]
        if not isinstance(block, dict) or not isinstance(block.get("ros__parameters"), dict):
            raise ParameterError(
                f"parameter file {path}: section {key!r} needs a ros__parameters mapping"
            )
        for name, value in _flatten(block["ros__parameters"]):
            try:
                values[name] = validate(name, value)
            except ParameterError as error:
                raise ParameterError(f"{path}: {error}") from None
    check_consistency(values)
    return values


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, float) and math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if isinstance(value, float):
        text = repr(value)
        return text if "." in text.split("e")[0] or "inf" in text else text.replace("e", ".0e", 1)
    return str(value)


def render_params_yaml(values: dict[str, Any] | None = None) -> str:
    """A ROS 2 parameter file (``/**: ros__parameters:``) of ``values`` (default: the defaults),
    one comment line per parameter with its description and valid range."""
    values = defaults() if values is None else values
    lines = [
        "# squeal_monitor parameters: the one configuration of squeal_ros (SI units).",
        "# Read by the node (ros2 run squeal_ros squeal_monitor --ros-args --params-file FILE), "
        "the launch files",
        "# and every squeal-ros command (--params-file FILE). Generated by `squeal-ros params`.",
        "/**:",
        "  ros__parameters:",
    ]
    previous: list[str] = []
    for spec in PARAMETERS:
        parts = spec.name.split(".")
        common = 0
        while common < min(len(previous), len(parts)) - 1 and previous[common] == parts[common]:
            common += 1
        for depth in range(common, len(parts) - 1):
            lines.append("    " + "  " * depth + parts[depth] + ":")
        indent = "    " + "  " * (len(parts) - 1)
        detail = f" ({spec.valid_range()})" if spec.kind not in (str, bool) or spec.choices else ""
        lines.append(
            f"{indent}# {spec.description}{detail}{' [read-only]' if spec.read_only else ''}"
        )
        lines.append(f"{indent}{parts[-1]}: {_yaml_value(values[spec.name])}")
        previous = parts
    return "\n".join(lines) + "\n"


def render_params_markdown() -> str:
    """The parameter table of the README (a test keeps the README equal to it)."""
    rows = ["| parameter | default | valid | live | description |", "|---|---|---|---|---|"]
    for spec in PARAMETERS:
        valid = spec.valid_range() if spec.kind not in (str, bool) or spec.choices else ""
        default = _yaml_value(spec.default).replace("|", "\\|")
        rows.append(
            f"| `{spec.name}` | `{default}` | {valid} | {'' if spec.read_only else 'yes'} | "
            f"{spec.description} |"
        )
    return "\n".join(rows) + "\n"


def check_consistency(values: dict[str, Any]) -> None:
    """Relations between parameters (ParameterError when broken)."""
    for name in INPUTS:
        low, high = values[f"inputs.{name}.min"], values[f"inputs.{name}.max"]
        if low >= high:
            raise ParameterError(
                f"inputs.{name}.min = {low} must be below inputs.{name}.max = {high}"
            )
    for level in ("warn", "error"):
        if values[f"status.{level}_off"] > values[f"status.{level}_on"]:
            raise ParameterError(f"status.{level}_off must not exceed status.{level}_on")
    if values["validation.audio.band_low_hz"] >= values["validation.audio.band_high_hz"]:
        raise ParameterError(
            "validation.audio.band_low_hz must be below validation.audio.band_high_hz"
        )
    if values["status.warn_on"] > values["status.error_on"]:
        raise ParameterError("status.warn_on must not exceed status.error_on")
    for name, (_topic, *_rest, required) in INPUTS.items():
        if required and not values[f"inputs.{name}.topic"]:
            raise ParameterError(
                f"inputs.{name}.topic must name a topic (the {name} input is required)"
            )


def contact_law(values: dict[str, Any]) -> ContactLaw:
    """The contact law the parameters describe (ParameterError when the geometry is invalid)."""
    if values["contact.model"] == "creep_coefficient":
        return ContactLaw.from_reference(
            values["contact.creep_coefficient_n"],
            values["contact.static_penetration_m"],
            values["contact.reference_load_n"],
        )
    geometry = ContactGeometry(
        wheel_rolling_radius_m=values["contact.wheel_rolling_radius_m"],
        wheel_transverse_radius_m=values["contact.wheel_transverse_radius_m"],
        rail_longitudinal_radius_m=values["contact.rail_longitudinal_radius_m"],
        rail_transverse_radius_m=values["contact.rail_transverse_radius_m"],
        young_modulus_pa=values["contact.young_modulus_pa"],
        poisson_ratio=values["contact.poisson_ratio"],
    )
    try:
        return ContactLaw.from_geometry(geometry)
    except ValueError as error:
        raise ParameterError(f"contact geometry: {error}") from None
