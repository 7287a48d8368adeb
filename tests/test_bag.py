"""The demo's bag is a rosbag2 MCAP that loses nothing; report, play and record behave."""

from __future__ import annotations

import ast
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from harness import ProcessGroup, udp_only
from mm_bag.record import import_type
from mm_bag.writer import SEPARATOR, BagWriter, QosOffer, TopicInfo
from smc_core import metrics

DURATION = 2.0


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    group = ProcessGroup(out / "proc")
    proc = group.start("mm_bringup", "demo", ros_args=False,
                       args=["--duration", str(DURATION), "--out", str(out), "--name", "t"])
    try:
        rc = proc.wait(timeout=240)
    finally:
        group.stop_all()   # a hung demo stops its own processes on SIGINT
    text = proc.output()
    assert rc == 0, text
    published: dict[str, int] = {}
    for m in re.finditer(r"(?:sim|platform_controller|arm_controller): published (\{.*\})",
                         text):
        published.update(ast.literal_eval(m.group(1)))
    return out / "t" / "t_0.mcap", published, text


def test_demo_prints_report_and_paths(demo_run):
    bag, _, text = demo_run
    assert "### platform controller: law 'smc'" in text and "### arm controller: law 'ntsm'" in text
    assert f"bag:   {bag.parent}" in text
    assert f"look:  open {bag.parent} in Foxglove or Lichtblick with the layout" in text
    for png in ("platform.png", "arm.png"):
        assert (bag.parent / png).stat().st_size > 10_000
    # its output is a file here, not a terminal: the progress goes in lines of their own
    # (no carriage returns piling one line up), the last one saying it is done
    raw = (bag.parent.parent / "proc" / "demo_0.log").read_bytes()   # as written, no newline
    assert b"\r" not in raw                                         # translation
    progress = [line for line in text.splitlines() if line.startswith("  sim t = ")]
    assert progress and progress[-1].endswith(" s wall") and "done in" in progress[-1]


def test_the_bases_largest_tilt_is_the_sims_in_the_log_and_in_the_report(demo_run):
    """The sim's line at exit and the report's ``base`` section (from /odom's orientations in
    the bag) name the same largest tilt: every stepped state is published."""
    from mm_analysis.report import analyse

    bag, _, text = demo_run
    m = re.search(r"sim: maximum tilt of the base ([0-9.]+) rad at t = ([0-9.]+) s", text)
    assert m, text[-3000:]
    result, _ = analyse(bag)
    assert result["base"]["max_tilt"] == pytest.approx(float(m.group(1)), abs=1e-4)
    assert 0.0 < result["base"]["max_tilt"] < 0.1


def test_bag_layout_is_rosbag2_mcap(demo_run):
    bag, _, _ = demo_run
    with open(bag, "rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert summary is not None and summary.statistics is not None
        assert summary.chunk_indexes, "chunked"
        assert summary.statistics.message_count > 0
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            assert re.fullmatch(r"\w+/msg/\w+", schema.name)
        by_name = {s.name: s.data.decode() for s in summary.schemas.values()}
        state_def = by_name["mm_interfaces/msg/SlidingModeState"]
        assert state_def.startswith("# Diagnostic state")
        assert f"{SEPARATOR}\nMSG: std_msgs/Header\n" in state_def
        assert f"{SEPARATOR}\nMSG: builtin_interfaces/Time\n" in state_def
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            offers = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert isinstance(offers, list) and offers
            assert offers[0]["reliability"] in ("reliable", "best_effort")
            assert "topic_type_hash" in ch.metadata
        meta = [r for r in reader.iter_metadata() if r.name == "rosbag2"]
        assert len(meta) == 2   # at open and at close, as rosbag2 writes it
        info = yaml.safe_load(meta[-1].metadata["serialized_metadata"])
        assert info["storage_identifier"] == "mcap" and info["version"] == 9
        assert info["message_count"] == summary.statistics.message_count
        counts = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in info["topics_with_message_count"]}
        assert counts["/joint_states"] == summary.statistics.channel_message_counts[
            next(c.id for c in summary.channels.values() if c.topic == "/joint_states")]


def test_every_published_message_is_in_the_bag_and_decodes_both_ways(demo_run):
    bag, published, _ = demo_run
    assert published["/joint_states"] >= DURATION * 1000
    decoded: dict[str, int] = {}
    with open(bag, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        schemas = {s.id: s.name for s in reader.get_summary().schemas.values()}
        for schema, channel, message, ros_msg in reader.iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic in ("/tf", "/tf_static"):   # derived; tf2_msgs may be missing
                continue
            native = deserialize_message(message.data, import_type(schemas[schema.id]))
            if hasattr(native, "header"):
                assert native.header.stamp.sec == ros_msg.header.stamp.sec
                assert native.header.stamp.nanosec == ros_msg.header.stamp.nanosec
            if channel.topic == "/effort_controller/commands":   # a stamped JointState
                assert list(native.effort) == list(ros_msg.effort) and native.effort
    for topic, n in published.items():
        assert decoded.get(topic, 0) == n, (topic, decoded.get(topic), n)


def _own_metrics(bag: Path, topic: str, threshold: float) -> dict:
    """The report's metrics computed independently from rclpy-deserialized messages."""
    from mm_interfaces.msg import SlidingModeState

    with open(bag, "rb") as fh:
        msgs = [deserialize_message(m.data, SlidingModeState)
                for _s, _c, m in make_reader(fh).iter_messages(topics=[topic])]
    ok = [m for m in msgs if m.status == SlidingModeState.STATUS_OK]
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in ok])
    e = np.array([m.error for m in ok])
    u = np.array([m.output for m in ok])
    return {"rmse": metrics.rmse(t, e), "iae": metrics.iae(t, e), "ise": metrics.ise(t, e),
            "t_conv": metrics.time_to_below(t, e, threshold),
            "chattering": metrics.total_variation_rate(t, u), "effort": metrics.effort(t, u),
            "sat": np.mean(np.array([m.saturated for m in ok], dtype=float), axis=0),
            "steps": len(ok)}


