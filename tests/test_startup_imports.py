"""Start-up work happens at start-up: a controller that will build a Pinocchio model from
the robot's URDF imports Pinocchio with the node (0.1-0.2 s here), not in the callback of
the first ``/robot_description``, where it held up the answers to the states arriving then
(a lockstep sim waited for them; on a robot the commands were late). Each case in a fresh
interpreter, so that what the node imported is its own doing."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

BUILD = """
import sys
import rclpy
from rclpy.parameter import Parameter
from {module} import {cls}
ctx = rclpy.Context()
rclpy.init(context=ctx)
before = "pinocchio" in sys.modules
node = {cls}(context=ctx, parameter_overrides=[{overrides}])
print("pinocchio imported:", before, "pinocchio" in sys.modules, flush=True)
node.destroy_node()
rclpy.shutdown(context=ctx)
"""

CASES = {
    "platform, stability on (default)": ("smc_platform_controller.node",
                                         "PlatformControllerNode", "", True),
    "platform, stability off": ("smc_platform_controller.node", "PlatformControllerNode",
                                "Parameter('stability.enabled', value=False)", False),
    "arm, model pinocchio, URDF to come": ("smc_arm_controller.node", "ArmControllerNode",
                                           "Parameter('model', value='pinocchio')", True),
    "arm, table1 (default)": ("smc_arm_controller.node", "ArmControllerNode", "", False),
}


@pytest.mark.parametrize("case", list(CASES))
def test_pinocchio_is_imported_with_the_node_that_will_need_it(case):
    module, cls, overrides, wanted = CASES[case]
    r = subprocess.run([sys.executable, "-c", BUILD.format(module=module, cls=cls,
                                                           overrides=overrides)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    m = re.search(r"^pinocchio imported: (\w+) (\w+)$", r.stdout, re.M)
    assert m, r.stdout
    before, after = m.groups()
    assert before == "False"   # nothing imported it before the node was built
    assert after == str(wanted), r.stdout
