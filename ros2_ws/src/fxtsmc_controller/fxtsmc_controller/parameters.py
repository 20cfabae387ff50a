"""The controller node's ROS parameters, declared once (generate_parameter_library style).

PARAMETERS is the single table, of fxtsmc_node.parameter_table's rows (`ParameterSpec`,
`descriptor`: the mechanism the plant and trajectory nodes share);
`gains_from_parameters`, `torque_limit_from_parameter` and the other `*_from_parameter(s)` are the
pure checks the node runs at start-up and in its on-set callback (tested without ROS): each returns
the checked value or raises ParameterError naming the parameter and the rule. Gains are validated by `Gains` itself (GainError
names the gain and the rule), so the table does not repeat those rules.

Ranges are stated in each descriptor and enforced by the checks below (rclpy itself
range-checks only DOUBLE parameters, and without naming the rule). `law_from_parameters`
checks the law and its sampling (`laws.LAW_NAMES`, `sampled_law.Switching`).
Every row uses dynamic typing so that a wrong type is refused by our callback with a reason
naming the parameter (rclpy's own type check does not name it), and an integer list such as
[250, 100, 35] is accepted as floats.
"""

from __future__ import annotations

import array
import dataclasses
import math

import numpy as np

from fxtsmc_controller.gains import PAPER_GAINS, GainError, Gains
from fxtsmc_controller.laws import LAW_NAMES, PAPER_LAW
from fxtsmc_controller.protective_stop import (BRAKE_PERIODS, HOLDS, STOP_ERROR_FACTOR, STOP_ERROR_FLOOR_RAD,
                                               STOP_K_FACTOR, StopLimits)
from fxtsmc_controller.sampled_law import (ARM3_INERTIA_BOUND, ARM3_INTEGRAL_GAIN, DEFAULT_BOUNDARY_WIDTH,
                                           INTEGRAL_VARIANT, SWITCHING_VARIANTS, Switching)
from fxtsmc_controller.velocity_estimate import DEFAULT_VELOCITY_FILTER_HZ, VELOCITY_SOURCES, velocity_choice
from fxtsmc_node.parameter_table import ParameterError, ParameterSpec, check_values
from fxtsmc_robots.robots import controller_parameters

# Defaults without a params file: arm3's (fxtsmc_robots: its URDF effort limits, joint names).
_ARM3 = controller_parameters("arm3")
ARM3_TORQUE_LIMIT = tuple(_ARM3["torque_limit"])
ARM3_JOINTS = tuple(_ARM3["joints"])


