"""What the ``squeal_monitor`` node publishes for an assessment, as plain values (no ROS).

The node turns these into messages; the offline replay writes the same values, so the
rules of what is published when live in one place.
"""
from __future__ import annotations

from typing import Any

from .monitor import Assessment
from .status import Status

__all__ = ["OUTPUT_TYPES", "diagnostic_message", "diagnostic_values", "outputs", "text"]

# Output topics, relative to the node's namespace, and their message types.
OUTPUT_TYPES = {
    "squeal/risk": "std_msgs/msg/Float64",
    "squeal/predicted_mode": "std_msgs/msg/String",
    "squeal/predicted_frequency": "std_msgs/msg/Float64",
    "squeal/max_growth_rate": "std_msgs/msg/Float64",
    "squeal/critical_angle": "std_msgs/msg/Float64",
    "squeal/growth_rates": "std_msgs/msg/Float64MultiArray",
}


def outputs(assessment: Assessment) -> list[tuple[str, Any]]:
    """(topic, value) in publishing order for one assessment.

    risk (-) and predicted_mode ("" when stable) when there is a risk: never while STALE
    or outside the model, so the risk is never NaN; then, when the model ran,
    predicted_frequency (Hz, 0 when stable), max_growth_rate (dB/s), critical_angle (rad,
    only when there is one) and growth_rates (dB/s per mode, labelled by ``mode_names``).
    """
    a = assessment
    values = []
    if a.risk is not None:
        values += [("squeal/risk", a.risk), ("squeal/predicted_mode", a.predicted_mode or "")]
    if a.growth_rate_db_s is None:
        return values
    values += [("squeal/predicted_frequency", a.predicted_frequency_hz or 0.0), ("squeal/max_growth_rate", a.max_growth_rate_db_s)]
    if a.alpha_c_rad is not None:
        values.append(("squeal/critical_angle", a.alpha_c_rad))
    values.append(("squeal/growth_rates", list(a.growth_rate_db_s)))
    return values


def text(value) -> str:
    """A value as a diagnostic KeyValue holds it: "" for None, true/false, status names."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).lower()
    return value.name if isinstance(value, Status) else str(value)


def diagnostic_message(assessment: Assessment) -> str:
    """One line: status name and the assessment's message."""
    return f"{assessment.status.name}: {assessment.message}"


def diagnostic_values(assessment: Assessment) -> list[tuple[str, str]]:
    """(key, text) for every field of the assessment (see :meth:`Assessment.flat`)."""
    return [(key, text(value)) for key, value in assessment.flat().items()]
