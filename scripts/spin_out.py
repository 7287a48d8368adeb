"""Where the base spins out: the paper robot driven on a steady circle (the command ramped
up over 1 s, then held) with the arm held at a pose, in the simulator alone (no DDS, no
controllers). Prints, for each pose and command, the centre of mass (base_link, from the
stability model), the largest error of the measured yaw rate against the commanded one after
the ramp, and the largest tilt.

A turn's lateral acceleration moves the zero-moment point outward; once it crosses the
diagonal from the inner caster to the outer wheel the inner wheel carries nothing, and one
wheel with frictionless casters holds no yaw: the base spins out, well inside the support
polygon's margins (the traction region, S2b; docs/laws.md, "The spin-out, and why omega's
change is not bounded yet").

    python scripts/spin_out.py                      # the poses and commands measured there
    python scripts/spin_out.py --pose 0 1.6 0 --v 1.5 --omega 1.2 1.4 1.6
"""

from __future__ import annotations

import argparse

import numpy as np

from mm_description.robots import PAPER_ROBOT, urdf_path
from mm_sim_bridge.world import World, WorldConfig
from smc_platform_controller.stability import StabilityModel

POSES = [(1.0, 0.9, 0.4), (0.0, 1.6, 0.0), (-0.5, 1.6, 2.0), (3.14, 1.6, 0.0)]


def drive(q: tuple[float, ...], v: float, omega: float, duration: float = 4.0
          ) -> tuple[float, float]:
    """The largest yaw-rate error after the ramp [rad/s] and the largest tilt [rad]."""
    world = World(WorldConfig(initial_arm=tuple(q)))
    try:
        hold, dt, worst = np.array(q), world.config.dt, 0.0
        for k in range(round(duration / dt)):
            s = min(k * dt, 1.0)
            world.set_wheels(v * s, omega * s)
            world.step(world.hold_torque(hold))
            if k * dt > 1.5:
                worst = max(worst, abs(world.state().twist_body[5] - omega))
        return worst, world.max_tilt[0]
    finally:
        world.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pose", type=float, nargs=3, action="append",
                    help="an arm pose (repeatable; default: four poses)")
    ap.add_argument("--v", type=float, default=1.5)
    ap.add_argument("--omega", type=float, nargs="+", default=[1.0, 1.4, 1.6, 2.0])
    args = ap.parse_args()
    model = StabilityModel(urdf_path(PAPER_ROBOT).read_text(), "base_link",
                           PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)
    for q in args.pose or POSES:
        com = model.margins(dict(zip(PAPER_ROBOT.arm_joints, q, strict=True))).com
        for omega in args.omega:
            err, tilt = drive(tuple(q), args.v, omega)
            print(f"arm {tuple(q)} c = ({com[0]:+.3f}, {com[1]:+.3f}) m, v {args.v} omega "
                  f"{omega} (v omega {args.v * omega:.2f} m/s^2): yaw-rate error up to "
                  f"{err:.2f} rad/s{' SPIN-OUT' if err > 1.0 else ''}, tilt {tilt:.3f} rad")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
