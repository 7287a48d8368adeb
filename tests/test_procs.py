"""The process supervisor of ``demo`` and the tests: SIGINT is the stop request, sent once."""

from __future__ import annotations

import signal
import sys
import time

from harness import udp_only, wait_until
from mm_bringup.procs import NodeProcess

# Counts the SIGINTs it gets during a 0.5 s graceful stop, then exits 0.
CHILD = """
import signal, sys, time
got = []
signal.signal(signal.SIGINT, lambda *a: got.append(time.monotonic()))
print("ready", flush=True)
while not got:
    time.sleep(0.01)
print("stopping", flush=True)
time.sleep(0.5)
print(f"sigints {len(got)}", flush=True)
"""


def _wait_for(p: NodeProcess, text: str) -> None:
    wait_until(lambda: text in p.output() or not p.alive(), 30.0, time.sleep, repr(text))
    assert text in p.output(), p.output()


def _start(procs, name: str) -> NodeProcess:
    p = procs.start_command([sys.executable, "-c", CHILD], name)
    _wait_for(p, "ready")
    return p


def test_stop_sends_sigint_once_after_an_earlier_signal(procs):
    p = _start(procs, "signalled")
    p.signal(signal.SIGINT)          # several processes asked to stop at once (demo)
    _wait_for(p, "stopping")         # a repeat now would be a second, separate signal
    assert p.stop(timeout=10.0) == 0
    assert "sigints 1" in p.output()


def test_stop_alone_sends_sigint_and_escalates_after_the_timeout(procs):
    p = _start(procs, "alone")
    t0 = time.monotonic()
    assert p.stop(timeout=10.0) == 0
    assert "sigints 1" in p.output() and time.monotonic() - t0 < 5.0
    q = _start(procs, "slow")
    t0 = time.monotonic()
    assert q.stop(timeout=0.2) == -signal.SIGTERM   # still stopping after 0.2 s: SIGTERM
    assert 0.2 <= time.monotonic() - t0 < 5.0


# A node that says when its participant is up, then runs until SIGINT: a KeyboardInterrupt, or
# rclpy's signal handler ending its context where SIGINT was ignored at start (a test run
# started in the background); a plain sleep would then take the SIGKILL, and a killed
# default node leaves its shared-memory port behind.
NODE = """
import rclpy, time
rclpy.init()
node = rclpy.create_node("udp_only_check")
print("up", flush=True)
try:
    while rclpy.ok():
        time.sleep(0.02)
except KeyboardInterrupt:
    pass
node.destroy_node()
print("stopped", flush=True)
"""


def _shm_ports(pid: int) -> set[str]:
    """The Fast DDS shared-memory ports a process has mapped (its own, alone in the domain)."""
    with open(f"/proc/{pid}/maps") as f:
        return {line.split()[-1] for line in f if "/dev/shm/fastrtps_port" in line}


def test_a_process_started_udp_only_reads_from_no_shared_memory_port(procs):
    """The processes the tests kill run with :func:`harness.udp_only`: with the default
    profile a node alone in the domain opens its own port (the check can fail), with
    ``udp_only`` none."""
    seen = {}
    for label, env in (("default", None), ("udp_only", udp_only(procs.workdir))):
        p = procs.start_command([sys.executable, "-c", NODE], label, env=env)
        _wait_for(p, "up")
        seen[label] = _shm_ports(p.pid)
        assert p.stop() == 0 and "stopped" in p.output(), p.output()
    assert seen["default"] and not seen["udp_only"], seen
