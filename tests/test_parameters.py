"""The controller's parameter table and its pure checks (no ROS graph)."""

import array
import math

import numpy as np
import pytest
from helpers.numbers import refusal
from rcl_interfaces.msg import ParameterType

from fxtsmc_controller.gains import PAPER_GAINS, Gains
from fxtsmc_controller.parameters import (
    GAIN_NAMES, PARAMETERS, SPECS, gains_from_parameters, joints_from_parameter, torque_limit_from_parameter,
)
from fxtsmc_node.parameter_table import descriptor


def test_the_table_declares_every_gain_once_with_the_paper_defaults():
    names = [spec.name for spec in PARAMETERS]
    assert len(names) == len(set(names))
    assert set(GAIN_NAMES) <= set(names) and {"joints", "torque_limit"} <= set(names)
    for name in GAIN_NAMES:
        assert SPECS[name].default == PAPER_GAINS[name]  # section 4 of the paper
        assert all(isinstance(v, float) for v in SPECS[name].default)
    assert gains_from_parameters(Gains(), {s.name: s.default for s in PARAMETERS}) == Gains()


def test_descriptors_come_from_the_table():
    joints = descriptor(SPECS["joints"])
    assert joints.read_only and joints.type == ParameterType.PARAMETER_STRING_ARRAY
    k_s = descriptor(SPECS["k_s"])
    assert not k_s.read_only and k_s.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert "(8)" in k_s.description and "N·m" in k_s.additional_constraints
    assert "[0, inf]" in k_s.additional_constraints


def test_a_valid_change_gives_new_gains_and_leaves_the_old_untouched():
    current = Gains()
    new = gains_from_parameters(current, {"k_s": array.array("d", [300.0, 100.0, 35.0])})
    assert isinstance(new, Gains) and new.k_s.tolist() == [300.0, 100.0, 35.0]
    assert current.k_s.tolist() == list(PAPER_GAINS["k_s"])
    # An integer list (`ros2 param set ... "[300, 100, 35]"`) reads as floats.
    assert gains_from_parameters(current, {"k_s": array.array("q", [300, 100, 35])}).k_s.dtype == float
    # Names that are not gains are not this function's business.
    assert gains_from_parameters(current, {"use_sim_time": True}) == current


@pytest.mark.parametrize(
    "value, rule",
    [
        ([math.nan, 100.0, 35.0], "finite"),
        ([300.0, 100.0], "one entry per joint"),
        ([-1.0, 100.0, 35.0], ">= 0"),
        ("300", "list of real numbers"),
        (300.0, "list of real numbers"),
        ([True, False, True], "list of real numbers"),
    ],
)
def test_bad_changes_are_refused_naming_the_gain_and_rule(value, rule):
    error = refusal(gains_from_parameters, Gains(), {"k_s": value})
    assert error.startswith("k_s:") and rule in error


def test_the_number_of_joints_cannot_change():
    changes = {name: [1.0, 1.0] for name in GAIN_NAMES if name != "k_poly"}
    assert "one entry per joint (3" in refusal(gains_from_parameters, Gains(), changes)


def test_torque_limit_and_joints_checks():
    assert torque_limit_from_parameter([1000.0, 800.0, math.inf], 3).tolist() == [1000.0, 800.0, math.inf]
    assert "one entry per joint" in refusal(torque_limit_from_parameter, [1.0], 3)
    assert "> 0" in refusal(torque_limit_from_parameter, [0.0, 1.0, 1.0], 3)
    assert "> 0" in refusal(torque_limit_from_parameter, [math.nan, 1.0, 1.0], 3)
    assert joints_from_parameter(["a", "b", "c"], 3) == ("a", "b", "c")
    assert "distinct" in refusal(joints_from_parameter, ["a", "a", "c"], 3)
    assert isinstance(torque_limit_from_parameter(np.ones(3), 3), np.ndarray)


def test_config_paper_yaml_holds_the_table_defaults():
    """config/paper.yaml (for --params-file) says what the table says: the paper's section 4."""
    import pathlib

    import yaml

    path = pathlib.Path(__file__).resolve().parents[1] / "config" / "paper.yaml"
    parameters = yaml.safe_load(path.read_text())["fxtsmc_controller"]["ros__parameters"]
    assert set(parameters) == set(SPECS) - {"torque_limit"}  # left out: the URDF's effort limits
    for name, value in parameters.items():
        assert (tuple(value) if isinstance(value, list) else value) == SPECS[name].default, name
        if SPECS[name].type in ("double_array", "double"):
            assert all(isinstance(v, float) for v in (value if isinstance(value, list) else [value])), name


def test_law_parameters_are_checked_with_the_reason():
    from fxtsmc_controller.parameters import law_from_parameters
    from fxtsmc_controller.sampled_law import Switching

    current = ("fxtsmc", Switching())
    law, switching = law_from_parameters(current, {"law": "ntsm", "switching": "implicit",
                                                   "control_period_s": 2e-4, "inertia_bound": [1, 2, 3]}, 3)
    assert law == "ntsm" and switching.variant == "implicit" and switching.period_s == 2e-4
    assert switching.inertia_bound.tolist() == [1.0, 2.0, 3.0]
    for changes, reason in (({"law": "pid"}, "law: must be one of fxtsmc, computed_torque"),
                            ({"switching": 1.0}, "switching: must be one of"),
                            ({"control_period_s": 0.0}, "control_period_s: must be a finite number > 0"),
                            ({"control_period_s": True}, "control_period_s: must be a real number"),
                            ({"boundary_width": math.nan}, "boundary_width: must be a finite number > 0"),
                            ({"inertia_bound": "1"}, "inertia_bound: must be a list of real numbers"),
                            ({"switching": "implicit", "inertia_bound": [1.0]}, "inertia_bound: needs one entry")):
        assert refusal(law_from_parameters, current, changes, 3).startswith(reason), changes
    # The bound's length matters only to the variant that uses it.
    assert law_from_parameters(current, {"inertia_bound": [1.0]}, 3)[1].inertia_bound.tolist() == [1.0]
