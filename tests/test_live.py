"""#38 item 4: ``ros2 run mm_bringup live`` serves the running robot over the Foxglove
WebSocket protocol: a plain WebSocket client (subprotocol ``foxglove.sdk.v1``) subscribes to
``/tf`` and decodes transforms equal to the sim's ``/odom`` poses, and finds
``/robot_description`` and ``/tf_static`` advertised too."""

from __future__ import annotations

import json
import re
import struct
import time

from geometry_msgs.msg import Twist
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from sim_helpers import resume


def test_a_websocket_client_gets_the_sims_pose_as_tf(procs, probe):
    from websockets.sync.client import connect

    odoms = probe.subscribe("/odom", Odometry)
    vel = probe.publisher("/cmd_vel", Twist)
    sim = procs.start("mm_sim_bridge", "sim", params={
        "mode": "realtime", "dt": 0.01, "start_paused": True, "lockstep_topics": [],
        "command_timeout": 1000.0})
    live = procs.start("mm_bringup", "live", params={"port": 0})
    probe.wait_until(lambda: "live: serving" in live.output(), 30.0, "the live server")
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", live.output()).group(1))
    probe.wait_for_subscribers("/cmd_vel", timeout=30.0)
    probe.wait_for_publishers("/odom", timeout=30.0)
    probe.wait_until(lambda: sim.alive() and "/odom: 2 subscriber(s)" in sim.output(), 30.0,
                     "live's and the probe's /odom readers")
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = 0.4, 0.5
    vel.publish(cmd)
    resume(probe)
    channels: dict[int, dict] = {}
    poses: list[tuple] = []
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                 open_timeout=20) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        subscribed, decode = False, None
        deadline = time.monotonic() + 60.0
        while len(poses) < 50 and time.monotonic() < deadline:
            vel.publish(cmd)
            probe.spin(0.0)
            frame = ws.recv(timeout=5.0)
            if isinstance(frame, str):
                op = json.loads(frame)
                if op.get("op") == "advertise":
                    channels.update({c["id"]: c for c in op["channels"]})
                tf_ids = [i for i, c in channels.items() if c["topic"] == "/tf"]
                if tf_ids and not subscribed:
                    c = channels[tf_ids[0]]
                    decode = DecoderFactory().decoder_for("cdr", Schema(
                        id=1, name=c["schemaName"], encoding="ros2msg",
                        data=c["schema"].encode()))
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": 1, "channelId": tf_ids[0]}]}))
                    subscribed = True
                continue
            assert frame[0] == 1   # message data: subscription id, log time, payload
            sub_id, _log_ns = struct.unpack_from("<IQ", frame, 1)
            assert sub_id == 1
            for t in decode(frame[13:]).transforms:
                if (t.header.frame_id, t.child_frame_id) == ("odom", "base_link"):
                    p, q = t.transform.translation, t.transform.rotation
                    poses.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    topics = {c["topic"] for c in channels.values()}
    assert {"/tf", "/tf_static", "/robot_description", "/joint_states", "/odom"} <= topics
    assert len(poses) >= 50, (len(poses), live.output())
    probe.spin(0.5)
    sent = {(o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z,
             o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z,
             o.pose.pose.orientation.w) for o in odoms}
    assert set(poses) <= sent          # bit for bit the sim's odometry
    assert max(abs(p[0]) + abs(p[1]) for p in poses) > 0.01   # the base drove
