"""The arm model from a URDF (Pinocchio) against the paper's closed form, and against PyBullet
on the simulated robot."""

from __future__ import annotations

import numpy as np
import pytest

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT
from smc_arm_controller.dynamics import ModelError, PinocchioModel, urdf_joint_limits
from smc_arm_controller.model import ArmModel, xi


@pytest.fixture(scope="module")
def pinocchio_paper(paper_urdf):
    return PinocchioModel(paper_urdf, PAPER_ROBOT.arm_joints)


def test_pinocchio_of_the_installed_urdf_equals_table1(pinocchio_paper):
    table1, pm = ArmModel(), pinocchio_paper
    assert pm.n == table1.n == 3
    rng = np.random.default_rng(0)
    for _ in range(200):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 3), rng.normal(0, 3, 3), rng.normal(0, 10, 3)
        np.testing.assert_allclose(pm.R(q), table1.R(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(pm.velocity_terms(q, qd), table1.M(q) @ xi(qd), rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(pm.g(q), table1.g(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(pm.inverse_dynamics(q, qd, qdd),
                                   table1.inverse_dynamics(q, qd, qdd), rtol=0, atol=1e-9)
        np.testing.assert_allclose(pm.forward_dynamics(q, qd, table1.inverse_dynamics(
            q, qd, qdd)), qdd, rtol=0, atol=1e-9)


def test_joint_order_is_the_callers(paper_urdf):
    order = ("arm_joint_3", "arm_joint_1", "arm_joint_2")
    pm, table1 = PinocchioModel(paper_urdf, order), ArmModel()
    q = np.array([0.3, -0.7, 1.1])           # in the paper's order
    perm = [2, 0, 1]                          # order's joints in the paper's indices
    np.testing.assert_allclose(pm.g(q[perm]), table1.g(q)[perm], atol=1e-9)
    np.testing.assert_allclose(pm.R(q[perm]), table1.R(q)[np.ix_(perm, perm)], atol=1e-9)


def test_bad_urdfs_and_joints_say_what_is_wrong(paper_urdf):
    with pytest.raises(ModelError, match="does not load"):
        PinocchioModel("<robot name='x'><link", ["a"])
    with pytest.raises(ModelError, match="joints not in the URDF: nosuch"):
        PinocchioModel(paper_urdf, ["arm_joint_1", "nosuch"])
    with pytest.raises(ModelError, match="not unique"):
        PinocchioModel(paper_urdf, ["arm_joint_1", "arm_joint_1"])


def test_urdf_effort_limits_are_read(paper_urdf):
    from smc_arm_controller.laws import DEFAULT_TORQUE_LIMITS

    limits = urdf_joint_limits(paper_urdf, PAPER_ROBOT.arm_joints)
    assert [limits[j]["effort"] for j in PAPER_ROBOT.arm_joints] == list(DEFAULT_TORQUE_LIMITS)
    urdf = paper_urdf.replace('<joint name="arm_joint_2" type="continuous">',
                              '<joint name="arm_joint_2" type="revolute">').replace(
        '<limit effort="200" velocity="100"/>', '<limit effort="150" velocity="2" '
        'lower="-2" upper="2"/>', 2)
    limits = urdf_joint_limits(urdf, PAPER_ROBOT.arm_joints)
    assert limits["arm_joint_2"] == {"effort": 150.0, "velocity": 2.0, "lower": -2.0,
                                     "upper": 2.0}
    np.testing.assert_allclose(PinocchioModel(urdf, PAPER_ROBOT.arm_joints).g([0, 0.4, 0.2]),
                               ArmModel().g([0, 0.4, 0.2]), atol=1e-9)


# -- a 7-DOF arm: the KUKA iiwa model that ships inside the pybullet wheel --------------------
IIWA_JOINTS = IIWA_ROBOT.arm_joints


@pytest.fixture(scope="module")
def iiwa(iiwa_urdf):
    return PinocchioModel(iiwa_urdf, IIWA_JOINTS)


def test_pinocchio_inverse_dynamics_of_a_7_dof_arm_equals_pybullets(iiwa, iiwa_source):
    from mm_sim_bridge.quiet import quiet_stderr

    with quiet_stderr():
        import pybullet as pb
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.8, physicsClientId=cid)
        with quiet_stderr():
            body = pb.loadURDF(str(iiwa_source), useFixedBase=True,
                               flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        assert pb.getNumJoints(body, physicsClientId=cid) == 7
        rng = np.random.default_rng(1)
        for _ in range(50):
            q, qd, qdd = (rng.uniform(-2, 2, 7), rng.normal(0, 2, 7), rng.normal(0, 5, 7))
            ref = pb.calculateInverseDynamics(body, q.tolist(), qd.tolist(), qdd.tolist(),
                                              physicsClientId=cid)
            np.testing.assert_allclose(iiwa.inverse_dynamics(q, qd, qdd), ref, rtol=1e-6,
                                       atol=1e-6)
    finally:
        pb.disconnect(cid)


def test_the_7_dof_models_identities_hold(iiwa):
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, qd, qdd = rng.uniform(-2, 2, 7), rng.normal(0, 2, 7), rng.normal(0, 5, 7)
        R = iiwa.R(q)
        np.testing.assert_allclose(R, R.T, atol=1e-12)
        assert np.linalg.eigvalsh(R).min() > 0.0
        tau = iiwa.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(tau, R @ qdd + iiwa.velocity_terms(q, qd) + iiwa.g(q),
                                   atol=1e-9)
        np.testing.assert_allclose(iiwa.forward_dynamics(q, qd, tau), qdd, atol=1e-8)


def test_laws_for_7_joints_are_finite_and_within_the_limits(iiwa, iiwa_urdf):
    from smc_arm_controller.laws import make_law

    effort = [urdf_joint_limits(iiwa_urdf, IIWA_JOINTS)[j]["effort"] for j in IIWA_JOINTS]
    rng = np.random.default_rng(3)
    for name in ("ntsm", "linear", "ctc"):
        law = make_law(name, iiwa, effort)
        for _ in range(200):
            q, dq = rng.uniform(-3, 3, 7), rng.normal(0, 5, 7)
            qd, dqd, ddqd = rng.uniform(-3, 3, 7), rng.normal(0, 5, 7), rng.normal(0, 20, 7)
            out = law.compute(q, dq, qd, dqd, ddqd, 1e-3)
            assert out.tau.shape == (7,) and np.all(np.isfinite(out.tau))
            assert np.all(np.abs(out.tau) <= np.array(effort) + 1e-9)
            assert out.s.shape == (7,)


def test_per_joint_gains_broadcast_or_are_refused_with_the_count(iiwa):
    from smc_arm_controller.laws import make_law

    one = make_law("ntsm", iiwa, [300.0], K=[50.0])
    np.testing.assert_array_equal(one.K, [50.0] * 7)
    each = make_law("ntsm", iiwa, [300.0] * 7, K=[float(k) for k in range(1, 8)])
    np.testing.assert_array_equal(each.K, range(1, 8))
    with pytest.raises(ValueError, match=r"ntsm.K has 3 values for 7 joints \(give 1 or 7\)"):
        make_law("ntsm", iiwa, [300.0], K=[50.0, 50.0, 50.0])
    with pytest.raises(ValueError, match="torque_limits has 3 values for 7 joints"):
        make_law("ctc", iiwa, [200.0, 200.0, 100.0])
    with pytest.raises(ValueError, match=r"law paper is the 3-DOF arm's .* 7 joints: use ntsm"):
        make_law("paper", iiwa, [300.0])


def test_the_other_joints_are_taken_where_measured():
    """#37: of the vendor-style robot's other joints the torso (below the arm) and the fingers
    (on it) change the arm's dynamics, the head and the wheels do not; the model takes them
    where measured, rebuilt only when one moved (a lifted torso leaves gravity's torques on
    the arm as they were: it only translates the arm)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import vendor_robot as vr

    m = PinocchioModel(vr.urdf("/nowhere"), vr.ARM)
    assert set(m.others) == {vr.TORSO, "l_gripper_finger_joint", "r_gripper_finger_joint"}
    q = np.zeros(len(vr.ARM))
    q[1] = -0.5
    g0 = m.g(q)
    assert m.lock({vr.TORSO: 0.3, "l_wheel_joint": 5.0}) is True
    assert np.allclose(m.g(q), g0)
    assert m.lock({vr.TORSO: 0.3 + 1e-6}) is False
    assert m.lock({vr.TORSO: 0.3, "l_gripper_finger_joint": 0.05,
                   "r_gripper_finger_joint": 0.05}) is True
    assert m.locked["l_gripper_finger_joint"] == 0.05
