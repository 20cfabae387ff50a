"""The analytic arm model (fxtsmc_robots.arm3) against its URDF and against PyBullet."""

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pytest

from fxtsmc_robots.arm3 import (ARM3, ARM3_JOINT_NAMES, ARM3_URDF_PATH, Arm3Model,
                              sample_property_bounds)

N_STATES = 60
# Both sides compute in double precision with different operation orders; observed
# differences are ~1e-15 relative, so 1e-9 only allows for round-off, not for model error.
REL_TOL_PYBULLET = 1e-9


@pytest.fixture(scope="module")
def model():
    return Arm3Model(ARM3)


def random_states(seed, n=N_STATES):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 3))
    q_dot = rng.uniform(-5.0, 5.0, (n, 3))
    q_ddot = rng.uniform(-50.0, 50.0, (n, 3))
    return q, q_dot, q_ddot


def rel_err(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b)


def test_pybullet_joint_names_order_and_limits(arm3_bullet):
    cid, body = arm3_bullet
    n = p.getNumJoints(body, physicsClientId=cid)
    infos = [p.getJointInfo(body, j, physicsClientId=cid) for j in range(n)]
    assert tuple(i[1].decode() for i in infos) == ARM3_JOINT_NAMES
    assert all(i[2] == p.JOINT_REVOLUTE for i in infos)
    # PyBullet parses the URDF decimal strings into doubles: exact.
    assert [i[10] for i in infos] == list(ARM3.effort_limits)
    assert [i[11] for i in infos] == list(ARM3.velocity_limits)
    assert all(i[8] > i[9] for i in infos)  # lower > upper: no position limits (continuous)


def test_mass_matrix_matches_pybullet(arm3_bullet, model):
    cid, body = arm3_bullet
    q, _, _ = random_states(1)
    errs = [rel_err(model.mass_matrix(qi), p.calculateMassMatrix(body, qi.tolist(), physicsClientId=cid))
            for qi in q]
    assert max(errs) <= REL_TOL_PYBULLET


def test_inverse_dynamics_matches_pybullet(arm3_bullet, model):
    cid, body = arm3_bullet
    D = model.damping_matrix()
    errs = []
    for qi, qdi, qddi in zip(*random_states(2)):
        tau_pb = p.calculateInverseDynamics(body, qi.tolist(), qdi.tolist(), qddi.tolist(),
                                            physicsClientId=cid)
        # PyBullet has no joint friction here, so compare H q_ddot + C q_dot + g.
        errs.append(rel_err(model.inverse_dynamics(qi, qdi, qddi) - D @ qdi, tau_pb))
    assert max(errs) <= REL_TOL_PYBULLET


def test_property2_skew_and_hdot_finite_difference(model):
    q, q_dot, _ = random_states(3)
    for qi, qdi in zip(q, q_dot):
        H_dot = model.mass_matrix_derivative(qi, qdi)
        S = H_dot - 2.0 * model.coriolis_matrix(qi, qdi)
        # Entries are O(10) and built from a few products: S + S^T is round-off, ~1e-15.
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-12 * max(1.0, np.linalg.norm(H_dot)))
        h = 1e-5
        fd = (model.mass_matrix(qi + h * qdi) - model.mass_matrix(qi - h * qdi)) / (2 * h)
        # Central difference: truncation ~h^2 |q_dot|^3 ||H'''|| ~ 1e-8, round-off ~eps ||H|| / h ~ 1e-10.
        np.testing.assert_allclose(H_dot, fd, atol=1e-7 * max(1.0, np.linalg.norm(H_dot)))


def test_coriolis_is_linear_in_its_second_argument(model):
    q, x, y = random_states(4, n=10)
    for qi, xi, yi in zip(q, x, y):
        # C(q, .) is linear (Christoffel form); the check is exact up to round-off.
        np.testing.assert_allclose(model.coriolis_matrix(qi, 2.0 * xi - 3.0 * yi),
                                   2.0 * model.coriolis_matrix(qi, xi) - 3.0 * model.coriolis_matrix(qi, yi),
                                   atol=1e-12 * 100)


def test_forward_dynamics_inverts_inverse_dynamics_and_batches(model):
    q, q_dot, q_ddot = random_states(5)
    tau = model.inverse_dynamics(q, q_dot, q_ddot)  # batch (N, 3)
    # Solving with cond(H) <= lambda_H / lambda_h ~ 54 loses at most ~2 digits of 1e-16.
    np.testing.assert_allclose(model.forward_dynamics(q, q_dot, tau), q_ddot, rtol=1e-9, atol=1e-9)
    for k in range(3):  # the batch equals the single-state evaluation (same arithmetic)
        np.testing.assert_allclose(tau[k], model.inverse_dynamics(q[k], q_dot[k], q_ddot[k]), rtol=1e-14)
    np.testing.assert_array_equal(model.damping_matrix(), np.diag(ARM3.damping))
    assert model.n_joints == 3
    np.testing.assert_array_equal(model.effort_limits, ARM3.effort_limits)
    np.testing.assert_array_equal(model.velocity_limits, ARM3.velocity_limits)


