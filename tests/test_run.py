"""StopFlag: a signal stops the spin loop gracefully; one arriving long after the first (the
graceful stop is stuck) ends the process with the signal's default action; once the stop is
done, a repeated SIGINT during the interpreter's exit no longer kills the process."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

CHILD = """
import os, signal, sys, time
from smc_ros.run import StopFlag
flag = StopFlag()
flag.FORCE_AFTER = 0.5
os.kill(os.getpid(), signal.SIGINT)
os.kill(os.getpid(), signal.SIGINT)      # a repeat within FORCE_AFTER: the same stop
print("requested", flag.requested, flush=True)
if sys.argv[1] == "stuck":
    time.sleep(0.7)
    os.kill(os.getpid(), signal.SIGTERM)  # late: the stop is stuck, so the default action
    time.sleep(5)
print("exited normally", flush=True)
"""


def _run(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CHILD, mode], capture_output=True, text=True,
                          timeout=60)


def test_signals_request_a_graceful_stop():
    r = _run("graceful")
    assert r.returncode == 0, r.stderr
    assert "requested True" in r.stdout and "exited normally" in r.stdout


def test_a_late_second_signal_ends_a_stuck_stop():
    r = _run("stuck")
    assert r.returncode == -signal.SIGTERM, (r.returncode, r.stdout, r.stderr)
    assert "requested True" in r.stdout and "exited normally" not in r.stdout


# A process whose interpreter exit takes a while (as DDS and PyBullet teardown do) and gets a
# second SIGINT during it: Python has put back the default action by then.
SLOW_EXIT = """
import os, signal, subprocess, sys, time
class SlowExit:
    def __del__(self):
        time.sleep(1.5)
if sys.argv[1] == "run_node":
    import rclpy
    from smc_ros.run import run_node
    code = run_node(lambda: rclpy.create_node("slow_exit"), argv=[],
                    spin=lambda node, executor, stop: 0)
    assert code == 0
elif sys.argv[1] == "stopflag":
    from smc_ros.run import StopFlag
    flag = StopFlag()   # finishes the stop at exit by itself
else:
    signal.signal(signal.SIGINT, lambda *a: None)   # a plain Python handler
subprocess.Popen(["sh", "-c", f"sleep 0.5; kill -INT {os.getpid()}"])
print("main done", flush=True)
slow = SlowExit()   # deleted in the module teardown, after the signal handlers are gone
"""


def _slow_exit(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SLOW_EXIT, mode], capture_output=True,
                          text=True, timeout=60)


def test_a_repeated_sigint_during_the_exit_kills_unless_the_stop_is_finished():
    r = _slow_exit("plain")
    assert r.returncode == -signal.SIGINT, (r.returncode, r.stderr)   # the hazard is real
    r = _slow_exit("stopflag")
    assert r.returncode == 0, (r.returncode, r.stderr)
    assert "main done" in r.stdout


def test_run_node_finishes_the_stop():
    r = _slow_exit("run_node")
    assert r.returncode == 0, (r.returncode, r.stderr)
    assert "main done" in r.stdout


STUCK_TEARDOWN = """
import re, sys, time
from smc_ros.run import teardown_limit
with teardown_limit(float(sys.argv[1])):
    print("tearing down", flush=True)
    if sys.argv[2] == "stuck":   # native code holding the GIL: no signal handler would run
        re.match(r"(a+)+$", "a" * 64 + "b")
    else:
        time.sleep(0.1)
time.sleep(float(sys.argv[1]) + 0.3)   # a cancelled limit does not fire later
print("done", flush=True)
"""


def test_a_stuck_teardown_ends_with_its_stacks_and_exit_code_1():
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", STUCK_TEARDOWN, "0.5", "stuck"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "done" not in r.stdout, (r.returncode, r.stdout)
    assert "Timeout (0:00:00.500000)!" in r.stderr and "<module>" in r.stderr, r.stderr
    assert time.monotonic() - t0 < 20.0
    r = subprocess.run([sys.executable, "-c", STUCK_TEARDOWN, "0.5", "quick"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "done" in r.stdout and r.stderr == "", (r.returncode, r.stderr)
