"""Session-wide DDS isolation for every integration test.

Runs before any test module imports rclpy: each pytest session gets its own ROS_DOMAIN_ID
(unless one is set) and discovery stays on localhost, so parallel sessions (and other ROS
users on the machine) never see each other's topics; participants announce themselves more
often and reliable writers send heartbeats sooner than Fast DDS's defaults
(tests/fastdds_discovery.xml), so process tests do not wait 3 s for discovery or for a
stopping node's acknowledgements.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

# A domain the user set is honoured (a random one could collide with someone else's on a
# shared host); otherwise one of our own for this session.
_DOMAIN = os.environ.get("ROS_DOMAIN_ID") or str(random.SystemRandom().randint(1, 100)
                                                 + (os.getpid() % 100))
os.environ["ROS_DOMAIN_ID"] = _DOMAIN
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# Fast DDS's default periods cost the process tests seconds each: participants announce
# every 3 s (a missed first announcement delays discovery by that much) and reliable
# writers send heartbeats every 3 s (a stopping node waits that long for its readers'
# acknowledgements). The tests' profile shortens both; a profile the user set is honoured.
if not (os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
        or os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE")):
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(
        Path(__file__).with_name("fastdds_discovery.xml"))
os.environ["PYTHONUNBUFFERED"] = "1"


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return int(os.environ["ROS_DOMAIN_ID"])


@pytest.fixture
def probe():
    """An in-process rclpy node for publishing to and listening on the processes under test."""
    from harness import Probe

    p = Probe()
    try:
        yield p
    finally:
        p.close()


@pytest.fixture
def make_node():
    """``make_node(cls, **params)``: a :class:`inprocess.TestableNode` of ``cls`` with those
    start-up parameters; every one made is closed at teardown."""
    from inprocess import TestableNode

    nodes: list[TestableNode] = []

    def build(cls: type, **params) -> TestableNode:
        node = TestableNode(cls, params)
        nodes.append(node)
        return node

    yield build
    for node in nodes:
        node.close()


@pytest.fixture(scope="session")
def paper_urdf() -> str:
    """The installed URDF of the paper's robot."""
    from mm_description.robots import PAPER_ROBOT, urdf_path

    return urdf_path(PAPER_ROBOT).read_text()


@pytest.fixture(scope="session")
def iiwa_source() -> Path:
    """``kuka_iiwa/model.urdf`` in the pybullet wheel's ``pybullet_data`` (the arm alone)."""
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"


@pytest.fixture(scope="session")
def iiwa_urdf(iiwa_source) -> str:
    return iiwa_source.read_text()


@pytest.fixture
def procs(tmp_path):
    """Start installed executables; every one still running is stopped at teardown."""
    from harness import ProcessGroup

    group = ProcessGroup(tmp_path)
    try:
        yield group
    finally:
        group.stop_all()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed test that started processes shows what each one logged (the tail), so a
    failure seen once in a long loop can be read without running it again."""
    outcome = yield
    report = outcome.get_result()
    group = item.funcargs.get("procs") if hasattr(item, "funcargs") else None
    if report.when != "call" or not report.failed or group is None:
        return
    for proc in group.processes:
        try:
            text = proc.output()
        except OSError as exc:
            text = f"(no log: {exc})"
        report.sections.append((f"log of {proc.log_path.name}", text[-4000:]))


def pytest_collection_modifyitems(config, items):
    """Tests marked ``netns`` (two network namespaces) need root: where they cannot run they
    are deselected, and the terminal summary says so and how to run them (never a silent
    pass)."""
    from netns import available

    why = available()
    if why is None:
        return
    kept = [i for i in items if i.get_closest_marker("netns") is None]
    dropped = [i for i in items if i.get_closest_marker("netns") is not None]
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = kept
        config._mm_netns_note = (f"{len(dropped)} two-host network tests NOT RUN: {why} "
                                 "(pytest -m netns as root runs them)")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    note = getattr(config, "_mm_netns_note", None)
    if note:
        terminalreporter.write_line(note, yellow=True, bold=True)