def test_report_json_equals_metrics_computed_from_the_messages(demo_run):
    bag, _, _ = demo_run
    from harness import executable

    out = subprocess.run([str(executable("mm_analysis", "report")), str(bag), "--json",
                          "--no-plots"], capture_output=True, text=True, check=True).stdout
    report = json.loads(out)
    for key, topic, thr in (("arm", "/arm_controller/state", 1e-3),
                            ("platform", "/platform_controller/state", 1e-2)):
        mine, r = _own_metrics(bag, topic, thr), report[key]
        assert r["steps"] == mine["steps"]
        if math.isnan(mine["t_conv"]):
            assert r["t_conv"] is None   # not converged: JSON null
        else:
            assert r["t_conv"] == pytest.approx(mine["t_conv"])
        for i, axis in enumerate(r["axes"].values()):
            for name in ("rmse", "iae", "ise"):
                assert axis[name] == pytest.approx(float(mine[name][i]), rel=1e-12)
        for i, o in enumerate(r["outputs"].values()):
            assert o["chattering"] == pytest.approx(float(mine["chattering"][i]), rel=1e-12)
            assert o["effort"] == pytest.approx(float(mine["effort"][i]), rel=1e-12)
            assert o["saturated_fraction"] == pytest.approx(float(mine["sat"][i]))
    assert report["message_counts"]["/joint_states"] >= DURATION * 1000


def _write_bag(path: Path, n: int, spacing_ns: int) -> None:
    from rclpy.serialization import serialize_message

    w = BagWriter(path)
    w.add_topic(TopicInfo("/play_test", "std_msgs/msg/Float64MultiArray", [QosOffer()]))
    for k in range(n):
        w.write("/play_test", serialize_message(Float64MultiArray(data=[float(k)])),
                1_000_000_000 + k * spacing_ns)
    w.close()


def test_play_republishes_in_order_with_original_spacing(procs, probe, tmp_path):
    bag = tmp_path / "play.mcap"
    _write_bag(bag, 20, 50_000_000)
    arrivals: list[tuple[float, float]] = []
    sub = probe.node.create_subscription(
        Float64MultiArray, "/play_test",
        lambda m: arrivals.append((time.monotonic(), m.data[0])), 100)
    # --delay gives this reader time to match the player's writer (the player itself can
    # only see its writer's side of the match) before message 0 goes out.
    player = procs.start("mm_bag", "play", ros_args=False,
                         args=[str(bag), "--wait-subscribers", "/play_test", "--delay", "3"])
    probe.wait_until(lambda: sub.get_publisher_count() >= 1, 20.0, "the player's publisher")
    probe.wait_until(lambda: len(arrivals) >= 20, 30.0, "20 replayed messages")
    assert player.wait(30) == 0
    assert [v for _, v in arrivals] == [float(k) for k in range(20)]
    t = np.array([a for a, _ in arrivals])
    gaps = np.diff(t)
    # Original spacing 50 ms: the whole replay spans 19 x 50 ms, and nearly every gap is
    # near 50 ms (one scheduling hiccup on a loaded 2-core CI machine is tolerated; a
    # player that ignored spacing would put all 20 within a few ms).
    assert t[-1] - t[0] == pytest.approx(0.95, abs=0.1)
    assert np.median(gaps) == pytest.approx(0.05, abs=0.01)
    assert np.count_nonzero(np.abs(gaps - 0.05) < 0.02) >= 17, gaps


