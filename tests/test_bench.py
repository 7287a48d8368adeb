"""``make bench`` still runs: every part of it, with tiny sizes (``--smoke``; its figures mean
nothing, the speed targets are read from a full ``make bench``)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_part_of_the_benchmark_runs():
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "run_all.py"), "--smoke"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    out = r.stdout
    for part in ("1. control-law step time", "2. offline simulators", "3a. DDS floor",
                 "3. closed loop over DDS", "4. realtime mode"):
        assert part in out, part
    assert len(re.findall(r"arm \w+ +median +[0-9.]+ us", out)) == 4
    assert re.search(r"run 1: real-time factor [0-9.]+;", out)
    assert "no latency line" not in out
