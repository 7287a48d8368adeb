"""StopFlag: a signal stops the spin loop gracefully; one arriving long after the first (the
graceful stop is stuck) ends the process with the signal's default action."""

from __future__ import annotations

import signal
import subprocess
import sys

CHILD = """
import os, signal, sys, time
from smc_core.node_runtime import StopFlag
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
