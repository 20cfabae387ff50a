"""The sampled-data variants of the switching term (fxtsmc_controller.sampled_law), against
values derived by hand, at the extremes, and in the closed loop on PyBullet."""

import math

import numpy as np
import pytest
import scipy.linalg

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_controller.laws import LAW_NAMES, make_law
from fxtsmc_controller.sampled_law import (
    ARM3_INERTIA_BOUND, SWITCHING_VARIANTS, Switching, sampled_control_torque,
)

LIMIT = np.array([1000.0, 800.0, 500.0])
ZERO = np.zeros(3)


def test_explicit_is_the_printed_law_bit_for_bit():
    rng = np.random.default_rng(5)
    for _ in range(200):
        q, q_dot, q_d, q_dot_d = rng.normal(scale=rng.choice([1e-6, 1e-2, 1.0, 10.0]), size=(4, 3))
        expected = control_torque(q, q_dot, q_d, q_dot_d, Gains(), LIMIT)
        got = sampled_control_torque(q, q_dot, q_d, q_dot_d, Gains(), LIMIT, Switching("explicit"))
        assert all(np.array_equal(a, b) for a, b in zip(got, expected))


def _joint1_surface_only(e_dot1: float):
    """e = 0 and ė = (e_dot1, 0, 0): s = ė (τ_e(0) = 0), k = c0 + c3‖ė‖ = 1 + |e_dot1|,
    G_1 = (k + 200)|s|^{2 tanh s²}, τ_c,1 = −‖s‖² 150 s."""
    s = e_dot1
    k = 1.0 + abs(s)
    magnitude = (k + 200.0) * math.exp(2.0 * math.tanh(s * s) * math.log(abs(s)))
    return s, k, magnitude, -150.0 * s**3


def test_boundary_layer_by_hand():
    s, k, magnitude, tau_c = _joint1_surface_only(0.01)
    terms = sampled_control_torque(ZERO, [s, 0, 0], ZERO, ZERO, Gains(), LIMIT, Switching("boundary_layer"))
    assert terms.k == pytest.approx(k, rel=1e-15)
    assert terms.tau[0] == pytest.approx(tau_c - magnitude * (0.01 / 0.05), rel=1e-12)
    assert terms.tau[1] == terms.tau[2] == 0.0  # s_2 = s_3 = 0
    outside = sampled_control_torque(ZERO, [0.3, 0, 0], ZERO, ZERO, Gains(), LIMIT, Switching("boundary_layer"))
    assert np.array_equal(outside.tau, control_torque(ZERO, [0.3, 0, 0], ZERO, ZERO, Gains(), LIMIT).tau)


def test_implicit_by_hand():
    """Inside the layer the set-valued sign solves s_{k+1} = 0 under m̂: τ = −m̂ s / h exactly
    (the smooth part cancels); outside it (|m̂ s + h τ_c| ≥ h G), the explicit law."""
    m_hat, h = ARM3_INERTIA_BOUND[0], 1e-3
    s, _, magnitude, tau_c = _joint1_surface_only(0.01)
    assert abs(m_hat * s + h * tau_c) < h * magnitude  # inside: |ζ| < 1
    terms = sampled_control_torque(ZERO, [s, 0, 0], ZERO, ZERO, Gains(), LIMIT, Switching("implicit", period_s=h))
    assert terms.tau[0] == pytest.approx(-m_hat * s / h, rel=1e-12)
    assert terms.tau[1] == terms.tau[2] == 0.0
    big = [0.0, 0.0, 1.0]  # m̂_3 s_3 + h τ_c,3 = 0.504 − 0.01 > h G_3 = 0.001 (k + 35)
    outside = sampled_control_torque(ZERO, big, ZERO, ZERO, Gains(), LIMIT, Switching("implicit", period_s=h))
    assert np.allclose(outside.tau, control_torque(ZERO, big, ZERO, ZERO, Gains(), LIMIT).tau, rtol=1e-14)


@pytest.mark.parametrize("variant", SWITCHING_VARIANTS)
def test_no_variant_gives_nan_or_exceeds_the_limits(variant):
    rng = np.random.default_rng(11)
    law = make_law("fxtsmc", gains=Gains(), torque_limit=LIMIT, switching=Switching(variant, period_s=1e-4))
    for scale in (0.0, 1e-300, 1e-12, 1e-3, 1.0, 1e3, 1e100, 1e300):
        for _ in range(20):  # one law throughout: implicit_integral's integral sees every sample
            q, q_dot = rng.normal(size=(2, 3)) * scale
            terms = law(q, q_dot, (ZERO, ZERO, ZERO))
            assert np.all(np.isfinite(terms.tau)) and np.all(np.abs(terms.tau) <= LIMIT), (scale, terms.tau)


