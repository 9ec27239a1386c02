"""Squeal heard in microphone audio: tonal-prominence detection, streaming (numpy, scipy; no I/O,
no ROS).

:class:`~.detector.SquealDetector` takes PCM samples as they come (any chunking, with the time
of each chunk) and returns per analysis frame whether a prominent tone is present, its
frequency and level; :mod:`.frames` checks incoming audio frames and names what is wrong
with them; :class:`~.live.LiveListener` is the node's side (one call per message). The offline
replay and the node use the same classes.
"""

from .detector import (
    AcousticEpisode,
    DetectorSettings,
    FrameResults,
    SquealDetector,
    critical_bandwidth_hz,
    prominence_criterion_db,
)
from .frames import AudioCheck, check_frame
from .live import LiveListener

__all__ = [
    "AcousticEpisode",
    "AudioCheck",
    "DetectorSettings",
    "FrameResults",
    "LiveListener",
    "SquealDetector",
    "check_frame",
    "critical_bandwidth_hz",
    "prominence_criterion_db",
]
