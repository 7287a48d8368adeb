"""The controllers' ``~/markers`` (visualization_msgs/MarkerArray) for the 3D viewers: what
each controller aims at, in the odometry's frame (the platform's reference path and pose, the
tool's target), so a 3D replay shows the robot beside its references (#38). Sent at most
every :data:`PERIOD` seconds of input time and only while a reader is matched (a step nobody
watches builds nothing)."""

from __future__ import annotations

from collections.abc import Sequence

from geometry_msgs.msg import Point
from rclpy.node import Node
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from smc_ros import wire
from smc_ros.qos import RELIABLE_PUB

#: Input seconds between two marker arrays.
PERIOD = 0.1


def _color(rgba: Sequence[float]) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def marker(kind: int, ns: str, header: wire.Header, points: Sequence[Sequence[float]],
           rgba: Sequence[float], scale: float, orientation: Sequence[float] | None = None
           ) -> Marker:
    """A marker of ``kind`` (LINE_STRIP: ``points``; SPHERE, ARROW: at ``points[0]``) in the
    input's frame and stamp, kept until the next one replaces it."""
    m = Marker(ns=ns, id=0, type=kind, action=Marker.ADD, frame_locked=False)
    m.header.frame_id = header.frame_id
    m.header.stamp.sec, m.header.stamp.nanosec = header.stamp.sec, header.stamp.nanosec
    m.color = _color(rgba)
    m.pose.orientation.w = 1.0
    if kind == Marker.LINE_STRIP:
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
        m.scale.x = scale
        return m
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in points[0])
    if orientation is not None:
        q = m.pose.orientation
        q.x, q.y, q.z, q.w = (float(v) for v in orientation)
    if kind == Marker.ARROW:
        m.scale.x, m.scale.y, m.scale.z = scale, scale / 5.0, scale / 5.0
    else:
        m.scale.x = m.scale.y = m.scale.z = scale
    return m


class MarkerOutput:
    """``~/markers`` of ``node``: :meth:`due` at an input of time ``t`` says whether to build
    an array now; :meth:`publish` sends it."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self.pub = node.create_output_publisher(MarkerArray, "~/markers", RELIABLE_PUB)
        self._last: float | None = None

    def due(self, t: float) -> bool:
        """Input time ``t`` is a period on from the last look and a reader is matched (the
        time first: the matched count is a middleware call, at every state otherwise, and
        looked at once a period whether a reader was there or not)."""
        if self._last is not None and 0.0 <= t - self._last < PERIOD:
            return False
        self._last = t
        return self.pub.get_subscription_count() > 0

    def publish(self, markers: Sequence[Marker]) -> None:
        self._node.publish(self.pub, MarkerArray(markers=list(markers)))
