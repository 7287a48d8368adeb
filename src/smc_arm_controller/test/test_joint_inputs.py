"""The arm controller's inputs as plain data: joints picked by name, trajectories reordered,
the model's source (no rclpy)."""

from __future__ import annotations

import numpy as np
import pytest

from smc_arm_controller.joint_inputs import JointPicker, not_in_latest, trajectory_from_points
from smc_arm_controller.model_source import ModelSource


def test_the_picker_takes_the_joints_by_name_and_says_what_is_wrong():
    p = JointPicker(["b", "a"])
    q, dq = p.pick(("a", "w", "b"), [1.0, 2.0, 3.0], [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(q, [3.0, 1.0])
    np.testing.assert_array_equal(dq, [0.3, 0.1])
    assert p.pick(("a",), [1.0], [0.0]) == "JointState lacks joint(s) ['b']"
    assert p.pick(("a", "b", "a"), [1.0] * 3, [0.0] * 3) == "JointState has duplicated joint names"
    assert "2 names but 1 positions" in p.pick(("a", "b"), [1.0], [0.0, 0.0])
    assert "non-finite" in p.pick(("a", "b"), [1.0, float("nan")], [0.0, 0.0])
    assert not_in_latest(["a", "c"], ("a", "b")).startswith("joints = ['a', 'c']: ['c'] not in")
    assert not_in_latest(["a"], ("a", "b")) is None and not_in_latest(["z"], None) is None


def test_a_trajectory_is_reordered_and_starts_from_the_arm():
    points = [(1.0, [10.0, 20.0], [1.0, 2.0]), (2.0, [11.0, 21.0], [0.0, 0.0])]
    traj = trajectory_from_points(["x", "y"], points, ["y", "x"], np.array([0.5, 0.25]))
    np.testing.assert_array_equal(traj.t, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(traj.p, [[0.5, 0.25], [20.0, 10.0], [21.0, 11.0]])
    np.testing.assert_array_equal(traj.v[1], [2.0, 1.0])
    q, dq, _ = traj.sample(1.0)
    np.testing.assert_allclose(q, [20.0, 10.0])
    with pytest.raises(ValueError, match="must contain each of"):
        trajectory_from_points(["x"], points, ["y", "x"], None)
    with pytest.raises(ValueError, match="one position per joint"):
        trajectory_from_points(["x", "y"], [(1.0, [1.0], [])], ["x", "y"], None)


def test_the_model_source_builds_once_and_refuses_another_urdf():
    from mm_description.robots import PAPER_ROBOT, urdf_path

    paper_urdf = urdf_path(PAPER_ROBOT).read_text()
    joints = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
    assert ModelSource("table1", "", joints).model.n == 3
    src = ModelSource("pinocchio", "", joints)
    assert src.waiting and src.model is None and "waiting for the robot's URDF" in src.error
    assert src.take(paper_urdf, joints) and src.model.n == 3 and not src.error
    np.testing.assert_allclose(src.torque_limits([], joints), [200.0, 200.0, 100.0])
    assert not src.take(paper_urdf, joints) and src.model is not None
    assert not src.take(paper_urdf + " ", joints) and src.model is None
    assert "changed at run time" in src.error
    with pytest.raises(ValueError, match=r"robot_description: .*nosuch"):
        ModelSource("pinocchio", paper_urdf, ["nosuch"])