def _floats(text):
    return [float(v) for v in text.split()]


def test_urdf_equals_arm3():
    root = ET.parse(ARM3_URDF_PATH).getroot()
    links = {e.get("name"): e for e in root.findall("link")}
    joints = [e for e in root.findall("joint")]
    assert [j.get("name") for j in joints] == list(ARM3_JOINT_NAMES)
    l1, l2, l3 = ARM3.lengths
    lc1, lc2, lc3 = ARM3.com_offsets
    # Exact float equality: ARM3 and the URDF hold the same decimal literals.
    expected_joint_origin = [[0, 0, ARM3.base_height], [0, 0, l1], [l2, 0, 0]]
    expected_axis = [[0, 0, 1], [0, -1, 0], [0, -1, 0]]
    expected_com = [[0, 0, lc1], [lc2, 0, 0], [lc3, 0, 0]]
    for i, j in enumerate(joints):
        assert j.get("type") == "continuous"
        assert j.find("parent").get("link") == ("base_link" if i == 0 else f"link{i}")
        assert j.find("child").get("link") == f"link{i + 1}"
        assert _floats(j.find("origin").get("xyz")) == expected_joint_origin[i]
        assert _floats(j.find("origin").get("rpy")) == [0, 0, 0]
        assert _floats(j.find("axis").get("xyz")) == expected_axis[i]
        assert float(j.find("limit").get("effort")) == ARM3.effort_limits[i]
        assert float(j.find("limit").get("velocity")) == ARM3.velocity_limits[i]
        assert float(j.find("dynamics").get("damping")) == 0.0
        assert float(j.find("dynamics").get("friction")) == 0.0
        inertial = links[f"link{i + 1}"].find("inertial")
        assert float(inertial.find("mass").get("value")) == ARM3.masses[i]
        assert _floats(inertial.find("origin").get("xyz")) == expected_com[i]
        assert _floats(inertial.find("origin").get("rpy")) == [0, 0, 0]
        inertia = inertial.find("inertia")
        assert [float(inertia.get(k)) for k in ("ixx", "iyy", "izz")] == list(ARM3.inertias[i])
        assert [float(inertia.get(k)) for k in ("ixy", "ixz", "iyz")] == [0, 0, 0]


def test_inertias_are_those_of_the_drawn_uniform_solids():
    root = ET.parse(ARM3_URDF_PATH).getroot()
    for i, link in enumerate(root.findall("link")[1:]):
        m = ARM3.masses[i]
        geom = link.find("visual/geometry")
        if geom.find("cylinder") is not None:
            r, L = float(geom.find("cylinder").get("radius")), float(geom.find("cylinder").get("length"))
            expected = [m * (3 * r**2 + L**2) / 12, m * (3 * r**2 + L**2) / 12, m * r**2 / 2]
            assert L == ARM3.lengths[i] and L / 2 == ARM3.com_offsets[i]
        else:
            a, b, c = _floats(geom.find("box").get("size"))
            expected = [m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12]
            assert a == ARM3.lengths[i] and a / 2 == ARM3.com_offsets[i]
        # The ARM3 literals are the formulas rounded to 4 decimals or fewer (exact here up to
        # the round-off of evaluating the formula, ~1e-16).
        np.testing.assert_allclose(ARM3.inertias[i], expected, rtol=1e-12)


def test_sample_property_bounds(model):
    n, seed = 5000, 7
    b = sample_property_bounds(model, n_samples=n, seed=seed)
    assert b == sample_property_bounds(model, n_samples=n, seed=seed)  # deterministic
    assert b.n_samples == n and b.seed == seed
    assert 0.0 < b.lambda_h <= b.lambda_H and b.k_c > 0.0 and b.k_g > 0.0
    # The q the function samples: its Generator's first draw (documented in its docstring).
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(n, 3))
    x = np.random.default_rng(99).standard_normal((n, 3))
    xHx = np.einsum("ni,nij,nj->n", x, model.mass_matrix(q), x)
    xx = np.einsum("ni,ni->n", x, x)
    # Property 1 for every sampled H; 1e-12 relative is eigvalsh round-off.
    assert np.all(xHx >= b.lambda_h * xx * (1 - 1e-12))
    assert np.all(xHx <= b.lambda_H * xx * (1 + 1e-12))
    assert np.all(np.linalg.eigvalsh(model.mass_matrix(q))[:, 0] >= b.lambda_h)
    # Against a 1-degree grid over (q2, q3), the only coordinates H depends on: 5000 random
    # samples of this smooth 2-D function land within 2% of the grid extremes.
    g = np.linspace(-np.pi, np.pi, 361)
    q_grid = np.stack(np.broadcast_arrays(0.0, g[:, None], g[None, :]), axis=-1).reshape(-1, 3)
    eig = np.linalg.eigvalsh(model.mass_matrix(q_grid))
    assert b.lambda_h == pytest.approx(eig[:, 0].min(), rel=0.02)
    assert b.lambda_H == pytest.approx(eig[:, -1].max(), rel=0.02)
    assert b.k_g == pytest.approx(np.linalg.norm(model.gravity_torque(q_grid), axis=-1).max(), rel=0.02)
