"""The one configuration: parameter declarations, the shipped YAML and validation."""
import math

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from squeal_ros import parameters as params


def test_shipped_yaml_holds_exactly_the_defaults():
    assert params.load_params_file("config/squeal_monitor.yaml") == params.defaults()


def test_every_parameter_says_its_unit_or_meaning():
    for spec in params.PARAMETERS:
        assert spec.description and spec.name == spec.name.strip()
        if isinstance(spec.default, float) and spec.name.endswith(("_m", "_n", "_pa", "_s", "_hz")):
            assert spec.minimum is not None


def test_defaults_are_valid():
    for name, value in params.defaults().items():
        assert params.validate(name, value) == value
    params.check_consistency(params.defaults())


@pytest.mark.parametrize(
    "name,value,message",
    [
        ("friction.mu_s", 2.0, r"friction.mu_s = 2.0 must be within \[0.05, 1\]"),
        ("friction.gamma_s_per_m", 0.1, "within"),
        ("friction.mu_s", float("nan"), "finite"),
        ("risk.samples", 2.5, "whole number"),
        ("risk.mu_s_range", [0.5, 0.3], "low must not exceed high"),
        ("analysis.method", "exact", "one of 'coupled', 'approximate'"),
        ("wheel_id", 3, "must be a string"),
        ("no.such", 1.0, "unknown parameter 'no.such'"),
    ],
)
def test_invalid_values_name_the_parameter_and_range(name, value, message):
    with pytest.raises(params.ParameterError, match=message):
        params.validate(name, value)


def test_params_file_sections_and_errors(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"friction": {"mu_s": 0.3}}},
                                    "squeal_monitor": {"ros__parameters": {"friction": {"mu_s": 0.35}}}}))
    assert params.load_params_file(path)["friction.mu_s"] == 0.35
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"friction": {"mu": 0.3}}}}))
    with pytest.raises(params.ParameterError, match="unknown parameter 'friction.mu'"):
        params.load_params_file(path)
    path.write_text("just text")
    with pytest.raises(params.ParameterError, match="must map node names"):
        params.load_params_file(path)
    with pytest.raises(params.ParameterError, match="cannot read"):
        params.load_params_file(tmp_path / "missing.yaml")
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"status": {"warn_on": 0.1, "warn_off": 0.15}}}}))
    with pytest.raises(params.ParameterError, match="warn_off must not exceed"):
        params.load_params_file(path)


def test_creep_coefficient_model_reproduces_the_geometry():
    values = params.defaults()
    geometric = params.contact_law(values)
    direct = params.contact_law(dict(values, **{"contact.model": "creep_coefficient"}))
    assert direct.creep_coefficient(30e3) == pytest.approx(geometric.creep_coefficient(30e3), rel=1e-9)


_numeric = [s for s in params.PARAMETERS if s.kind in (int, float)]


@settings(max_examples=500, deadline=None)
@given(st.sampled_from(_numeric), st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                                             st.text(max_size=3), st.none(), st.booleans()))
def test_validation_accepts_exactly_the_declared_range(spec, value):
    try:
        accepted = params.validate(spec.name, value)
    except params.ParameterError as error:
        assert spec.name in str(error) and "\n" not in str(error)
    else:
        assert not isinstance(value, (str, bool)) and value is not None
        assert spec.minimum <= accepted <= spec.maximum
        assert math.isfinite(accepted) or math.isinf(spec.maximum) or math.isinf(spec.minimum)


def test_shipped_yaml_is_the_rendered_declarations():
    with open("config/squeal_monitor.yaml") as handle:
        assert handle.read() == params.render_params_yaml()


def test_rendered_yaml_round_trips_non_default_values(tmp_path):
    values = dict(params.defaults(), **{"friction.mu_s": 0.35, "wheel_id": 'axle "1" left', "risk.mu_s_range": [0.31, 0.45]})
    path = tmp_path / "p.yaml"
    path.write_text(params.render_params_yaml(values))
    assert params.load_params_file(path) == values
