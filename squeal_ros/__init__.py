"""squeal_ros: physics-based railway curve squeal prediction (Chiello et al. 2006, Part 3).

Subpackages: ``model`` (pure physics, no I/O), ``monitor`` (streaming assessment),
``bag`` (MCAP recordings), ``offline`` (replay, sample bags, fleet); edges: ``node``
(rclpy) and ``cli``. Importing this package never imports rclpy.
"""

__version__ = "0.1.0"
