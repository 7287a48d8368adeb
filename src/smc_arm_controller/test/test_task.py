"""The tool in the world, offline (no DDS): the kinematics against Pinocchio's forward
kinematics, the differential IK (eqs. T1-T6) reaching targets on a still and on a moving
base, out of reach, singular, at joint limits, without a base pose; the targets."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT, share_directory
from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.diff_ik import DifferentialIK, IKSettings
from smc_arm_controller.dynamics import ModelError
from smc_arm_controller.kinematics import ArmKinematics, default_tool_frame
from smc_arm_controller.task import (
    TASK_NO_BASE_POSE,
    TASK_NO_TARGET,
    TASK_OUT_OF_REACH,
    TASK_SINGULAR,
    TASK_TRACKING,
    BasePose,
    CircleTarget,
    FixedTarget,
    StreamedTarget,
    rotation_from_quaternion,
    rotation_from_rpy,
    task_error,
    tool_in_world,
)

DT = 1e-3
ROBOTS = {"paper": PAPER_ROBOT, "iiwa": IIWA_ROBOT}


def urdf(robot: str) -> str:
    return (share_directory() / "urdf" / ROBOTS[robot].urdf).read_text()


@pytest.fixture(scope="module", params=["paper", "iiwa"])
def kin(request) -> ArmKinematics:
    return ArmKinematics(urdf(request.param), list(ROBOTS[request.param].arm_joints))


def settings(kin: ArmKinematics, **kw) -> IKSettings:
    n = kin.n
    values = dict(gain=20.0, damping=0.02, rest_gain=1.0, v_max=np.full(n, 2.0),
                  a_max=np.full(n, 20.0), lower=kin.limits.lower, upper=kin.limits.upper,
                  approach_speed=0.5, approach_rate=1.0, tolerance=0.01,
                  orientation_tolerance=0.05, orientation=n >= 6)
    values.update(kw)
    return IKSettings(**values)


def well_conditioned(kin: ArmKinematics, rng, count: int) -> list[np.ndarray]:
    """Random joint poses inside the limits whose Jacobian is far from singular."""
    out = []
    lo = np.maximum(kin.limits.lower, -2.5)
    hi = np.minimum(kin.limits.upper, 2.5)
    rows = slice(0, 6 if kin.n >= 6 else 3)
    while len(out) < count:
        q = rng.uniform(lo * 0.8, hi * 0.8)
        if np.linalg.svd(kin.pose_and_jacobian(q)[2][rows], compute_uv=False)[-1] > 0.1:
            out.append(q)
    return out


def run(ik: DifferentialIK, target, base, motion=None, steps: int = 3000, moving=False):
    """``steps`` IK steps; the base advanced by ``motion`` each step when ``moving``; the
    largest joint reference speed and acceleration seen, the statuses, the last step."""
    vmax = amax = 0.0
    statuses = []
    for k in range(steps):
        st = ik.step(DT, target.sample(k * DT), base, motion)
        vmax, amax = max(vmax, np.abs(st.dq).max()), max(amax, np.abs(st.ddq).max())
        statuses.append(st.status)
        if moving:
            base = base.advanced(motion, DT)
    return st, vmax, amax, statuses, base


def test_pose_is_pinocchios_forward_kinematics_and_the_jacobian_its_derivative(kin):
    """(K1) against pinocchio.framesForwardKinematics of the whole URDF (every other joint at
    zero), (K2) against central differences of (K1): random poses, 1e-12 and 1e-6."""
    model = pin.buildModelFromXML(kin_urdf(kin))
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, kin.n)
        qfull = pin.neutral(model)
        for name, value in zip(kin_joints(kin), q, strict=True):
            j = model.joints[model.getJointId(name)]
            if j.nq == 2:
                qfull[j.idx_q:j.idx_q + 2] = math.cos(value), math.sin(value)
            else:
                qfull[j.idx_q] = value
        pin.framesForwardKinematics(model, data, qfull)
        M = data.oMf[model.getFrameId("base_link")].inverse() * data.oMf[
            model.getFrameId(kin.tool_frame)]
        p, R, J = kin.pose_and_jacobian(q)
        assert np.abs(p - M.translation).max() < 1e-12
        assert np.abs(R - M.rotation).max() < 1e-12
        for i in range(kin.n):
            dq = np.zeros(kin.n)
            dq[i] = 1e-6
            (pp, Rp), (pm, Rm) = kin.pose(q + dq), kin.pose(q - dq)
            assert np.abs((pp - pm) / 2e-6 - J[:3, i]).max() < 1e-6
            w = pin.log3(Rp @ Rm.T) / 2e-6
            assert np.abs(w - J[3:, i]).max() < 1e-6


def kin_urdf(kin: ArmKinematics) -> str:
    return urdf("iiwa" if kin.n == 7 else "paper")


def kin_joints(kin: ArmKinematics) -> list[str]:
    return list(ROBOTS["iiwa" if kin.n == 7 else "paper"].arm_joints)


def test_the_default_tool_frame_follows_fixed_joints_to_the_tip():
    assert default_tool_frame(urdf("paper"), "arm_joint_3") == "arm_tip"
    assert default_tool_frame(urdf("iiwa"), "lbr_iiwa_joint_7") == "lbr_iiwa_link_7"
    with pytest.raises(ModelError, match="'nosuch' is not a link"):
        ArmKinematics(urdf("paper"), list(PAPER_ROBOT.arm_joints), "nosuch")
    with pytest.raises(ModelError, match="do not move the tool frame 'left_wheel'"):
        ArmKinematics(urdf("paper"), list(PAPER_ROBOT.arm_joints), "left_wheel")


def test_reachable_targets_are_reached_to_1e_6(kin):
    """Random well-conditioned poses of the tool (full pose on the iiwa), the base somewhere
    in the world, the IK started 0.3 rad away on every joint: the tool of the reference at
    the target to 1e-6 m (and rad) in 3 s, status tracking."""
    rng = np.random.default_rng(7)
    base = BasePose(0.4, -1.2, 0.1, 2.0)
    for qt in well_conditioned(kin, rng, 12):
        p_t, R_t = tool_in_world(kin, qt, base)
        full = kin.n >= 6
        target = FixedTarget(p_t, R_t if full else None)
        ik = DifferentialIK(kin, qt + rng.uniform(-0.3, 0.3, kin.n), settings(kin))
        st, vmax, amax, _, _ = run(ik, target, base)
        p, R = tool_in_world(kin, ik.q, base)
        err = task_error(target.sample(0.0), p, R if full else None)
        assert np.abs(err).max() < 1e-6, (qt, err)
        assert st.status == TASK_TRACKING
        assert vmax <= 2.0 + 1e-12 and amax <= 20.0 + 1e-9


def test_on_a_moving_base_the_tool_stays_on_a_world_target(kin):
    """The base drives an arc (0.2 m/s, 0.3 rad/s): with its pose and twist fed each step
    (T2) the reference's tool stays on the fixed world target to 2e-5 m once the joint
    reference has ramped up to the base's speed (its acceleration limit) and the error of the
    ramp decayed (0.5 s; measured 4e-6 and 8e-6: the floor of one step's linearisation,
    v omega dt^2 per step against K dt); fed the pose only it lags, the error two orders
    larger (1.2e-2, 1.6e-2)."""
    rng = np.random.default_rng(11)
    qt = well_conditioned(kin, rng, 1)[0]
    base0 = BasePose(0.0, 0.0, 0.1, 0.0)
    p_t, R_t = tool_in_world(kin, qt, base0)
    target = FixedTarget(p_t, R_t if kin.n >= 6 else None)
    motion = BaseMotion(vx=0.2, omega=0.3)
    errors = []
    for fed in (motion, None):
        ik = DifferentialIK(kin, qt, settings(kin))
        base, worst = base0, 0.0
        for k in range(800):
            ik.step(DT, target.sample(k * DT), base, fed)
            base = base.advanced(motion, DT)
            p, _ = tool_in_world(kin, ik.q, base)
            if k >= 500:
                worst = max(worst, float(np.linalg.norm(p - p_t)))
        errors.append(worst)
    assert errors[0] < 2e-5, errors
    assert errors[1] > 100 * errors[0], errors


def test_out_of_reach_is_approached_within_limits_then_resumed_smoothly():
    """The paper arm, a target 2 m away: the reference moves toward it within its speed and
    acceleration limits, says out of reach, settles stretched toward it (the tool at the
    arm's reach, on the line to the target); the target back inside reach: reached again,
    within the same limits (no jump)."""
    kin = ArmKinematics(urdf("paper"), list(PAPER_ROBOT.arm_joints))
    base = BasePose(0.0, 0.0, 0.1, 0.0)
    shoulder = base.position + np.array([-0.1, 0.0, 0.68])
    far = shoulder + np.array([0.0, -2.0, 0.0])
    ik = DifferentialIK(kin, np.array([1.0, 0.9, 0.4]), settings(kin))
    st, vmax, amax, statuses, _ = run(ik, FixedTarget(far), base, steps=4000)
    assert st.status == TASK_OUT_OF_REACH and statuses.count(TASK_OUT_OF_REACH) > 3000
    assert vmax <= 2.0 + 1e-12 and amax <= 20.0 + 1e-9
    p, _ = tool_in_world(kin, ik.q, base)
    reach = np.linalg.norm(p - shoulder)
    assert 0.69 < reach <= 0.7 + 1e-9                      # L2 + L3 = 0.7 m: stretched
    assert np.linalg.norm(np.cross(p - shoulder, far - shoulder)) / 2.0 < 0.02
    assert np.abs(st.dq).max() < 0.05   # settled (creeping along the boundary)
    near = shoulder + np.array([0.3, -0.3, -0.1])
    st, vmax, amax, statuses, _ = run(ik, FixedTarget(near), base, steps=3000)
    assert vmax <= 2.0 + 1e-12 and amax <= 20.0 + 1e-9
    assert st.status == TASK_TRACKING
    p, _ = tool_in_world(kin, ik.q, base)
    assert np.linalg.norm(p - near) < 1e-6


def test_a_singular_target_is_damped_and_said():
    """The paper arm's tool asked onto the axis of joint 1 (the singularity where joint 1
    does not move the tool): finite bounded joint speeds, status singular or out of reach,
    the tool within 2 mm of it (the damping's price)."""
    kin = ArmKinematics(urdf("paper"), list(PAPER_ROBOT.arm_joints))
    base = BasePose(0.0, 0.0, 0.1, 0.0)
    on_axis = base.position + np.array([-0.1, 0.0, 0.68 + 0.5])
    ik = DifferentialIK(kin, np.array([1.0, 0.9, 0.4]), settings(kin))
    st, vmax, amax, statuses, _ = run(ik, FixedTarget(on_axis), base, steps=4000)
    assert np.all(np.isfinite(st.q)) and vmax <= 2.0 + 1e-12 and amax <= 20.0 + 1e-9
    assert st.sigma_min < 0.04 and statuses[-1] in (TASK_SINGULAR, TASK_OUT_OF_REACH)
    p, _ = tool_in_world(kin, ik.q, base)
    assert np.linalg.norm(p - on_axis) < 2e-3


def test_position_limits_are_never_crossed():
    """The iiwa asked for a pose behind it that its joint limits forbid: every joint stays
    inside its limits at every step."""
    kin = ArmKinematics(urdf("iiwa"), list(IIWA_ROBOT.arm_joints))
    base = BasePose(0.0, 0.0, 0.1, 0.0)
    q0 = np.array([2.5, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0])
    p0, R0 = tool_in_world(kin, q0, base)
    target = FixedTarget(p0 + np.array([0.0, -0.6, 0.0]), R0)   # joint 1 would pass 2.97
    ik = DifferentialIK(kin, q0, settings(kin))
    lo, hi = kin.limits.lower, kin.limits.upper
    for k in range(3000):
        st = ik.step(DT, target.sample(k * DT), base)
        assert np.all(st.q >= lo) and np.all(st.q <= hi)
    assert abs(ik.q[0] - hi[0]) < 0.2 or st.status == TASK_TRACKING


def test_no_base_pose_or_no_target_holds_decelerating():
    kin = ArmKinematics(urdf("paper"), list(PAPER_ROBOT.arm_joints))
    ik = DifferentialIK(kin, np.array([1.0, 0.9, 0.4]), settings(kin))
    ik.dq = np.array([1.5, -1.0, 0.5])
    speeds = []
    for status, args in ((TASK_NO_BASE_POSE, (FixedTarget(np.zeros(3)).sample(0.0), None)),
                         (TASK_NO_TARGET, (None, BasePose(0, 0, 0, 0)))):
        ik.dq = np.array([1.5, -1.0, 0.5])
        for _ in range(200):
            st = ik.step(DT, *args)
            assert st.status == status and np.abs(st.ddq).max() <= 20.0 + 1e-9
            speeds.append(np.abs(st.dq).max())
        assert np.abs(st.dq).max() == 0.0
    assert speeds[0] > 1.4   # a ramp, not a step


def test_targets():
    c = CircleTarget([1.0, 2.0, 0.5], 0.4, 0.5, 0.3, 0.05, 0.25, rotation_from_rpy(math.pi, 0, 0))
    for t in (0.0, 1.3):
        s = c.sample(t)
        h = 1e-6
        assert np.abs((c.sample(t + h).p - c.sample(t - h).p) / (2 * h) - s.v).max() < 1e-8
        w = pin.log3(c.sample(t + h).R @ c.sample(t - h).R.T) / (2 * h)
        assert np.abs(w - s.w).max() < 1e-8
    first = StreamedTarget(1.0, [0.0, 0.0, 1.0], np.eye(3), 0.5)
    second = StreamedTarget(1.1, [0.1, 0.0, 1.0], rotation_from_rpy(0, 0, 0.05), 0.5, first)
    s = second.sample(1.3)
    assert np.allclose(s.v, [1.0, 0.0, 0.0]) and np.allclose(s.p, [0.3, 0.0, 1.0])
    assert np.allclose(s.w, [0.0, 0.0, 0.5]) and np.allclose(pin.log3(s.R), [0, 0, 0.15])
    held = second.sample(1.7)    # past the timeout: held where the last sample was
    assert np.allclose(held.p, [0.1, 0.0, 1.0]) and not held.v.any()
    assert np.allclose(rotation_from_quaternion(0, 0, math.sin(0.2), math.cos(0.2)),
                       rotation_from_rpy(0, 0, 0.4))
    assert np.allclose(rotation_from_rpy(0.1, 0.2, 0.3), pin.rpy.rpyToMatrix(0.1, 0.2, 0.3))


def test_base_pose_advanced_is_the_arc():
    """The held-twist extrapolation of the base's pose (the state is newer than its odometry)
    against the exact arc: 1e-9 over 1 ms at 1.5 m/s, 3 rad/s."""
    p = BasePose(1.0, 2.0, 0.1, 0.5).advanced(BaseMotion(vx=1.5, omega=3.0), 1e-3)
    R = 1.5 / 3.0
    x = 1.0 + R * (math.sin(0.5 + 3e-3) - math.sin(0.5))
    y = 2.0 - R * (math.cos(0.5 + 3e-3) - math.cos(0.5))
    assert abs(p.x - x) < 1e-9 and abs(p.y - y) < 1e-9 and abs(p.yaw - 0.503) < 1e-15
