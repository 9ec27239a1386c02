"""Wheel files: the shipped reference wheel and clear errors for malformed files."""

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from squeal_ros.model.stability import approximate_critical_damping
from squeal_ros.wheel_file import WheelFileError, load_wheel

TABLE3_OTHER_COLUMNS = {  # eta_c (%) at |gamma|N = 0.05*25 kN and 0.1*45 kN
    "0L0": (0.31, 1.12),
    "0L1": (0.92, 3.31),
    "0L2": (0.53, 1.91),
    "0L3": (0.21, 0.76),
    "0L4": (0.12, 0.43),
    "0L5": (0.08, 0.29),
    "0L6": (0.06, 0.21),
    "0L7": (0.04, 0.16),
}


def test_reference_wheel_reproduces_the_other_table3_columns(wheel):
    phi_y, _ = wheel.amplitudes(0.0)
    for column, weakening in enumerate((0.05 * 25e3, 0.1 * 45e3)):
        eta_c = 100 * approximate_critical_damping(wheel, -weakening, 1.0, phi_y)
        for i, name in enumerate(wheel.names):
            assert round(float(eta_c[i]), 2) == TABLE3_OTHER_COLUMNS[name][column], name


def test_reference_wheel_has_the_paper_damping_and_no_vertical_amplitudes(wheel):
    assert list(wheel.damping) == [1e-2, 1e-2] + [1e-4] * 6
    assert np.all(wheel.phi_z == 0)


def write(tmp_path, document, name="wheel.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document) if not isinstance(document, str) else document)
    return str(path)


GOOD_MODE = {
    "name": "A",
    "natural_frequency_hz": 500.0,
    "damping": 1e-4,
    "phi_y": 0.1,
    "phi_z": 0.0,
}


def test_tabulated_amplitudes_are_interpolated(tmp_path):
    mode = dict(GOOD_MODE, phi_y=[0.1, 0.2], phi_z=[0.0, 0.04])
    basis = load_wheel(write(tmp_path, {"lateral_offsets_m": [-0.02, 0.02], "modes": [mode]}))
    phi_y, phi_z = basis.amplitudes(0.01)
    assert phi_y[0] == pytest.approx(0.175) and phi_z[0] == pytest.approx(0.03)
    with pytest.raises(ValueError, match=r"within \[-0.02, 0.02\]"):
        basis.amplitudes(0.03)


@pytest.mark.parametrize(
    "document,message",
    [
        ({"modes": []}, "non-empty 'modes'"),
        (
            {"modes": [dict(GOOD_MODE, natural_frequency_hz=-5)]},
            "mode A: natural_frequency_hz = -5 must be positive",
        ),
        ({"modes": [dict(GOOD_MODE, damping=5)]}, "mode A: damping = 5.0 must be within"),
        ({"modes": [dict(GOOD_MODE, phi_y=".nan")]}, "mode A: phi_y"),
        (
            {"modes": [{"name": "B", "damping": 0.0, "phi_y": 0.1}]},
            "mode B: missing natural_frequency_hz",
        ),
        ({"modes": [GOOD_MODE, GOOD_MODE]}, "mode A: name used twice"),
        ({"modes": [dict(GOOD_MODE, phi_x=1.0)]}, "unknown field 'phi_x'"),
        (
            {"lateral_offsets_m": [0.0, 0.01], "modes": [GOOD_MODE]},
            "phi_y must be a list of 2 values",
        ),
        ({"lateral_offsets_m": [0.01, 0.0], "modes": [GOOD_MODE]}, "strictly ascending"),
        ("modes: [unclosed", "not valid YAML"),
        (
            {"modes": [dict(GOOD_MODE, name="a\nb")]},
            r"mode #1: name 'a\\nb' must be non-empty printable text",
        ),
    ],
)
def test_malformed_files_name_file_mode_and_field(tmp_path, document, message):
    path = write(tmp_path, document)
    with pytest.raises(WheelFileError, match=message) as error:
        load_wheel(path)
    assert path in str(error.value) and "\n" not in str(error.value)


def test_missing_file_says_where_it_looked():
    with pytest.raises(FileNotFoundError, match="no such file"):
        load_wheel("no_such_wheel.yaml")


@settings(max_examples=200, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from(["name", "natural_frequency_hz", "damping", "phi_y", "phi_z", "extra"]),
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.text(max_size=5),
            st.none(),
            st.lists(st.floats(), max_size=3),
            st.booleans(),
        ),
    )
)
def test_random_modes_load_or_fail_cleanly(tmp_path_factory, mode):
    path = write(tmp_path_factory.mktemp("w"), {"modes": [mode]})
    try:
        basis = load_wheel(path)
    except WheelFileError as error:
        assert "\n" not in str(error)
    else:
        assert np.all(np.isfinite(basis.phi_y)) and np.all(basis.natural_frequency_hz > 0)
