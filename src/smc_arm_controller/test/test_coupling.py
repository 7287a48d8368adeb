"""The base's motion on the arm (eqs. C1-C6): the planar-root Pinocchio model, the closed
form of the paper's arm, the twist moved from base_link to the URDF's root."""

from __future__ import annotations

import numpy as np
import pytest

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT, urdf_path
from smc_arm_controller.coupling import STILL, BaseMotion
from smc_arm_controller.dynamics import ModelError, PinocchioModel
from smc_arm_controller.model import ArmModel

PAPER_URDF = urdf_path(PAPER_ROBOT).read_text()
PAPER_JOINTS = list(PAPER_ROBOT.arm_joints)


def _states(n_joints: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, n_joints), rng.uniform(-3.0, 3.0, n_joints),
               rng.uniform(-3.0, 3.0, n_joints), BaseMotion(*rng.uniform(-2.0, 2.0, 6)))


@pytest.mark.parametrize("robot", [PAPER_ROBOT, IIWA_ROBOT], ids=["paper", "iiwa"])
def test_the_planar_root_with_the_base_still_is_the_fixed_base_model(robot):
    urdf, joints = urdf_path(robot).read_text(), list(robot.arm_joints)
    model = PinocchioModel(urdf, joints)
    assert not model.no_coupling
    worst = 0.0
    for q, dq, ddq, _ in _states(len(joints), 20, seed=1):
        fixed = model.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(model.inverse_dynamics_on_base(q, dq, ddq, STILL), fixed,
                                   rtol=0.0, atol=1e-9)
        worst = max(worst, float(np.abs(fixed).max()))
        assert not model.coupling(q, dq, STILL).any()
    assert worst > 10.0


def test_the_closed_form_coupling_of_table1_is_pinocchios_of_the_installed_urdf():
    planar, closed = PinocchioModel(PAPER_URDF, PAPER_JOINTS), ArmModel()
    worst = 0.0
    for q, dq, _, base in _states(3, 200, seed=2):
        tau_c = planar.coupling(q, dq, base)
        np.testing.assert_allclose(closed.coupling(q, dq, base), tau_c, rtol=0.0, atol=1e-9)
        worst = max(worst, float(np.abs(tau_c).max()))
    assert worst > 10.0   # the states move the arm hard: the check is not of zeros


def test_each_term_of_the_coupling_has_its_physics():
    """Linear in the base's accelerations (M_ab a_b), quadratic in its turn rate
    (centrifugal), and a joint moving while the base turns adds a Coriolis torque on the
    others. Forward acceleration asks the pitch joints of an arm leaning forward for the torque
    that carries its links along (d'Alembert), by hand here."""
    closed = ArmModel()
    still = np.zeros(3)
    q = np.array([np.pi / 2, 0.6, 0.3])   # yawed to +y: links 2 and 3 lean forward (+x)
    forward = closed.coupling(q, still, BaseMotion(ax=1.0))
    np.testing.assert_allclose(closed.coupling(q, still, BaseMotion(ax=2.0)), 2 * forward,
                               atol=1e-12)
    # Joint 2 turns about x1 = +y here: the torque that carries link 2's and 3's centroids
    # along at 1 m/s^2 is the x component of y x (their lever arms), times their masses.
    p = closed.params
    c2, c23 = np.cos(0.6), np.cos(0.9)
    np.testing.assert_allclose(forward[1], p.m[1] * p.r[1] * c2
                               + p.m[2] * (p.L[1] * c2 + p.r[2] * c23), rtol=1e-9)
    np.testing.assert_allclose(forward[2], p.m[2] * p.r[2] * c23, rtol=1e-9)
    spin = closed.coupling(q, still, BaseMotion(omega=1.0))
    np.testing.assert_allclose(closed.coupling(q, still, BaseMotion(omega=2.0)), 4 * spin,
                               atol=1e-12)
    turning = np.array([0.0, 1.0, 0.0])
    coriolis = (closed.coupling(q, turning, BaseMotion(omega=1.0)) - spin)
    assert abs(coriolis[0]) > 1e-3   # joint 2 moving while the base turns: a torque on 1


def test_the_twist_is_moved_from_base_link_to_the_urdfs_root():
    """The same arm on base_link, but base_link now a child of another root link, offset and
    yawed: given base_link's motion, the arm feels the same coupling."""
    moved = PAPER_URDF.replace(
        '<link name="base_link">',
        '<link name="root"><inertial><origin xyz="0 0 0"/><mass value="5"/><inertia ixx="1" '
        'ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<joint name="root_to_base" type="fixed"><parent link="root"/><child link="base_link"/>'
        '<origin xyz="0.3 -0.2 0.1" rpy="0 0 0.5"/></joint><link name="base_link">', 1)
    original = PinocchioModel(PAPER_URDF, PAPER_JOINTS)
    offset = PinocchioModel(moved, PAPER_JOINTS, base_link="base_link")
    at_root = PinocchioModel(moved, PAPER_JOINTS, base_link="root")
    for q, dq, _, base in _states(3, 20, seed=3):
        np.testing.assert_allclose(offset.coupling(q, dq, base), original.coupling(q, dq, base),
                                   atol=1e-9)
    assert np.abs(at_root.coupling(q, dq, base) - original.coupling(q, dq, base)).max() > 1e-3
    nosuch = PinocchioModel(PAPER_URDF, PAPER_JOINTS, base_link="nosuch")
    assert "base_link 'nosuch' is not a link" in nosuch.no_coupling
    with pytest.raises(ModelError, match="no moving-base model: base_link 'nosuch'"):
        nosuch.coupling(q, dq, base)
    assert "moves relative" in PinocchioModel(PAPER_URDF, PAPER_JOINTS,
                                              base_link="arm_link_1").no_coupling
