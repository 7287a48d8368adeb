"""The base's motion kept where the arm bears it (eq. S8; no rclpy): the coupling torques
K f against RNEA of the arm on a moving base, and every limited command within each arm
joint's torque limit less its gravity torque and the reserve, held and braked from too."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT, urdf_path
from smc_core.pin_chain import Chain, planar_map
from smc_platform_controller.arm_load import ArmLoad
from smc_platform_controller.motion_limits import Envelope, limit
from smc_platform_controller.stability import StabilityModel

RESERVE = 6.0


def _rnea_on_base(load: ArmLoad, q, v: float, w: float, v_dot: float, alpha: float):
    """The arm's torques on the planar base moving so (Pinocchio's RNEA written out here:
    the chain's model, base_link's twist mapped to the root's), gravity included."""
    import pinocchio as pin

    chain = load.chain
    A = load._A
    qc = chain.configuration(q)
    vel, acc = np.zeros(chain.model.nv), np.zeros(chain.model.nv)
    vel[:3], acc[:3] = A @ np.array([v, 0.0, w]), A @ np.array([v_dot, 0.0, alpha])
    return pin.rnea(chain.model, chain.data, qc, vel, acc)[chain.order]


@pytest.mark.parametrize("robot", [PAPER_ROBOT, IIWA_ROBOT])
def test_the_coupling_is_linear_in_the_four_features(robot):
    """(S8a): K f + g is RNEA's torque for random poses and base motions (the v^2 term is
    nil: a base translating steadily demands nothing of a held arm)."""
    urdf = urdf_path(robot).read_text()
    load = ArmLoad(urdf, "base_link", robot.arm_joints, 0.3, 9.8)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, len(robot.arm_joints))
        v, w, v_dot, alpha = rng.uniform(-2.0, 2.0, 4)
        K, g = load.matrix(q)
        f = np.array([v_dot, alpha, w * w, v * w])
        assert np.allclose(K @ f + g, _rnea_on_base(load, q, v, w, v_dot, alpha), atol=1e-9)


def test_the_bounds_are_the_limits_less_gravity_and_the_reserve():
    urdf = urdf_path(PAPER_ROBOT).read_text()
    load = ArmLoad(urdf, "base_link", PAPER_ROBOT.arm_joints, 0.25, 9.8)
    q = np.array([0.3, 0.9, 0.4])
    b = load.bounds(q)
    K, g = load.matrix(q)
    L = load.limit
    assert np.allclose(b.hi, np.maximum(0.75 * L - g, 0.0)[: len(b.hi)])
    assert np.allclose(b.lo, np.minimum(-0.75 * L - g, 0.0)[: len(b.lo)])
    # a joint that gravity alone takes past (1 - r) L: the base may ease it, not load it
    weak = ArmLoad(re.sub(r'(<joint name="arm_joint_2".*?effort=")200', r"\g<1>40", urdf),
                   "base_link", PAPER_ROBOT.arm_joints, 0.25, 9.8)
    assert weak.limit[1] == 40.0
    g2 = weak.matrix(q)[1][1]
    assert abs(g2) > 0.75 * 40.0
    wb = weak.bounds(q)
    assert (wb.lo[1], wb.hi[1]) == ((0.0, 0.75 * 40.0 - g2) if g2 < 0 else
                                    (-0.75 * 40.0 - g2, 0.0))