def test_bad_switching_and_inputs_are_refused_with_the_reason():
    for kwargs, message in ((dict(variant="smooth"), "variant: must be one of"),
                            (dict(period_s=0.0), "period_s: must be"),
                            (dict(boundary_width=math.inf), "boundary_width: must be"),
                            (dict(inertia_bound=(0.1, -1.0, 0.2)), "inertia_bound: every entry"),
                            (dict(inertia_bound=()), "inertia_bound: every entry"),
                            (dict(integral_gain=(0.1, 1.0, 0.2)), "integral_gain: every entry must be in"),
                            (dict(integral_gain=(math.nan,)), "integral_gain: every entry must be in")):
        with pytest.raises(ValueError, match=message):
            Switching(**kwargs)
    with pytest.raises(ValueError, match="inertia_bound: has 2 entries"):
        sampled_control_torque(ZERO, ZERO, ZERO, ZERO, Gains(), LIMIT, Switching("implicit", inertia_bound=(1, 1)))
    with pytest.raises(ValueError, match="q_dot: every entry must be finite"):
        sampled_control_torque(ZERO, [0, math.nan, 0], ZERO, ZERO, Gains(), LIMIT, Switching("implicit"))
    with pytest.raises(ValueError, match="torque_limit"):
        sampled_control_torque(ZERO, ZERO, ZERO, ZERO, Gains(), [1, 0, 1], Switching("implicit"))
    with pytest.raises(ValueError, match="law: unknown law 'pid'"):
        make_law("pid", gains=Gains(), torque_limit=LIMIT)
    with pytest.raises(ValueError, match="needs the robot's exact model"):
        make_law(LAW_NAMES[1], gains=Gains(), torque_limit=LIMIT)


def test_the_default_inertia_bound_is_conservative_for_arm3():
    """m̂_i ≤ min_q H_ii(q), and the implicit step's gain m̂/h on inertia H stays stable:
    every eigenvalue of H(q)⁻¹ diag(m̂) below 2 (1.45 at most), over 5000 configurations."""
    from fxtsmc_robots.arm3 import ARM3, Arm3Model

    model, rng = Arm3Model(ARM3), np.random.default_rng(2)
    bound = np.diag(ARM3_INERTIA_BOUND)
    worst = 0.0
    for q in rng.uniform(-np.pi, np.pi, size=(5000, 3)):
        H = model.mass_matrix(q)
        assert np.all(np.diag(bound) <= np.diag(H))
        worst = max(worst, scipy.linalg.eigh(bound, H, eigvals_only=True).max())
    assert worst < 2.0, worst


def test_implicit_removes_the_chattering_in_the_closed_loop():
    """paper68 at 1 kHz for 3 s: both converge; the implicit torque's total variation on
    [2, 3] s is a thousandth of the explicit one's."""
    from fxtsmc_studies.closed_loop import run_closed_loop
    from fxtsmc_sim.scenarios import get_scenario

    scenario = get_scenario("paper68")
    variation = {}
    for variant in ("explicit", "implicit"):
        law = make_law("fxtsmc", gains=Gains(), torque_limit=LIMIT, switching=Switching(variant, period_s=1e-3))
        tape = run_closed_loop(scenario=scenario, control_rate_hz=1000.0, physics_rate_hz=10000.0,
                               duration_s=3.0, controller=law)
        late = tape.t >= 2.0
        assert np.all(np.abs(tape.e[late]) < 1e-3) and np.all(np.isfinite(tape.tau))
        variation[variant] = np.abs(np.diff(tape.tau[late], axis=0)).sum(axis=0)
    assert np.all(variation["implicit"] * 1000 < variation["explicit"]), variation


def test_law_for_robot_finds_the_exact_model_or_says_which_robot_lacks_it():
    """laws.law_for_robot, used by the controller node, `fxtsmc simulate`/`compare` and the
    in-process loop: every law of the registry on arm3 (by its RobotSpec or its joints), the
    paper's law anywhere, and a clear refusal of a comparison law on a robot with no model."""
    from fxtsmc_controller.laws import law_for_robot
    from fxtsmc_robots.robots import ROBOTS

    arm3, iiwa7 = ROBOTS["arm3"], ROBOTS["iiwa7"]
    q, q_dot, ref = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.25]), (ZERO, ZERO, ZERO)
    for name in LAW_NAMES:
        by_spec, by_joints = law_for_robot(arm3, name), law_for_robot(arm3.joint_names, name)
        assert np.array_equal(by_spec(q, q_dot, ref).tau, by_joints(q, q_dot, ref).tau)
    assert np.array_equal(law_for_robot(arm3)(q, q_dot, ref).tau, control_torque(q, q_dot, ZERO, ZERO, Gains(), LIMIT).tau)
    assert law_for_robot(iiwa7)(np.zeros(7), np.zeros(7), (np.zeros(7),) * 3).tau.shape == (7,)
    for name in LAW_NAMES[1:]:
        with pytest.raises(ValueError, match=f"law: {name} needs the robot's exact model .* robot iiwa7 has none"):
            law_for_robot(iiwa7, name)
    with pytest.raises(ValueError, match=r"no robot with joints \['a', 'b'\]"):
        law_for_robot(("a", "b"))
    two = law_for_robot(("a", "b"), gains=Gains.uniform(2), torque_limit=[1.0, 1.0])
    assert two(np.ones(2), np.zeros(2), (np.zeros(2),) * 3).tau.tolist() == [-1.0, -1.0]
