"""Live squeal monitor without ROS: timestamped samples in, assessments out.

The ``squeal_monitor`` node and the offline replay both drive :class:`Monitor`, so
identical samples give identical assessments. See :mod:`squeal_ros.monitor.monitor`.
"""

from .monitor import Assessment, AssessmentColumns, Monitor, Sample
from .status import Status

__all__ = ["Assessment", "AssessmentColumns", "Monitor", "Sample", "Status"]
