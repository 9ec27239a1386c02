"""Exceptions raised by :mod:`squeal_ros.bag`.  Every message is a single line."""

from __future__ import annotations


class BagError(Exception):
    """Base class for every bag reading/writing problem (not-MCAP files raise this directly)."""


class BagNotMcapError(BagError):
    """A file that does not start with the MCAP magic: given as a bag, bad usage; inside a
    rosbag2 directory, :func:`~squeal_ros.bag.open_bag` reports the bag as damaged instead."""


class BagNotFoundError(BagError, FileNotFoundError):
    """The bag path does not exist or a rosbag2 directory holds no .mcap file."""


class BagTopicError(BagError):
    """A selection names a topic the bag lacks, or a topic whose type does not fit."""


class BagEmptyError(BagError):
    """The bag is structurally sound but holds no messages."""


class BagCorruptError(BagError):
    """The bag is damaged.  Raised *after* every sample readable before the damage was yielded.

    ``offset`` is the byte offset of the damage in ``path`` when known, else ``None``.
    """

    def __init__(self, message: str, path: str | None = None, offset: int | None = None):
        super().__init__(message)
        self.path = path
        self.offset = offset
