"""#38 item 2: the controllers' ``~/markers`` for the 3D viewers: the platform's reference path
and pose, the tool's target, in the odometry's frame, every 0.1 s of input time and only while
a reader is matched."""

from __future__ import annotations

import math

from inprocess import TestableNode, odom_view
from visualization_msgs.msg import Marker, MarkerArray

from mm_interfaces.msg import SlidingModeState
from smc_platform_controller.node import PlatformControllerNode

MARKERS = "/platform_controller/markers"


def test_the_platform_draws_its_reference_path_and_pose_while_watched():
    n = TestableNode(PlatformControllerNode, {"reference.type": "circle", "reference.v_r": 1.0,
                                              "reference.omega_r": 1.0})
    try:
        for k in range(100):          # nobody watching: nothing built
            n.node._on_odom(odom_view(0.001 * k, 0.0, 0.0, 0.0))
        assert not n.out[MARKERS]
        n.node.markers.pub.get_subscription_count = lambda: 1
        for k in range(100, 400):
            n.node._on_odom(odom_view(0.001 * k, 0.0, 0.0, 0.0))
        arrays = n.decoded(MARKERS, MarkerArray)
        assert len(arrays) == 3       # at 0.100, 0.200 and 0.300 s
        states = {round(s.header.stamp.nanosec * 1e-9, 3): s
                  for s in n.decoded("/platform_controller/state", SlidingModeState)}
        for a in arrays:
            path, arrow = a.markers
            t = round(a.markers[0].header.stamp.nanosec * 1e-9, 3)
            assert path.type == Marker.LINE_STRIP and path.header.frame_id == "odom"
            assert len(path.points) == 121
            x_r, y_r, th_r = states[t].reference
            assert arrow.type == Marker.ARROW
            assert math.isclose(arrow.pose.position.x, x_r) and math.isclose(
                arrow.pose.position.y, y_r)
            assert math.isclose(2.0 * math.atan2(arrow.pose.orientation.z,
                                                 arrow.pose.orientation.w), th_r)
            # the path passes through the reference now (on the circle of radius 1)
            assert min(math.hypot(p.x - x_r, p.y - y_r) for p in path.points) < 0.03
    finally:
        n.close()