PARAMETERS = (
    ParameterSpec("joints", "string_array", ARM3_JOINTS, "", None,
                  "controlled joints, in command order (one entry of every gain per joint)", True),
    ParameterSpec("lambda_diag", "double_array", PAPER_GAINS["lambda_diag"], "1/s", (0.0, math.inf),
                  "diagonal of Λ in the surface (7), s = ė + Λe + K_e τ_e"),
    ParameterSpec("k_e", "double_array", PAPER_GAINS["k_e"], "1/s", (0.0, math.inf),
                  "diagonal of K_e in the surface (7)"),
    ParameterSpec("lambda_e", "double_array", PAPER_GAINS["lambda_e"], "", (0.0, math.inf),
                  "λ_e of τ_e (5); condition (6) wants > 1.5/tanh(1) ≈ 1.969"),
    ParameterSpec("lambda_s", "double_array", PAPER_GAINS["lambda_s"], "", (0.0, math.inf),
                  "λ_s of τ_s (9); condition (10) wants > 1/tanh(1) ≈ 1.313"),
    ParameterSpec("k_s", "double_array", PAPER_GAINS["k_s"], "N·m", (0.0, math.inf),
                  "diagonal of K_s in the law (8)"),
    ParameterSpec("k_v", "double_array", PAPER_GAINS["k_v"], "N·m·s³/rad³", (0.0, math.inf),
                  "diagonal of K_v in the law (8), multiplies ‖s‖² s"),
    ParameterSpec("k_poly", "double_array", PAPER_GAINS["k_poly"], "N·m per monomial", (0.0, math.inf),
                  "c0..c7 of k(t) = c0 + c1‖e‖ + c2‖e‖² + c3‖ė‖ + c4‖ė‖‖e‖ + c5‖ė‖‖e‖² "
                  "+ c6‖ė‖‖e‖³ + c7‖ė‖‖e‖⁴ (structure of b(t), eq. 15)"),
    ParameterSpec("torque_limit", "double_array", ARM3_TORQUE_LIMIT, "N·m", (0.0, math.inf),
                  "symmetric saturation of τ, one entry > 0 per joint (the actuators' limits)"),
    ParameterSpec("law", "string", PAPER_LAW, "", None,
                  f"the control law: {' | '.join(LAW_NAMES)} (the comparison laws use the exact model)"),
    ParameterSpec("switching", "string", "explicit", "", None,
                  f"sampling of the switching term of (8): {' | '.join(SWITCHING_VARIANTS)}"),
    ParameterSpec("control_period_s", "double", 1e-3, "s", (0.0, math.inf),
                  "the control period h the implicit variant solves its step over (1 / control rate)",
                  exclusive_low=True),
    ParameterSpec("boundary_width", "double", DEFAULT_BOUNDARY_WIDTH, "rad/s", (0.0, math.inf),
                  "φ of the boundary_layer variant: sign(s) becomes sat(s/φ)", exclusive_low=True),
    ParameterSpec("inertia_bound", "double_array", ARM3_INERTIA_BOUND, "kg·m²", (0.0, math.inf),
                  "m̂ per joint of the implicit variant, a conservative inertia bound: every "
                  "eigenvalue of H(q)⁻¹ diag(m̂) below 2 wherever the arm goes"),
    ParameterSpec("integral_gain", "double_array", ARM3_INTEGRAL_GAIN, "", (0.0, 1.0),
                  "α per joint of the implicit_integral variant, in [0, 1): the weight of one period's s in "
                  "its integral (integral time h/α); docs/integral.md derives it from the range of "
                  "H(q)⁻¹ diag(m̂)"),
    ParameterSpec("velocity_source", "string", VELOCITY_SOURCES[0], "", None,
                  "the q̇ the law uses: measured (the joint state's velocity) or filtered_difference (estimated "
                  "from the positions, velocity_estimate; for an encoder without a velocity)", True,
                  VELOCITY_SOURCES),
    ParameterSpec("velocity_filter_hz", "double", DEFAULT_VELOCITY_FILTER_HZ, "Hz", (0.0, math.inf),
                  "cutoff f_c of filtered_difference's first-order low-pass; below 1/(2 control_period_s)",
                  True, exclusive_low=True),
    # the protective stop (protective_stop.py) and the status's tracking warnings (error_window.py)
    ParameterSpec("stop_error_rad", "double_array", StopLimits().error_rad, "rad", (0.0, math.inf),
                  "protective stop: the bound on |e_i|, one value (every joint) or one per joint; 0: "
                  f"{STOP_ERROR_FACTOR:g} × max|e| of the first state answered since armed (a run's e(0)), "
                  f"at least {STOP_ERROR_FLOOR_RAD:g} rad; inf: none"),
    ParameterSpec("stop_k_max", "double", StopLimits().k_max, "N·m", (0.0, math.inf),
                  f"protective stop: the bound on k(t); 0: {STOP_K_FACTOR:g} × the largest finite torque_limit"),
    ParameterSpec("stop_torque_rate", "double_array", StopLimits().torque_rate, "N·m/s", (0.0, math.inf),
                  "protective stop: the bound on |dτ_i/dt| between the states answered, one value (every joint) "
                  "or one per joint; inf: none", exclusive_low=True),
    ParameterSpec("stop_hold", "string", StopLimits().hold, "", None,
                  f"what a tripped stop commands: brake (τ = −D q̇, D = inertia_bound / ({BRAKE_PERIODS:g} "
                  "control_period_s), saturated) or torque_off (zero)", False, HOLDS),
    ParameterSpec("warn_rms_e_rad", "double", 0.05, "rad", (0.0, math.inf),
                  "the status is WARN while the RMS of e over the last second (any joint) is above this",
                  exclusive_low=True),
    ParameterSpec("warn_rms_rise", "double", 10.0, "", (1.0, math.inf),
                  "the status is WARN while that RMS is more than this many times the one a second before "
                  "(from 1e-3 rad up)", exclusive_low=True),
    ParameterSpec("warn_error_fraction", "double", 0.2, "", (0.0, 1.0),
                  "the status is WARN while some |e_i| of the last second came past this fraction of its "
                  "stop_error_rad bound", exclusive_low=True),
)
# The parameters that choose the law and its sampling, checked by `law_from_parameters`.
LAW_PARAMETERS = ("law", "switching", "control_period_s", "boundary_width", "inertia_bound", "integral_gain")
STOP_PARAMETERS = ("stop_error_rad", "stop_k_max", "stop_torque_rate", "stop_hold")
WARN_PARAMETERS = ("warn_rms_e_rad", "warn_rms_rise", "warn_error_fraction")
SPECS = {spec.name: spec for spec in PARAMETERS}
GAIN_NAMES = tuple(f.name for f in dataclasses.fields(Gains))


