"""Helpers for integration tests over real DDS: processes under test and an in-process probe.

* :class:`ProcessGroup` / :class:`RosProcess` start an installed executable
  (``install/<pkg>/lib/<pkg>/<exe>``, as ``ros2 run`` would) with parameters and remappings,
  and stop it cleanly: SIGINT, then SIGTERM, then SIGKILL, each with a deadline.
* :class:`Probe` (:mod:`mm_bringup.probe`, which the demo runs on too) is an rclpy node in
  the test process that publishes, collects messages, and waits for publishers/subscribers/
  first messages with deadlines (never fixed sleeps).
"""

from __future__ import annotations

from mm_bringup.probe import Probe, wait_until
from mm_bringup.procs import NodeProcess, ProcessGroup, executable, write_params_file

__all__ = [
    "NodeProcess",
    "Probe",
    "ProcessGroup",
    "RosProcess",
    "executable",
    "wait_until",
    "write_params_file",
]


# Process supervision is the suite's own (also used by ``demo``): one definition.
RosProcess = NodeProcess
