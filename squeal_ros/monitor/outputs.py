"""What the ``squeal_monitor`` node publishes for an assessment, as plain values (no ROS).

The node turns these into ROS messages and the offline replay encodes the very same
contents into its results bag, so the rules of what is published when live in one place.
Contents are plain values or mappings of the messages' fields
(the form :func:`squeal_ros.bag.messages.encode` takes).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .monitor import MODEL, Assessment, AssessmentColumns
from .status import Status

__all__ = [
    "INPUT_TYPES",
    "OUTPUT_TYPES",
    "diagnostic_status",
    "growth_rates_layout",
    "output_columns",
    "outputs",
    "text",
]

# Supported input message types -> whether the stamp comes from header.stamp (else the clock).
INPUT_TYPES = {
    "std_msgs/msg/Float64": False,
    "std_msgs/msg/Float32": False,
    "geometry_msgs/msg/Vector3Stamped": True,
    "geometry_msgs/msg/TwistStamped": True,
    "geometry_msgs/msg/WrenchStamped": True,
    "nav_msgs/msg/Odometry": True,
}

# Output topics, relative to the node's namespace, and their message types.
OUTPUT_TYPES = {
    "squeal/risk": "std_msgs/msg/Float64",
    "squeal/predicted_mode": "std_msgs/msg/String",
    "squeal/predicted_frequency": "std_msgs/msg/Float64",
    "squeal/max_growth_rate": "std_msgs/msg/Float64",
    "squeal/critical_angle": "std_msgs/msg/Float64",
    "squeal/growth_rates": "std_msgs/msg/Float64MultiArray",
}
DIAGNOSTICS_TOPIC = "/diagnostics"


def growth_rates_layout(mode_names) -> dict:
    """The MultiArrayLayout of squeal/growth_rates: one dimension labelled with the comma-joined
    mode names."""
    size = len(mode_names)
    return {
        "dim": [{"label": ",".join(mode_names), "size": size, "stride": size}],
        "data_offset": 0,
    }


def outputs(assessment: Assessment) -> list[tuple[str, Any]]:
    """(topic, content) in publishing order for one assessment.

    risk (-) and predicted_mode ("" when stable) when there is a risk: never while STALE
    or outside the model, so the risk is never NaN; then, when the model ran,
    predicted_frequency (Hz, 0 when stable), max_growth_rate (dB/s), critical_angle (rad,
    only when there is one) and growth_rates (dB/s per mode, :func:`growth_rates_layout`).
    :func:`output_columns` applies the same rules to many assessments at once.
    """
    a = assessment
    values = []
    if a.risk is not None:
        values += [("squeal/risk", a.risk), ("squeal/predicted_mode", a.predicted_mode or "")]
    if a.growth_rate_db_s is None:
        return values
    values += [
        ("squeal/predicted_frequency", a.predicted_frequency_hz or 0.0),
        ("squeal/max_growth_rate", a.max_growth_rate_db_s),
    ]
    if a.alpha_c_rad is not None:
        values.append(("squeal/critical_angle", a.alpha_c_rad))
    values.append(
        (
            "squeal/growth_rates",
            {"layout": growth_rates_layout(a.mode_names), "data": list(a.growth_rate_db_s)},
        )
    )
    return values


def output_columns(columns: AssessmentColumns) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The rules of :func:`outputs` for many assessments: topic -> (published, contents), in
    publishing order.

    ``published`` (A,) says which assessments publish the topic; contents, one per
    assessment (meaningless where not published): floats, the predicted mode's index (−1:
    "" when stable) for squeal/predicted_mode, (A, modes) growth rates for squeal/growth_rates.
    """
    with_risk = ~np.isnan(columns.risk)
    modelled = columns.condition == MODEL
    return {
        "squeal/risk": (with_risk, columns.risk),
        "squeal/predicted_mode": (with_risk, columns.predicted_index),
        "squeal/predicted_frequency": (
            modelled,
            np.nan_to_num(columns.predicted_frequency_hz, nan=0.0),
        ),
        "squeal/max_growth_rate": (modelled, columns.max_growth_rate_db_s),
        "squeal/critical_angle": (~np.isnan(columns.alpha_c_rad), columns.alpha_c_rad),
        "squeal/growth_rates": (modelled, columns.growth_rate_db_s),
    }


_TEXT_BY_TYPE = {
    type(None): lambda _value: "",
    bool: lambda value: "true" if value else "false",
    Status: lambda value: value.name,
}


def text(value) -> str:
    """A value as a diagnostic KeyValue holds it: "" for None, true/false, status names, else
    str()."""
    convert = _TEXT_BY_TYPE.get(type(value))
    return str(value) if convert is None else convert(value)


def diagnostic_status(assessment: Assessment, node_name: str, hardware_id: str) -> dict:
    """The DiagnosticStatus fields for one assessment: every number of it as a KeyValue."""
    return {
        "level": int(assessment.status),
        "name": f"{node_name}: squeal",
        "message": f"{assessment.status.name}: {assessment.message}",
        "hardware_id": hardware_id,
        "values": [{"key": key, "value": text(value)} for key, value in assessment.flat().items()],
    }
