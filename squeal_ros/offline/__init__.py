"""Offline work on recordings, without ROS.

* :mod:`.replay`: ``squeal-ros replay``, bags through the live monitor, results as files.
* :mod:`.validation`: predicted against observed squeal (matching rules, metrics).
* :mod:`.curve_run`: kinematics of a synthetic curve run (sample bags).

Submodules are imported on use, so that importing one does not load the others.
"""