def test_every_limited_step_keeps_the_arm_within_its_bounds():
    """Random commands on the iiwa's platform, its first joint's limit 8 N m and the others'
    100 (a weak shoulder: its bound binds before the ZMP's): each step, the command held
    with the yaw reserve either way and the driver's braking demand within the bounds; the
    yaw reserve is
    clipped to half of what the bounds bear at rest."""
    urdf = urdf_path(IIWA_ROBOT).read_text()
    load = ArmLoad(urdf, "base_link", IIWA_ROBOT.arm_joints, 0.3, 9.8)
    load.limit = np.array([8.0, *[100.0] * 6])
    q = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0])
    bounds = load.bounds(q)
    model = StabilityModel(urdf, "base_link", IIWA_ROBOT.wheel_joints, [])
    env = Envelope.of(model.margins(dict(zip(IIWA_ROBOT.arm_joints, q, strict=True))),
                      model.polygon, 1.5, model.traction, 1.2, bounds)
    free = Envelope.of(model.margins(dict(zip(IIWA_ROBOT.arm_joints, q, strict=True))),
                       model.polygon, 1.5, model.traction, 1.2)
    assert 0.0 < env.alpha_room < 0.5 * RESERVE < free.alpha_room
    reserve = env.alpha_room
    K = bounds.K
    tol = 1e-6 * bounds.scale

    def within(f) -> bool:
        tau = K @ np.array(f)
        return bool(np.all(tau >= bounds.lo - tol) and np.all(tau <= bounds.hi + tol))

    rng = np.random.default_rng(11)
    v0 = w0 = 0.0
    bound, dt = 0, 1e-3
    for _ in range(3000):
        v, w = rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)
        v1, w1, changed = limit(env, v0, w0, v, w, dt, 1.0, RESERVE)
        bound += changed
        assert within(((v1 - v0) / dt, (w1 - w0) / dt, w1 * w1, v1 * w1))
        for r in (reserve, -reserve):
            assert within((0.0, r, w1 * w1, v1 * w1))
        if abs(v1) > 1e-9:
            assert within((-math.copysign(1.0, v1), 0.0, w1 * w1, v1 * w1))
        v0, w0 = v1, w1
    assert bound > 2000
    # a start toward (1, 1.5): the speed reached, the turn as far as the shoulder bears it
    # with the reserve (measured 0.826 rad/s), not stuck at rest
    v0 = w0 = 0.0
    for _ in range(5000):
        v0, w0, _ = limit(env, v0, w0, 1.0, 1.5, dt, 1.0, RESERVE)
    assert v0 == pytest.approx(1.0) and 0.5 < w0 < 1.5
    assert within((0.0, reserve, w0 * w0, v0 * w0))
    assert not within((0.0, reserve, (w0 + 0.01) ** 2, v0 * (w0 + 0.01)))


def test_the_chain_locks_the_other_joints_where_measured():
    """A torso lifted 0.2 m: the arm's chain is rebuilt with it there (the shoulder 0.2 m
    higher in the root's frame); the gravity torques, about horizontal axes, do not change."""
    import pinocchio as pin

    urdf = urdf_path(PAPER_ROBOT).read_text()
    planar = pin.buildModelFromXML(urdf, pin.JointModelPlanar())
    a = Chain(pin, planar, PAPER_ROBOT.arm_joints, 9.8, 3)
    b = Chain(pin, planar, PAPER_ROBOT.arm_joints[1:], 9.8, 3,
              {PAPER_ROBOT.arm_joints[0]: 0.7})
    q = np.array([0.7, 0.4, 0.3])
    za = a.rnea(q, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))[1:]
    zb = b.rnea(q[1:], np.zeros(2), np.zeros(2), np.zeros(3), np.zeros(3))
    assert np.allclose(za, zb)
    assert planar_map(pin, pin.SE3.Identity()) == pytest.approx(np.eye(3))


def test_only_the_joints_that_move_the_arm_are_locked():
    """The paper robot's wheels (continuous, turning all the time) are no part of the arm's
    chain: locking them never rebuilds it; the bounds at a pose stay as they were."""
    urdf = urdf_path(PAPER_ROBOT).read_text()
    load = ArmLoad(urdf, "base_link", PAPER_ROBOT.arm_joints, 0.3, 9.8)
    assert load.others == ()
    chain = load.chain
    load.lock({"left_wheel_joint": 12.0, "right_wheel_joint": -3.0})
    assert load.chain is chain