def _real_list(name: str, value) -> list[float]:
    """A ROS parameter value as a list of floats; ParameterError naming the parameter otherwise."""
    if isinstance(value, (str, bytes, bool)) or not isinstance(value, (list, tuple, array.array, np.ndarray)):
        raise ParameterError(f"{name}: must be a list of real numbers (double array), got {value!r}")
    if any(isinstance(v, (str, bytes, bool)) for v in value):
        raise ParameterError(f"{name}: must be a list of real numbers (double array), got {list(value)!r}")
    return [float(v) for v in value]


def gains_from_parameters(current: Gains, changes: dict) -> Gains:
    """`current` with the gain parameters in `changes` ({name: value}) applied, as a new
    validated Gains; ParameterError naming the gain and the rule otherwise. Names that are not
    gains are ignored. The number of joints cannot change (`joints` is read-only)."""
    values = {name: _real_list(name, value) for name, value in changes.items() if name in GAIN_NAMES}
    try:
        gains = current.replace(**values)
    except GainError as error:
        raise ParameterError(str(error)) from None
    if gains.n_joints != current.n_joints:
        raise ParameterError(f"{', '.join(values)}: needs one entry per joint ({current.n_joints}, as `joints`), "
                             f"got {gains.n_joints}")
    return gains


def torque_limit_from_parameter(value, n_joints: int) -> np.ndarray:
    """The torque limit (n,) N·m, every entry > 0; ParameterError otherwise."""
    limit = np.array(_real_list("torque_limit", value))
    if limit.size != n_joints:
        raise ParameterError(f"torque_limit: needs one entry per joint ({n_joints}), got {limit.size}")
    if not np.all(limit > 0.0):  # NaN fails this too
        raise ParameterError(f"torque_limit: every entry must be > 0 N·m (inf for none), got {limit.tolist()}")
    return limit


def law_from_parameters(current: tuple[str, Switching], changes: dict, n_joints: int) -> tuple[str, Switching]:
    """`current` (law name, Switching) with the law parameters in `changes` applied, checked;
    ParameterError naming the parameter otherwise. Other names are ignored. The inertia bound needs
    one entry per joint only for the implicit variant, the one that uses it."""
    law, switching = current
    if "law" in changes:
        law = changes["law"]
        if law not in LAW_NAMES:
            raise ParameterError(f"law: must be one of {', '.join(LAW_NAMES)}, got {law!r}")
    fields = {"variant": switching.variant, "period_s": switching.period_s,
              "boundary_width": switching.boundary_width, "inertia_bound": tuple(switching.inertia_bound),
              "integral_gain": tuple(switching.integral_gain)}
    for name, field in (("switching", "variant"), ("control_period_s", "period_s"), ("boundary_width", "boundary_width")):
        if name in changes:
            value = changes[name]
            if name != "switching":
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ParameterError(f"{name}: must be a real number, got {value!r}")
                value = float(value)
            elif value not in SWITCHING_VARIANTS:
                raise ParameterError(f"switching: must be one of {', '.join(SWITCHING_VARIANTS)}, got {value!r}")
            fields[field] = value
    for name in ("inertia_bound", "integral_gain"):
        if name in changes:
            fields[name] = tuple(_real_list(name, changes[name]))
    uses = {"inertia_bound": ("implicit", INTEGRAL_VARIANT), "integral_gain": (INTEGRAL_VARIANT,)}
    for name, variants in uses.items():  # one entry per joint where the variant uses it
        if fields["variant"] in variants and len(fields[name]) != n_joints:
            raise ParameterError(f"{name}: needs one entry per joint ({n_joints}), got {len(fields[name])}")
    try:
        return law, Switching(**fields)
    except ValueError as error:
        message = str(error)
        for field, name in (("variant:", "switching:"), ("period_s:", "control_period_s:")):
            message = message.replace(field, name, 1) if message.startswith(field) else message
        raise ParameterError(message) from None


