"""Session-wide DDS isolation for every integration test.

Runs before any test module imports rclpy: each pytest session gets its own ROS_DOMAIN_ID and
discovery stays on localhost, so parallel sessions (and other ROS users on the machine) never
see each other's topics.
"""

from __future__ import annotations

import os
import random

import pytest

_DOMAIN = str(random.SystemRandom().randint(1, 100) + (os.getpid() % 100))
os.environ["ROS_DOMAIN_ID"] = _DOMAIN
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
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
def procs(tmp_path):
    """Start installed executables; every one still running is stopped at teardown."""
    from harness import ProcessGroup

    group = ProcessGroup(tmp_path)
    try:
        yield group
    finally:
        group.stop_all()
