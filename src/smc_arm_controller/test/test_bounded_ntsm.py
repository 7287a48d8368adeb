"""The NTSM's reaching acceleration bounded by what each joint's torque limit leaves (N1):
the law as published wherever its torque fits; a weak joint pushed by the base's motion
saturates less often and still holds."""

from __future__ import annotations

import numpy as np

from smc_arm_controller.laws import make_law
from smc_arm_controller.model import ArmModel
from smc_arm_controller.reference import Setpoint
from smc_arm_controller.rollout import PAPER_Q0, BaseProfile, Plant, gaussian_sensor, simulate


def _hold(limit: float, bounded: bool):
    """The paper arm holding its start while the base drives at 0.5 m/s, turning faster at
    1.5 rad/s^2, the joint angles measured with 1e-4 rad and 1e-3 rad/s of noise."""
    q0 = np.array(PAPER_Q0)
    law = make_law("ntsm", ArmModel(), [limit, 200.0, 100.0], bounded=bounded)
    return simulate(law, Setpoint(q0), Plant(base=BaseProfile(v=0.5, alpha=1.5)), q0=q0,
                    duration=2.0, dt=5e-4, control_dt=1e-3,
                    measure=gaussian_sensor(1e-4, 1e-3, 1))


def test_within_the_limits_the_bounded_law_is_the_published_one():
    a, b = _hold(200.0, True), _hold(200.0, False)
    assert not a.saturated.any()
    assert np.array_equal(a.tau, b.tau)


def test_a_weak_joint_saturates_less_and_still_holds():
    """Joint 1 limited to 8 N m (the base's yaw needs up to 6 of it): published, its
    reaching gains (60 rad/s^2 times the joint's inertia) send it to its limits 19.8 % of the
    steps; bounded 7.5 % (measured); the error in the second second 1.5e-3 rad published,
    2.0e-3 bounded (it reaches more gently)."""
    published, bounded = _hold(8.0, False), _hold(8.0, True)
    share = published.saturated[:, 0].mean(), bounded.saturated[:, 0].mean()
    assert share[1] < 0.6 * share[0], share
    half = len(bounded.e) // 2
    assert np.abs(bounded.e[half:, 0]).max() < 4e-3
    assert np.abs(published.e[half:, 0]).max() < 4e-3
