"""squeal_ros: an ament_python package that is also an ordinary pip package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "squeal_ros"
# ROS 2 Jazzy's rclpy and messages are on PyPI as wheels for CPython 3.10-3.13 on x86_64 Linux
# only; elsewhere the extra installs nothing (source /opt/ros/jazzy instead: its PYTHONPATH comes
# first anyway).
ROS_WHEELS = (
    'platform_system == "Linux" and platform_machine == "x86_64"'
    ' and platform_python_implementation == "CPython"'
    ' and python_version >= "3.10" and python_version < "3.14"'
)

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Physics-based railway curve squeal prediction for ROS 2 and offline recordings",
    long_description=open("README.md", encoding="utf-8").read(),
    long_description_content_type="text/markdown",
    license="Apache-2.0",
    python_requires=">=3.10",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (
            f"share/{PACKAGE}/config/wheels",
            glob("config/wheels/*.yaml") + glob("config/wheels/*.csv"),
        ),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=[
        "numpy>=1.26",
        "scipy>=1.11",
        "PyYAML>=6.0",
        "zstandard>=0.21",
        "lz4>=4.0",
        "setuptools",
    ],
    extras_require={
        "plot": ["matplotlib>=3.6"],
        "fleet": ["dask[distributed]>=2024.1"],
        "parquet": ["pyarrow>=14,<26"],  # 26 refuses numpy 1.26 (ROS 2 Jazzy's)
        "fem": ["scikit-fem>=10", "gmsh>=4.11"],
        "ros": [
            f"ros-jazzy-rclpy[fastrtps]; {ROS_WHEELS}",
            f"ros-jazzy-common-interfaces; {ROS_WHEELS}",
        ],
        "test": [
            "pytest>=7",
            "ruff==0.17.7",  # pinned: its formatting is checked in CI
            "hypothesis>=6.80",
            "pytest-timeout>=2.1",
            "mcap>=1.1",
            "mcap-ros2-support>=0.5",
            "matplotlib>=3.6",
            "colcon-common-extensions>=0.3",
            "dask[distributed]>=2024.1",
            "pyarrow>=14,<26",
            "scikit-fem>=10",
            "gmsh>=4.11",
        ],
    },
    zip_safe=True,
    entry_points={
        "console_scripts": [
            "squeal-ros = squeal_ros.cli:main",
            "squeal_monitor = squeal_ros.node_main:main",
        ],
    },
)
