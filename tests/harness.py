"""Helpers for integration tests over real DDS: processes under test and an in-process probe.

* :class:`ProcessGroup` / :class:`RosProcess` start an installed executable
  (``install/<pkg>/lib/<pkg>/<exe>``, as ``ros2 run`` would) with parameters and remappings,
  and stop it cleanly: SIGINT, then SIGTERM, then SIGKILL, each with a deadline.
* :class:`Probe` (:mod:`mm_bringup.probe`, which the demo runs on too) is an rclpy node in
  the test process that publishes, collects messages, and waits for publishers/subscribers/
  first messages with deadlines (never fixed sleeps).
"""

from __future__ import annotations

import os
from pathlib import Path

from mm_bringup.probe import Probe, wait_until
from mm_bringup.procs import NodeProcess, ProcessGroup, executable, write_params_file

__all__ = [
    "NodeProcess",
    "Probe",
    "ProcessGroup",
    "RosProcess",
    "executable",
    "udp_only",
    "wait_until",
    "write_params_file",
]


# Process supervision is the suite's own (also used by ``demo``): one definition.
RosProcess = NodeProcess


#: Inserted into the tests' Fast DDS profile (:func:`udp_only`): UDP on the loopback interface
#: for the participant's data and discovery, and no shared-memory locators of its own.
_UDP_ONLY = """
        <userTransports><transport_id>mm_smc_tests_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>"""
_UDP_METATRAFFIC = """
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>"""
_UDP_TRANSPORT = """
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>mm_smc_tests_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>"""


def udp_only(workdir: Path) -> dict[str, str]:
    """The environment of a process a test kills with SIGKILL: the tests' Fast DDS profile
    (``FASTRTPS_DEFAULT_PROFILES_FILE``) with UDP locators on 127.0.0.1 only, so that the
    process never reads from a shared-memory port and leaves none behind.

    Fast DDS 2.14 (Jazzy's) does not recover such a port when its reader is killed: a
    process started later on the same participant id finds the port unhealthy and replaces
    it, while the writers that were running keep writing into the old one
    (eProsima/Fast-DDS#5053, #4728). The new process then matches every publisher and
    receives nothing from those writers, not even transient-local data. CI saw it once: a
    platform controller restarted after SIGKILL got no message from the sim in 120 s. The
    processes a test kills therefore talk over UDP; their restarts, and every other
    process, keep the transports a user's nodes have (shared memory on one host): with no
    port left behind, a restart on the same participant id opens a fresh one."""
    base = Path(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    text = base.read_text()
    for anchor in ("<profiles>", "<rtps>", "</discovery_config>"):
        if text.count(anchor) != 1:
            raise ValueError(f"{base}: expected one {anchor} to extend (the tests' profile)")
    text = (text.replace("<profiles>", "<profiles>" + _UDP_TRANSPORT)
            .replace("<rtps>", "<rtps>" + _UDP_ONLY)
            .replace("</discovery_config>", "</discovery_config>" + _UDP_METATRAFFIC))
    path = Path(workdir) / "fastdds_udp_only.xml"
    path.write_text(text)
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": str(path)}
