"""References: analytic derivatives and the C1 cubic trajectory."""

import numpy as np
import pytest

from smc_arm_controller.reference import JointTrajectory, PaperReference, Setpoint


def _fd_check(ref, ts, h=1e-6, tol=1e-5):
    for t in ts:
        _q0, dq0, ddq0 = ref.sample(t)
        qp, dqp, _ = ref.sample(t + h)
        qm, dqm, _ = ref.sample(t - h)
        np.testing.assert_allclose((qp - qm) / (2 * h), dq0, atol=tol)
        np.testing.assert_allclose((dqp - dqm) / (2 * h), ddq0, atol=tol * 100)


def test_paper_reference_values_and_derivatives():
    q, dq, _ddq = PaperReference().sample(0.0)
    np.testing.assert_allclose(q, [0, 1, 0])
    np.testing.assert_allclose(dq, [1, 0, 1])
    _fd_check(PaperReference(), np.linspace(0.1, 4.99, 13))   # a'' steps at 5 s


def test_paper_reference_stays_bounded_beyond_its_horizon():
    """#41 item 5: past 5 s the third joint's amplitude levels off at 6 rad (C1 at 5 s); as
    printed it would be 1e4 rad at 1e4 s."""
    ref = PaperReference()
    before, after = ref.sample(5.0 - 1e-9), ref.sample(5.0 + 1e-9)
    np.testing.assert_allclose(before[0], after[0], atol=1e-8)
    np.testing.assert_allclose(before[1], after[1], atol=1e-8)
    _fd_check(ref, np.linspace(5.01, 40.0, 17))
    for t in np.linspace(5.0, 1e4, 1001):
        q, dq, ddq = ref.sample(float(t))
        assert np.abs(q).max() <= 6.0 + 1e-12
        assert np.abs(dq).max() <= 7.0 and np.abs(ddq).max() <= 9.0
    q, _, _ = ref.sample(1e4)
    assert abs(q[2]) == pytest.approx(6.0 * abs(np.cos(1e4)), abs=1e-9)


def test_setpoint():
    q, dq, ddq = Setpoint([0.1, 0.2, 0.3]).sample(12.0)
    np.testing.assert_allclose(q, [0.1, 0.2, 0.3])
    assert not dq.any() and not ddq.any()


def test_trajectory_interpolates_waypoints_and_is_c1():
    times = [0.0, 1.0, 2.5, 4.0]
    pos = [[0, 0, 0], [1, -1, 0.5], [0.5, 0.2, 1.0], [0, 0, 0]]
    traj = JointTrajectory(times, pos)
    for t, p in zip(times, pos, strict=True):
        np.testing.assert_allclose(traj.sample(t)[0], p, atol=1e-12)
    # velocity continuous across interior knots, derivatives consistent inside segments
    for tk in times[1:-1]:
        np.testing.assert_allclose(traj.sample(tk - 1e-9)[1], traj.sample(tk + 1e-9)[1],
                                   atol=1e-6)
    _fd_check(traj, [0.3, 0.7, 1.4, 2.0, 3.1, 3.9])
    # ends: zero velocity, held after the last point
    np.testing.assert_allclose(traj.sample(0.0)[1], 0)
    q, dq, _ = traj.sample(10.0)
    np.testing.assert_allclose(q, pos[-1])
    assert not dq.any()


def test_trajectory_uses_given_velocities():
    traj = JointTrajectory([0.0, 1.0], [[0, 0, 0], [1, 1, 1]], [[0, 0, 0], [2, 2, 2]])
    np.testing.assert_allclose(traj.sample(1.0 - 1e-9)[1], [2, 2, 2], atol=1e-6)


@pytest.mark.parametrize("times,pos", [([0, 0], [[0, 0, 0], [1, 1, 1]]),
                                       ([0, 1], [[0, 0, 0]]),
                                       ([0, float("nan")], [[0, 0, 0], [1, 1, 1]])])
def test_trajectory_rejects_bad_input(times, pos):
    with pytest.raises(ValueError):
        JointTrajectory(times, pos)


def test_sine_derivatives_are_consistent():
    import numpy as np

    from smc_arm_controller.reference import Sine

    ref = Sine([0.1, -0.2, 0.0, 0.3, 0.0, 0.5, -0.4], [0.3] * 7, [0.2, 0.5] + [0.1] * 5)
    h = 1e-6
    for t in (0.0, 0.7, 3.1):
        q, dq, ddq = ref.sample(t)
        qp, dqp, _ = ref.sample(t + h)
        qm, dqm, _ = ref.sample(t - h)
        np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(ref.sample(0.0)[0], ref.c)
    assert np.abs(ref.sample(1.3)[0] - ref.c).max() <= 0.3 + 1e-12


def test_a_7_joint_plot_keeps_its_title_off_the_panels_and_times_on_the_torque_panel(
        tmp_path, monkeypatch):
    import numpy as np

    from mm_tools import cli
    from smc_arm_controller import simulate
    from smc_arm_controller.rollout import ArmRun

    n, k = 7, 50
    t = np.linspace(0.0, 1.0, k)
    z = np.zeros((k, n))
    run = ArmRun(t=t, q_d=z, q=z, dq=z, e=z, s=z, tau=z, saturated=z.astype(bool))
    kept = {}
    save = cli.save_figure

    def keep(fig, path, title):
        kept["fig"] = fig
        save(fig, path, title)

    monkeypatch.setattr(simulate, "save_figure", keep)
    monkeypatch.setattr(cli.pyplot(), "close", lambda fig: None)   # keep it to measure
    simulate.plot_run(run, str(tmp_path / "arm.png"), "arm law 'ntsm'")
    fig = kept["fig"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle.get_window_extent(renderer)
    top = max(ax.get_window_extent(renderer).y1 for ax in fig.axes if ax.get_visible())
    assert title.y0 >= top   # above every panel
    torque = next(ax for ax in fig.axes if ax.get_ylabel() == "tau [N m]")
    assert torque.get_xlabel() == "t [s]"
    assert any(lbl.get_visible() and lbl.get_text() for lbl in torque.get_xticklabels())
    assert (tmp_path / "arm.png").stat().st_size > 0