def test_play_rejects_bad_arguments(tmp_path):
    bag = tmp_path / "play.mcap"
    _write_bag(bag, 2, 1_000_000)
    for bad, why in ((["--rate", "0"], "--rate: 0 must be > 0"),
                     (["--delay", "-1"], "--delay: -1 must be >= 0")):
        out = subprocess.run([sys.executable, "-m", "mm_bag.play", str(bag), *bad],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, out
        assert why in out.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_recording_leaves_a_valid_summarized_file(procs, probe, tmp_path, sig):
    bag = tmp_path / "rec.mcap"
    rec = procs.start("mm_bag", "record", ros_args=False,
                      args=["-o", str(bag), "/rec_test"])
    pub = probe.publisher("/rec_test", Float64MultiArray)
    probe.wait_until(lambda: "recording /rec_test" in rec.output(), 30.0, "recorder subscribed")
    probe.wait_for_subscribers("/rec_test", timeout=30.0)
    for k in range(300):
        pub.publish(Float64MultiArray(data=[float(k)]))
    probe.spin(0.2)
    rec.signal(sig)
    assert rec.wait(30) == 0
    with open(bag, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 300
        values = [m.data[0] for *_, m in reader.iter_decoded_messages()]
    assert values == [float(k) for k in range(300)]


def _recording(procs, probe, bag: Path, *args: str):
    """A recorder of /rec_test into ``bag``, subscribed and matched to the probe's publisher
    (over UDP: the tests kill it, :func:`harness.udp_only`)."""
    rec = procs.start("mm_bag", "record", ros_args=False,
                      args=["-o", str(bag), *args, "/rec_test"], env=udp_only(procs.workdir))
    pub = probe.publisher("/rec_test", Float64MultiArray)
    probe.wait_until(lambda: "recording /rec_test" in rec.output(), 30.0, "recorder subscribed")
    probe.wait_for_subscribers("/rec_test", timeout=30.0)
    return rec, pub


def test_sigkill_leaves_readable_chunks_and_overwrite_is_refused(procs, probe, tmp_path):
    from mm_analysis.report import read_messages

    bag = tmp_path / "killed.mcap"
    rec, pub = _recording(procs, probe, bag, "--flush-period", "0.1")
    size0 = bag.stat().st_size
    for k in range(200):
        pub.publish(Float64MultiArray(data=[float(k)]))
    probe.wait_until(lambda: bag.stat().st_size > size0 + 1000, 30.0, "a flushed chunk")
    rec.kill()
    msgs = read_messages(bag)["/rec_test"]
    values = [m.data[0] for _, m in msgs]
    assert values and values == [float(k) for k in range(len(values))]
    # An existing bag is not overwritten.
    again = procs.start("mm_bag", "record", ros_args=False, args=["-o", str(bag)])
    assert again.wait(30) == 2
    assert "exists" in again.output()
    assert math.isfinite(bag.stat().st_size)


def test_unwritable_output_fails_at_start(procs, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    rec = procs.start("mm_bag", "record", ros_args=False,
                      args=["-o", str(blocker / "x.mcap")])
    assert rec.wait(30) == 2
    assert "cannot write" in rec.output()


def test_full_disk_fails_at_start(procs, tmp_path):
    # /dev/full: every write fails with ENOSPC, as on a full disk. The first write (the MCAP
    # header) is flushed at start, so recording never begins.
    full = tmp_path / "full.mcap"
    full.symlink_to("/dev/full")
    rec = procs.start("mm_bag", "record", ros_args=False,
                      args=["-o", str(full), "--overwrite", "--min-free", "0", "/rec_test"])
    assert rec.wait(30) == 2
    assert f"cannot write {full}" in rec.output() and "No space left" in rec.output()
    # Less free space than --min-free: refused before the file is created.
    bag = tmp_path / "nospace.mcap"
    rec = procs.start("mm_bag", "record", ros_args=False,
                      args=["-o", str(bag), "--min-free", "1e12", "/rec_test"])
    assert rec.wait(30) == 2
    assert "MiB free (< --min-free 1e+12 MiB)" in rec.output()
    assert not bag.exists()


def _record_until_it_stops(procs, probe, bag: Path, args: list[str],
                           wrap=lambda cmd: cmd, fill=None) -> tuple[object, int]:
    """Start a recorder on /rec_test (its command line through ``wrap``) and publish 8 kB
    messages until it exits; ``fill()`` after the 50th."""
    from harness import executable

    cmd = wrap([str(executable("mm_bag", "record")), "-o", str(bag),
                "--flush-period", "0.1", "--compression", "none", *args, "/rec_test"])
    rec = procs.start_command(cmd, "record")
    pub = probe.publisher("/rec_test", Float64MultiArray)
    probe.wait_until(lambda: "recording /rec_test" in rec.output(), 30.0, "recorder subscribed")
    probe.wait_for_subscribers("/rec_test", timeout=30.0)
    sent = 0
    payload = [0.0] * 1000
    deadline = time.monotonic() + 60.0
    while rec.alive() and time.monotonic() < deadline:
        payload[0] = float(sent)
        pub.publish(Float64MultiArray(data=payload))
        sent += 1
        if sent == 50 and fill is not None:
            fill()
        probe.spin(0.002)
    assert rec.wait(30) == 1, rec.output()
    return rec, sent


def test_disk_filling_mid_run_stops_with_an_error_and_keeps_the_chunks(procs, probe, tmp_path):
    from mm_analysis.report import read_messages

    # A 400 kB file-size limit stands in for a disk that fills during the run: the write
    # fails (EFBIG, as ENOSPC would), the recorder says so and exits 1; what it flushed before
    # reads back in order.
    bag = tmp_path / "full.mcap"
    rec, sent = _record_until_it_stops(procs, probe, bag, ["--min-free", "0"],
                                       lambda cmd: ["prlimit", "--fsize=400000", *cmd])
    out = rec.output()
    assert "stopped early: writing" in out and "File too large" in out, out
    values = [m.data[0] for _, m in read_messages(bag)["/rec_test"]]
    assert 10 < len(values) < sent
    assert values == [float(k) for k in range(len(values))]


def test_free_space_falling_below_min_free_finishes_the_file(procs, probe, tmp_path):
    """On a file system of its own (a 64 MiB tmpfs in a private mount namespace, so nothing
    else on the machine changes its free space): the recorder starts with about 30 MiB above
    --min-free, then another writer takes 40 MiB; the recorder finishes a complete file
    (summary) and exits 1."""
    import shlex

    from mm_analysis.report import read_messages

    fs, trigger, bag = tmp_path / "fs", tmp_path / "fill", tmp_path / "low.mcap"
    fs.mkdir()

    def wrap(cmd: list[str]) -> list[str]:
        inner = [c.replace(str(bag), str(fs / bag.name)) for c in cmd]
        script = (f"mount -t tmpfs -o size=64m tmpfs {fs} || exit 9; "
                  f"(while [ ! -e {trigger} ]; do sleep 0.02; done; "
                  f"dd if=/dev/zero of={fs}/hog bs=1M count=40 2>/dev/null; sync) & "
                  f"{shlex.join(inner)}; rc=$?; cp {fs / bag.name} {bag}; exit $rc")
        return ["unshare", "--map-root-user", "--mount", "sh", "-c", script]

    rec, sent = _record_until_it_stops(procs, probe, bag, ["--min-free", "34"], wrap,
                                       trigger.touch)
    assert "fell to" in rec.output() and "finishing the file" in rec.output(), rec.output()
    with open(bag, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None            # finished: summary and statistics written
    values = [m.data[0] for _, m in read_messages(bag)["/rec_test"]]
    assert summary.statistics.message_count == len(values) >= 50
    assert values == [float(k) for k in range(len(values))]


def test_recorder_cli_help_runs():
    from harness import executable

    r = subprocess.run([sys.executable, str(executable("mm_bag", "record")), "--help"],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "--overwrite" in r.stdout


# -- rosbag2 Jazzy compatibility ---------------------------------------------------------------
HISTORY = {"keep_last", "keep_all", "system_default", "unknown"}
RELIABILITY = {"reliable", "best_effort", "system_default", "best_available", "unknown"}
DURABILITY = {"volatile", "transient_local", "system_default", "best_available", "unknown"}
LIVELINESS = {"automatic", "manual_by_topic", "system_default", "best_available", "unknown"}


def _uint(v) -> int:
    assert isinstance(v, int) and not isinstance(v, bool) and v >= 0, v
    return v


def _rmw_time(node) -> None:
    assert set(node) == {"sec", "nsec"}
    _uint(node["sec"]), _uint(node["nsec"])


def _qos(node) -> None:
    """``convert<rclcpp::QoS>::decode`` of rosbag2 Jazzy (qos.cpp), version 9: the policies
    as strings (an int history would make it read the node as version 8)."""
    assert node["history"] in HISTORY and node["reliability"] in RELIABILITY
    assert node["durability"] in DURABILITY and node["liveliness"] in LIVELINESS
    _uint(node["depth"])
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        _rmw_time(node[key])
    assert isinstance(node["avoid_ros_namespace_conventions"], bool)


def decode_bag_metadata(node) -> dict:
    """``convert<BagMetadata>::decode`` of rosbag2 Jazzy (yaml.hpp), field by field, with the
    types yaml-cpp's ``as<T>`` accepts: what the MCAP storage plugin does with
    ``serialized_metadata`` and ``ros2 bag info`` with ``metadata.yaml``."""
    assert isinstance(node, dict)
    assert node["version"] == 9
    assert isinstance(node["storage_identifier"], str)
    _uint(node["duration"]["nanoseconds"])
    _uint(node["starting_time"]["nanoseconds_since_epoch"])
    _uint(node["message_count"])
    counts = {}
    for t in node["topics_with_message_count"]:
        tm = t["topic_metadata"]
        for key in ("name", "type", "serialization_format", "type_description_hash"):
            assert isinstance(tm[key], str), key
        assert isinstance(tm["offered_qos_profiles"], list)
        for q in tm["offered_qos_profiles"]:
            _qos(q)
        counts[tm["name"]] = _uint(t["message_count"])
    assert all(isinstance(p, str) for p in node["relative_file_paths"])
    assert isinstance(node["compression_format"], str)
    assert isinstance(node["compression_mode"], str)
    for f in node["files"]:
        assert isinstance(f["path"], str)
        _uint(f["starting_time"]["nanoseconds_since_epoch"])
        _uint(f["duration"]["nanoseconds"]), _uint(f["message_count"])
    assert isinstance(node["custom_data"], dict)
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in node["custom_data"].items())
    assert isinstance(node["ros_distro"], str)
    return counts


def test_the_bag_metadata_decodes_as_rosbag2_jazzy_decodes_it(demo_run):
    bag, published, _ = demo_run
    with open(bag, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        records = [r.metadata["serialized_metadata"] for r in reader.iter_metadata()
                   if r.name == "rosbag2"]
    opened, closed = (yaml.safe_load(r) for r in records)
    assert decode_bag_metadata(opened) == {} and opened["message_count"] == 0
    counts = decode_bag_metadata(closed)
    assert closed["message_count"] == summary.statistics.message_count
    for ch in summary.channels.values():
        assert counts[ch.topic] == summary.statistics.channel_message_counts[ch.id]
    assert closed["relative_file_paths"] == ["t_0.mcap"]
    # metadata.yaml: the same content under rosbag2_bagfile_information.
    on_disk = yaml.safe_load((bag.parent / "metadata.yaml").read_text())
    assert set(on_disk) == {"rosbag2_bagfile_information"}
    assert on_disk["rosbag2_bagfile_information"] == closed
    assert {t: n for t, n in counts.items() if t in published} == published


def test_channels_carry_the_publishers_qos_type_hash_and_send_times(demo_run):
    """The recorder subscribed before the nodes existed: QoS, hash and publish times still
    come from the publishers."""
    bag, _, _ = demo_run
    with open(bag, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        for ch in summary.channels.values():
            offers = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            for q in offers:
                _qos(q)
            # Every publisher the graph reported (DDS does not carry a remote writer's
            # history depth), as rosbag2 records them, not the recorder's placeholder. (The
            # demo's nodes are one per topic; a publisher another test left on the domain,
            # not yet gone from the graph, is one more offer, and a correct one.)
            assert offers and all(q["reliability"] == "reliable" for q in offers), (
                ch.topic, offers)
            assert QosOffer().as_yaml_node() not in offers, (ch.topic, offers)
            assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", ch.metadata["topic_type_hash"]), ch
        delays = [m.log_time - m.publish_time for _s, _c, m in reader.iter_messages()]
    assert min(delays) >= 0 and max(delays) < 30e9
    assert sum(d > 0 for d in delays) > 0.99 * len(delays)   # not a copy of the log time


def test_rosbags_opens_the_bag_directory(demo_run):
    from rosbags.rosbag2 import Reader

    bag, published, _ = demo_run
    with Reader(bag.parent) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        n = sum(1 for _ in reader.messages())
    assert {t: counts[t] for t in published} == published
    assert n == sum(counts.values())
    # #38: its /tf decodes with rosbags' own Jazzy types (tf2_msgs/msg/TFMessage)
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag.parent) as reader:
        tf_conns = [c for c in reader.connections if c.topic in ("/tf", "/tf_static")]
        assert {c.msgtype for c in tf_conns} == {"tf2_msgs/msg/TFMessage"}
        frames = set()
        for conn, _t, raw in reader.messages(connections=tf_conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            frames |= {(t.header.frame_id, t.child_frame_id) for t in msg.transforms}
    assert ("odom", "base_link") in frames and ("base_link", "left_wheel") in frames


def test_the_demo_fails_loudly_when_the_bag_misses_messages():
    from mm_bringup.demo import missing_from_bag

    nodes = ["sim: published {'/joint_states': 5, '/odom': 5, '/clock': 5}",
             "platform_controller: published {'/cmd_vel': 5, '/platform_controller/state': 5}"]
    full = ("record: wrote 25 messages to runs/x: {'/joint_states': 5, '/odom': 5, "
            "'/clock': 5, '/cmd_vel': 5, '/platform_controller/state': 5}")
    assert missing_from_bag(full, nodes) == {}
    short = full.replace("'/cmd_vel': 5", "'/cmd_vel': 3")
    assert missing_from_bag(short, nodes) == {"/cmd_vel": (3, 5)}
    assert missing_from_bag("record: crashed", nodes)["/odom"] == (0, 5)


def test_a_teardown_stuck_after_everything_was_published_is_a_warning_not_a_failure(tmp_path):
    """A node that printed its counts (everything flushed) and then hung in the middleware's
    teardown ends itself after TEARDOWN_LIMIT with exit 1 and its stacks: the demo warns and
    the run stands (its bag is checked against the counts anyway). An exit 1 without the
    counts, or a hang before them, is still a failure."""
    from mm_bringup.demo import stop_all, stuck_teardown

    counts = "arm_controller: published {'/effort_controller/commands': 5}\n"
    stuck = counts + "Timeout (0:00:06)!\nThread 0x1 (most recent call first):\n  File x\n"
    assert stuck_teardown(stuck)
    assert not stuck_teardown(counts) and not stuck_teardown("Timeout (0:00:06)!\n" + counts)
    group = ProcessGroup(tmp_path)
    script = "import sys; sys.stdout.write(sys.argv[1]); sys.exit(1)"
    group.start_command([sys.executable, "-c", "pass"], "record")
    group.start_command([sys.executable, "-c", script, stuck], "arm_controller")
    group.start_command([sys.executable, "-c", script, counts], "platform_controller")
    for p in group.processes:
        p.popen.wait(30)
    assert stop_all(group) == ["platform_controller_2 (exit 1)"]


# -- damaged and foreign files -------------------------------------------------------------------
def _run(module: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
                          text=True, timeout=120)


def test_report_and_play_say_clearly_what_is_no_bag(tmp_path):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    text = tmp_path / "notes.mcap"
    text.write_text("these are my notes\n" * 50)
    nodir = tmp_path / "nobag"
    nodir.mkdir()
    for path, why in ((empty, "is empty"), (text, "is not an MCAP file"),
                      (nodir, "directory without a .mcap file")):
        for module in ("mm_analysis.report", "mm_bag.play"):
            r = _run(module, str(path))
            assert r.returncode == 2, (module, path, r.stdout, r.stderr)
            assert why in r.stderr and "Traceback" not in r.stderr + r.stdout


def test_a_half_bag_is_read_up_to_the_damage_with_a_warning(demo_run, tmp_path):
    bag, _, _ = demo_run
    half = tmp_path / "half.mcap"
    data = bag.read_bytes()
    half.write_bytes(data[:len(data) // 2])
    r = _run("mm_analysis.report", str(half), "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "report: warning:" in r.stderr and "damaged or cut short" in r.stderr
    assert f"of {len(data) // 2} bytes" in r.stderr and "Traceback" not in r.stderr
    assert "### platform controller" in r.stdout
    steps = int(re.search(r"platform controller: law 'smc', (\d+) steps", r.stdout).group(1))
    assert 0.2 * DURATION * 1000 < steps < 0.8 * DURATION * 1000   # half a run, said so


def test_report_exits_non_zero_without_controller_states(tmp_path):
    bag = tmp_path / "other.mcap"
    _write_bag(bag, 3, 1_000_000)
    r = _run("mm_analysis.report", str(bag), "--no-plots")
    assert r.returncode == 1 and "holds no controller states" in r.stderr


def test_play_of_a_sigkilled_recording_replays_everything_flushed(procs, probe, tmp_path):
    from mm_bag.reader import read_bag

    bag = tmp_path / "killed"
    rec, pub = _recording(procs, probe, bag, "--flush-period", "0.1")
    mcap = bag / "killed_0.mcap"
    size0 = mcap.stat().st_size
    for k in range(300):
        pub.publish(Float64MultiArray(data=[float(k)]))
    probe.wait_until(lambda: mcap.stat().st_size > size0 + 2000, 30.0, "a flushed chunk")
    rec.kill()
    assert not (bag / "metadata.yaml").exists()   # never finished
    contents = read_bag(bag)
    assert contents.warnings
    flushed = len(contents.messages)
    assert flushed > 0
    got: list[float] = []
    probe.node.create_subscription(Float64MultiArray, "/rec_test",
                                   lambda m: got.append(m.data[0]), 1000)
    player = procs.start("mm_bag", "play", ros_args=False,
                         args=[str(bag), "--wait-subscribers", "/rec_test", "--delay", "1"])
    probe.wait_until(lambda: not player.alive(), 60.0, "the player to finish")
    assert player.wait(5) == 0, player.output()
    probe.wait_until(lambda: len(got) >= flushed, 10.0, "every flushed message")
    assert got == [float(k) for k in range(flushed)]
    assert "damaged or cut short" in player.output()


def test_play_waits_for_the_subscribers_it_is_told_of(procs, probe, tmp_path):
    bag = tmp_path / "wait.mcap"
    _write_bag(bag, 5, 1_000_000)
    player = procs.start("mm_bag", "play", ros_args=False,
                         args=[str(bag), "--wait-subscribers", "/play_test=2",
                               "--wait-timeout", "2"])
    probe.node.create_subscription(Float64MultiArray, "/play_test", lambda m: None, 10)
    assert player.wait(30) == 1
    assert "still waiting for subscribers: /play_test (1 of 2)" in player.output()
    r = _run("mm_bag.play", str(bag), "--wait-subscribers", "/nope")
    assert r.returncode == 2 and "does not replay: /nope" in r.stderr


def test_play_paced_by_the_bags_clock(procs, probe, tmp_path):
    """A run recorded at a tenth of real time (10 ms of sim time per 100 ms received)
    plays at its sim rate with --pace clock: ten times faster than --pace receive."""
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    bag = tmp_path / "clock.mcap"
    w = BagWriter(bag)
    w.add_topic(TopicInfo("/clock", "rosgraph_msgs/msg/Clock", [QosOffer()]))
    w.add_topic(TopicInfo("/play_test", "std_msgs/msg/Float64MultiArray", [QosOffer()]))
    for k in range(11):
        c = Clock()
        c.clock.nanosec = k * 10_000_000
        w.write("/clock", serialize_message(c), 1_000_000_000 + k * 100_000_000)
        w.write("/play_test", serialize_message(Float64MultiArray(data=[float(k)])),
                1_000_000_001 + k * 100_000_000)
    w.close()
    arrivals: list[float] = []
    sub = probe.node.create_subscription(Float64MultiArray, "/play_test",
                                         lambda m: arrivals.append(time.monotonic()), 100)
    player = procs.start("mm_bag", "play", ros_args=False,
                         args=[str(bag), "--pace", "clock", "--wait-subscribers",
                               "/play_test", "--delay", "2"])
    probe.wait_until(lambda: sub.get_publisher_count() >= 1, 20.0, "the player's publisher")
    probe.wait_until(lambda: len(arrivals) >= 11, 30.0, "11 replayed messages")
    assert player.wait(30) == 0
    assert arrivals[-1] - arrivals[0] == pytest.approx(0.1, abs=0.05)   # not 1.0 s


def test_a_damaged_chunk_is_skipped_with_a_warning_and_the_rest_is_read(tmp_path):
    """A bit flipped inside one chunk's compressed data (a bad copy): report and play name
    the chunk in one warning and read every other chunk; no traceback."""
    from mcap.reader import make_reader

    from mm_bag.reader import read_bag

    bag = tmp_path / "bits.mcap"
    w = BagWriter(bag, chunk_size=4096)
    w.add_topic(TopicInfo("/play_test", "std_msgs/msg/Float64MultiArray", [QosOffer()]))
    from rclpy.serialization import serialize_message

    rng = np.random.default_rng(0)
    for k in range(2000):   # random payloads: chunks that do not compress to nothing
        w.write("/play_test", serialize_message(Float64MultiArray(
            data=rng.normal(size=8).tolist())), 1_000_000_000 + k * 1_000_000)
    w.close()
    with open(bag, "rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    assert len(chunks) > 5
    victim = chunks[len(chunks) // 2]
    data = bytearray(bag.read_bytes())
    data[victim.chunk_start_offset + victim.chunk_length // 2] ^= 0xFF
    bag.write_bytes(bytes(data))
    contents = read_bag(bag)
    assert len(contents.warnings) == 1 and "is damaged and was skipped" in contents.warnings[0]
    assert f"the chunk at byte {victim.chunk_start_offset}" in contents.warnings[0]
    assert 1500 < len(contents.messages) < 2000   # all but that chunk's
    r = _run("mm_bag.play", str(bag), "--rate", "1000")
    assert r.returncode == 0 and "play: warning:" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def _state_bytes(k: int) -> bytes:
    from smc_ros import wire

    return wire.encode_sliding_mode_state(
        k, 1000 * k, "odom", law="ntsm", axis_names=["a", "b"], reference=[0.1 * k, -1.0],
        feedback=[2.0, k / 3], error=[1e-9 * k, 5e-324], error_dot=[-0.0, 7.0],
        sliding_names=["s_a", "s_b"], sliding_variable=[k / 7, 1.5], output_names=["a", "b"],
        output=[3.0, -3.0], output_raw=[4.0, -4.0], saturated=[k % 2 == 0, True],
        status=k % 4, message="m" * (k % 3), task_frame="odom" if k % 2 else "",
        task_names=["x", "y", "z"][:k % 4], task_reference=[0.5] * (k % 4),
        task_feedback=[0.25] * (k % 4), task_error=[k * 1e-3] * (k % 4), task_status=k % 8)


def test_the_bag_reader_reads_a_state_of_its_own_schema_with_the_wire_decoder(tmp_path):
    """``~/state`` of the schema this suite writes: every field as mcap_ros2 decodes it, read
    by the suite's wire decoder (its view's types); a bag whose schema declares other fields
    (an older message: no task_status) is read by mcap_ros2, as that schema says."""
    from mm_bag.reader import decoder, mcap_decoder, read_bag, schema_fields
    from smc_ros import wire

    bag = tmp_path / "states.mcap"
    w = BagWriter(bag)
    topic = "/arm_controller/state"
    w.add_topic(TopicInfo(topic, "mm_interfaces/msg/SlidingModeState", [QosOffer()]))
    for k in range(40):
        w.write(topic, _state_bytes(k), 1_000_000_000 + k)
    w.close()
    contents = read_bag(bag)
    name = contents.types[topic]
    assert schema_fields(contents.schemas[name]) == wire.SLIDING_MODE_STATE_FIELDS
    slow = mcap_decoder(contents, topic)
    read = decoder(contents, topic)
    for m in contents.messages:
        got, want = read(m.data), slow(m.data)
        assert isinstance(got, wire.SlidingModeStateView)
        assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == (
            want.header.stamp.sec, want.header.stamp.nanosec, want.header.frame_id)
        for _, field in wire.SLIDING_MODE_STATE_FIELDS[1:]:
            a, b = getattr(got, field), getattr(want, field)
            assert (list(a) == list(b)) if isinstance(a, tuple) else a == b, field
    # An older schema, without the last field: its decoder, not the wire one.
    text = contents.schemas[name].decode()
    contents.schemas[name] = text.replace("uint8 task_status\n", "", 1).encode()
    assert schema_fields(contents.schemas[name]) == wire.SLIDING_MODE_STATE_FIELDS[:-1]
    old = decoder(contents, topic)(_state_bytes(5)[:-1])
    assert not isinstance(old, wire.SlidingModeStateView)
    assert not hasattr(old, "task_status") and list(old.error) == [5e-9, 5e-324]


def test_a_second_ctrl_c_on_the_demo_still_stops_every_process_and_closes_the_bag(tmp_path):
    """Ctrl-C twice on ``demo`` (as a terminal sends it to its foreground process): exit
    130, no traceback, every child stopped, the bag finished (metadata.yaml) and reported."""
    out = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-m", "mm_bringup.demo", "--duration", "60",
                             "--out", str(out), "--name", "twice"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    logs, mcap = out / "twice" / "logs", out / "twice" / "twice_0.mcap"
    deadline = time.monotonic() + 120.0
    # Running: the recorder flushes a chunk every 0.5 s once the resumed sim steps (a
    # loaded machine may take a while to get there: wait for it, not for a fixed time).
    while not (mcap.exists() and mcap.stat().st_size > 20_000):
        assert time.monotonic() < deadline and proc.poll() is None, "the demo never ran"
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGINT)   # while it stops
    stdout, stderr = proc.communicate(timeout=90)
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stdout + stderr and "Unable to convert" not in stdout + stderr
    assert (out / "twice" / "metadata.yaml").exists(), stderr
    assert "### arm controller" in stdout
    leftover = subprocess.run(["pgrep", "-f", str(logs)], capture_output=True, text=True)
    assert leftover.stdout.strip() == "", "processes left running"


def test_a_latched_topic_published_before_the_recorder_started_is_recorded(procs, probe,
                                                                           tmp_path):
    """`record /robot_description /odom`: the URDF was published once, transient local, before
    the recorder started (as robot_state_publisher and the sim publish it). The recorder takes
    each topic's durability from its publishers (as rosbag2 does), so it is in the bag; /odom,
    asked for by name with no publisher, is named at the end."""
    from std_msgs.msg import String

    from mm_analysis.report import read_messages
    from smc_ros.qos import DESCRIPTION

    urdf = probe.publisher("/robot_description", String, qos=DESCRIPTION)
    urdf.publish(String(data="<robot name='latched'/>"))
    bag = tmp_path / "latched.mcap"
    rec = procs.start("mm_bag", "record", ros_args=False, args=[
        "-o", str(bag), "--flush-period", "0.1", "--compression", "none",
        "/robot_description", "/odom"])
    probe.wait_until(lambda: "matched /robot_description" in rec.output(), 30.0,
                     "the recorder matched to the URDF's publisher")
    probe.wait_until(lambda: b"<robot name='latched'/>" in bag.read_bytes(), 10.0,
                     "the URDF flushed to the bag (uncompressed)")
    rec.signal(signal.SIGINT)
    assert rec.wait(30) == 0, rec.output()
    msgs = read_messages(bag)
    assert [m.data for _, m in msgs["/robot_description"]] == ["<robot name='latched'/>"]
    assert "record: no message on /odom" in rec.output()


def test_the_demo_bag_replays_in_3d(demo_run, tmp_path):
    """#38 item 1, read by an outside reader (mcap_ros2, from the file's schemas alone): the
    demo's bag has /robot_description once, /tf_static with every fixed joint, and /tf with
    every movable joint at every joint state and odom -> base_link at every odometry, stamped
    on the log clock. ``mm_bag tf`` derives the same again from the bag."""
    from mm_bag.tf import main as tf_main
    from mm_description.tf_tree import TfTree

    bag, _, _ = demo_run

    def read(path):
        with open(path, "rb") as fh:
            out: dict[str, list] = {}
            for _s, ch, m, msg in make_reader(fh, decoder_factories=[DecoderFactory()]
                                              ).iter_decoded_messages():
                out.setdefault(ch.topic, []).append((m.log_time, msg))
            return out

    msgs = read(bag)
    assert len(msgs["/robot_description"]) == 1 and len(msgs["/tf_static"]) == 1
    tree = TfTree(msgs["/robot_description"][0][1].data)
    static = {(t.header.frame_id, t.child_frame_id) for t in msgs["/tf_static"][0][1].transforms}
    assert static == {(f.parent, f.child) for f in tree.fixed()} and static
    joints = [(log, m) for log, m in msgs["/tf"] if m.transforms[0].header.frame_id != "odom"]
    odoms = [(log, m) for log, m in msgs["/tf"] if m.transforms[0].header.frame_id == "odom"]
    assert len(joints) == len(msgs["/joint_states"]) and len(odoms) == len(msgs["/odom"])
    movable = {(j.parent, j.child) for j in tree.joints if j.name in tree.movable}
    for log, m in joints + odoms:   # one clock: the viewer plays on log time
        assert {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in m.transforms} \
            == {log}
    assert all({(t.header.frame_id, t.child_frame_id) for t in m.transforms} == movable
               for _, m in joints)
    assert all(m.transforms[0].child_frame_id == "base_link" for _, m in odoms)
    # the layout's 3D panel: the platform's reference path and pose every 0.1 s
    markers = msgs["/platform_controller/markers"]
    assert DURATION * 10 - 1 <= len(markers) <= DURATION * 10 + 2
    assert [m.ns for m in markers[-1][1].markers] == ["reference_path", "reference_pose"]
    copy = tmp_path / "again.mcap"
    copy.write_bytes(bag.read_bytes())
    assert tf_main([str(copy)]) == 0
    again = read(copy)
    def flat(m) -> list[tuple]:   # the decoded objects compare by identity
        return [(t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id,
                 t.child_frame_id, t.transform.translation.x, t.transform.translation.y,
                 t.transform.translation.z, t.transform.rotation.x, t.transform.rotation.y,
                 t.transform.rotation.z, t.transform.rotation.w) for t in m.transforms]

    assert [flat(m) for _, m in again["/tf"]] == [flat(m) for _, m in msgs["/tf"]]
    assert {t: len(v) for t, v in again.items()} == {t: len(v) for t, v in msgs.items()}


def _screenshot(page: Path, fragment: str, out: Path) -> str:
    """Headless Chromium (software WebGL) renders ``page#fragment`` into ``out``; its log."""
    r = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--window-size=800,600", "--virtual-time-budget=4000",
         "--enable-logging=stderr", "--v=0", f"--screenshot={out}",
         f"{page.as_uri()}#{fragment}"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and out.is_file(), r.stderr[-2000:]
    return r.stderr


@pytest.mark.browser
def test_the_demo_runs_3d_page_shows_the_robot_moving(demo_run, tmp_path):
    """#38 item 3: report --html writes view.html, one file that opens from file:// (no
    server, no network); headless Chromium shows the robot at t = 0 and at the run's end in
    visibly different poses, and the page logs no error."""
    from PIL import Image

    bag, _, _ = demo_run
    r = _run("mm_analysis.report", str(bag.parent), "--no-plots", "--html", "--out",
             str(tmp_path))
    assert r.returncode == 0, r.stderr
    page = tmp_path / "view.html"
    assert f"view: {page}" in r.stdout
    html = page.read_text()
    assert "http://" not in html.split("<script>")[0] and "<script src" not in html
    shots = {}
    for t in (0.0, DURATION):
        log = _screenshot(page, f"t={t}", tmp_path / f"t{t}.png")
        console = [line for line in log.splitlines() if ":CONSOLE" in line]
        assert any("viewer: ready" in line for line in console), log[-2000:]
        assert not [line for line in console if "ERROR" in line or "Uncaught" in line], console
        shots[t] = Image.open(tmp_path / f"t{t}.png").convert("RGB")
    for img in shots.values():   # not a blank canvas: the robot's orange arm is in view
        px = np.asarray(img).reshape(-1, 3).astype(int)
        assert len(np.unique(px, axis=0)) > 200
        orange = (px[:, 0] > 200) & (px[:, 1] > 120) & (px[:, 1] < 200) & (px[:, 2] < 120)
        assert orange.sum() > 500
    a, b = (np.asarray(shots[t]).astype(int) for t in (0.0, DURATION))
    changed = np.any(a != b, axis=2).mean()
    assert changed > 0.02, changed   # another pose (and the slider moved)


def test_the_recorder_subscribes_the_urdf_transient_local_before_its_publisher_is_known(
        tmp_path, capsys, paper_urdf):
    """/robot_description is published once, transient local. A subscription made before its
    publisher was known (its type given, or the topic in the graph through its subscribers)
    was volatile (no offer to adapt to) and missed that message when it had gone out before
    the two matched: a demo's bag without the URDF, once in a fresh run. Waiting for the
    publisher instead let joint states in before the URDF (no /tf for them, in the next).
    Now the convention stands in for the offer: transient local; a known publisher's offer
    is followed as before (volatile here), and other topics are volatile."""
    from types import SimpleNamespace

    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile

    from mm_bag import tf as tf_mod
    from mm_bag.record import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    topics = {"/robot_description": "std_msgs/msg/String", "/odom": "nav_msgs/msg/Odometry"}
    try:
        durability = {}
        for offers in ([], [QoSProfile(depth=1)]):
            rec = Recorder.__new__(Recorder)
            rec.get_publishers_info_by_topic = lambda topic, o=offers: (
                [SimpleNamespace(qos_profile=q) for q in o]
                if topic == "/robot_description" else [])
            rec.get_topic_names_and_types = lambda: []
            Recorder.__init__(rec, BagWriter(tmp_path / f"b{len(offers)}.mcap"), topics, 1.0,
                              context=ctx)
            durability[len(offers)] = {t: sub.qos_profile.durability
                                       for t, sub in rec.subscriptions_by_topic.items()}
            if not offers:   # it says when it has the URDF (the demo starts the run then), once
                from rclpy.serialization import serialize_message
                from std_msgs.msg import String

                from mm_bag.record import DESCRIPTION_TAKEN
                rec.tf = tf_mod.TfDeriver()
                capsys.readouterr()
                for _ in range(2):
                    rec._derive("/robot_description", serialize_message(String(data=paper_urdf)),
                                0, 0)
                assert capsys.readouterr().out.count(DESCRIPTION_TAKEN) == 1
            rec.destroy_node()
            rec.writer.close()
        v, tl = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL
        assert durability == {0: {"/robot_description": tl, "/odom": v},
                              1: {"/robot_description": v, "/odom": v}}
    finally:
        rclpy.shutdown(context=ctx)
