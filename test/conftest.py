"""Shared fixtures: the paper's reference wheel and contact."""
import pytest

from squeal_ros.model.contact import ContactGeometry, ContactLaw
from squeal_ros.wheel_file import load_wheel


@pytest.fixture(scope="session")
def wheel():
    return load_wheel("metro_0p85.yaml")


@pytest.fixture(scope="session")
def contact():
    return ContactLaw.from_geometry(ContactGeometry())
