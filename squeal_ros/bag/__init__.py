"""Bag I/O for squeal_ros: read numeric samples from ROS 2 MCAP bags, write MCAP result bags.

Pure Python + numpy (no rclpy).  :func:`iter_messages` yields every Message record as stored;
:func:`iter_samples`/:func:`iter_sample_batches` decode numeric fields in bulk.  See
:mod:`.reader`, :mod:`.writer`, :mod:`.messages` and :mod:`.container` (the MCAP parsing
both share).
"""

from .errors import BagCorruptError, BagEmptyError, BagError, BagNotFoundError, BagTopicError
from .messages import (
    SUPPORTED_INPUT_TYPES,
    SUPPORTED_OUTPUT_TYPES,
    numeric_field_paths,
    validate_field_path,
)
from .reader import (
    NO_STAMP,
    BagInfo,
    Message,
    Sample,
    SampleBatch,
    TopicInfo,
    iter_messages,
    iter_sample_batches,
    iter_samples,
    open_bag,
)
from .writer import ResultsWriter, Rosbag2Writer

__all__ = [
    "BagCorruptError",
    "BagEmptyError",
    "BagError",
    "BagInfo",
    "BagNotFoundError",
    "BagTopicError",
    "Message",
    "NO_STAMP",
    "ResultsWriter",
    "Rosbag2Writer",
    "SUPPORTED_INPUT_TYPES",
    "SUPPORTED_OUTPUT_TYPES",
    "Sample",
    "SampleBatch",
    "TopicInfo",
    "iter_messages",
    "iter_sample_batches",
    "iter_samples",
    "numeric_field_paths",
    "open_bag",
    "validate_field_path",
]
