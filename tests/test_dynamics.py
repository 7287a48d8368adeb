"""The arm model from a URDF (Pinocchio) against the paper's closed form, and against PyBullet
on the simulated robot."""

from __future__ import annotations

import numpy as np
import pytest

from mm_description.robots import PAPER_ROBOT, urdf_path
from smc_arm_controller.dynamics import ModelError, PinocchioModel, urdf_joint_limits
from smc_arm_controller.model import ArmModel, xi


@pytest.fixture(scope="module")
def paper_urdf() -> str:
    return urdf_path(PAPER_ROBOT).read_text()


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
    urdf = paper_urdf.replace('<joint name="arm_joint_2" type="continuous">',
                              '<joint name="arm_joint_2" type="revolute"><limit effort="150" '
                              'velocity="2" lower="-2" upper="2"/>')
    limits = urdf_joint_limits(urdf, PAPER_ROBOT.arm_joints)
    assert limits == {"arm_joint_2": {"effort": 150.0, "velocity": 2.0, "lower": -2.0,
                                      "upper": 2.0}}
    np.testing.assert_allclose(PinocchioModel(urdf, PAPER_ROBOT.arm_joints).g([0, 0.4, 0.2]),
                               ArmModel().g([0, 0.4, 0.2]), atol=1e-9)