def velocity_from_parameters(values: dict, control_period_s: float) -> tuple[str, float]:
    """(velocity_source, velocity_filter_hz) of the node's values, each checked by its row and the
    cutoff against the control period's Nyquist frequency (velocity_estimate.velocity_choice);
    ParameterError naming the parameter otherwise."""
    checked = check_values([SPECS["velocity_source"], SPECS["velocity_filter_hz"]], values)
    try:
        return velocity_choice(checked["velocity_source"], checked["velocity_filter_hz"], control_period_s)
    except ValueError as error:
        raise ParameterError(str(error)) from None


def joints_from_parameter(value, n_joints: int) -> tuple[str, ...]:
    """The joint names, one per gain entry, distinct and non-empty; ParameterError otherwise."""
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
        raise ParameterError(f"joints: must be a list of non-empty names, got {value!r}")
    if len(set(value)) != len(value) or len(value) != n_joints:
        raise ParameterError(f"joints: needs {n_joints} distinct names (one per gain entry), got {list(value)}")
    return tuple(value)


def stop_limits_from_parameters(current: StopLimits, changes: dict, n_joints: int) -> StopLimits:
    """`current` with the stop parameters in `changes` applied, each checked by its row and a per-joint
    one to have one entry (every joint) or one per joint; ParameterError naming the parameter
    otherwise. Other names are ignored."""
    checked = check_values([SPECS[name] for name in STOP_PARAMETERS], changes)
    for name in ("stop_error_rad", "stop_torque_rate"):
        if name in checked and len(checked[name]) not in (1, n_joints):
            raise ParameterError(f"{name}: needs one entry (every joint) or one per joint ({n_joints}), "
                                 f"got {len(checked[name])}")
    fields = {"stop_error_rad": "error_rad", "stop_k_max": "k_max", "stop_torque_rate": "torque_rate",
              "stop_hold": "hold"}
    return dataclasses.replace(current, **{fields[name]: value for name, value in checked.items()})


def warn_from_parameters(current: dict, changes: dict) -> dict:
    """{warn_rms_e_rad, warn_rms_rise, warn_error_fraction}: `current` with those in `changes` checked by their rows
    and applied; ParameterError naming the parameter otherwise."""
    return {**current, **check_values([SPECS[name] for name in WARN_PARAMETERS], changes)}


@dataclasses.dataclass(frozen=True, eq=False)
class ControllerConfiguration:
    """Every parameter of the node's table, checked together: what the node starts with."""

    joints: tuple[str, ...]
    gains: Gains
    torque_limit: np.ndarray
    law: tuple[str, Switching]  # (law name, its sampling)
    stop_limits: StopLimits
    warn: dict  # {warn_rms_e_rad, warn_rms_rise, warn_error_fraction}
    velocity: tuple[str, float]  # (velocity_source, velocity_filter_hz)


def configuration_from_parameters(values: dict) -> ControllerConfiguration:
    """The node's values ({name: value} of every row) checked, each by its own function above:
    the gains first (their length is the number of joints), then what is per joint, the law,
    the stop, the status and the velocity source against the law's control period. ParameterError
    with the first reason, naming the parameter."""
    n_joints = len(values["joints"]) if isinstance(values["joints"], (list, tuple)) else 1
    gains = gains_from_parameters(Gains.uniform(max(n_joints, 1)), values)
    law = law_from_parameters((values["law"], Switching()), {n: values[n] for n in LAW_PARAMETERS}, gains.n_joints)
    return ControllerConfiguration(
        joints=joints_from_parameter(values["joints"], gains.n_joints), gains=gains,
        torque_limit=torque_limit_from_parameter(values["torque_limit"], gains.n_joints), law=law,
        stop_limits=stop_limits_from_parameters(StopLimits(), {n: values[n] for n in STOP_PARAMETERS},
                                                gains.n_joints),
        warn=warn_from_parameters({}, {n: values[n] for n in WARN_PARAMETERS}),
        velocity=velocity_from_parameters(values, law[1].period_s))  # its cutoff against the control period
