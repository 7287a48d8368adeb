"""Start installed executables as processes and stop them cleanly (no launch needed).

Used by ``demo`` and by the integration tests' harness: an executable is found where
``ros2 run`` finds it (``<prefix>/lib/<pkg>/<exe>``), parameters go in a generated
``--params-file``, and stopping is SIGINT, then SIGTERM, then SIGKILL, each with a deadline.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml


def executable(package: str, name: str) -> Path:
    """Path of an installed executable of ``package`` (what ``ros2 run package name`` runs)."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{package} has no executable {name} at {path}")
    return path


def write_params_file(path: Path, params: Mapping[str, Any], node: str = "/**") -> Path:
    """A ROS 2 parameters YAML file giving ``params`` to ``node`` (default: every node)."""
    path.write_text(yaml.safe_dump({node: {"ros__parameters": dict(params)}}))
    return path


class NodeProcess:
    """One process under supervision; its output goes to ``log_path``."""

    def __init__(self, cmd: list[str], log_path: Path, env: Mapping[str, str] | None = None):
        self.cmd = cmd
        self.log_path = log_path
        self._log = open(log_path, "wb")
        full_env = dict(os.environ)
        if env:
            full_env.update(env)
        self.popen = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                      env=full_env, start_new_session=True)
        self._interrupted_at: float | None = None   # when SIGINT was sent (the stop request)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def signal(self, sig: int) -> None:
        if self.alive():
            self.popen.send_signal(sig)
            if sig == signal.SIGINT and self._interrupted_at is None:
                self._interrupted_at = time.monotonic()

    def kill(self) -> None:
        """SIGKILL, no clean-up (fault injection)."""
        self.signal(signal.SIGKILL)
        self.popen.wait(10)
        self._log.close()

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit code.

        SIGINT is the stop request and is sent once: after an earlier :meth:`signal` (stopping
        several processes at once) this only waits for the rest of ``timeout``. A repeated
        SIGINT is not harmless: the nodes take a late one for a stuck stop, and one landing
        during the interpreter's exit would end it with -2."""
        if self._interrupted_at is None:
            self.signal(signal.SIGINT)
        waits = ((None, (self._interrupted_at or time.monotonic()) + timeout - time.monotonic()),
                 (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0))
        for sig, wait in waits:
            if not self.alive():
                break
            if sig is not None:
                self.popen.send_signal(sig)
            try:
                self.popen.wait(max(wait, 0.0))
            except subprocess.TimeoutExpired:
                continue
        rc = self.popen.wait(5.0)
        if not self._log.closed:
            self._log.close()
        return rc

    def wait(self, timeout: float) -> int:
        return self.popen.wait(timeout)


class ProcessGroup:
    """Starts executables (logs and parameter files in ``workdir``) and stops them all."""

    def __init__(self, workdir: Path):
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.processes: list[NodeProcess] = []

    def start(self, package: str, name: str, *, params: Mapping[str, Any] | None = None,
              remap: Mapping[str, str] | None = None, args: Iterable[str] = (),
              ros_args: bool = True, node_name: str | None = None,
              env: Mapping[str, str] | None = None, label: str | None = None) -> NodeProcess:
        label = label or name
        cmd = [str(executable(package, name)), *args]
        if ros_args:
            cmd.append("--ros-args")
            if node_name:
                cmd += ["-r", f"__node:={node_name}"]
            if params:
                pfile = write_params_file(
                    self.workdir / f"{label}_{len(self.processes)}_params.yaml", params)
                cmd += ["--params-file", str(pfile)]
            for src, dst in (remap or {}).items():
                cmd += ["-r", f"{src}:={dst}"]
        return self._add(cmd, label, env)

    def start_command(self, cmd: list[str], label: str,
                      env: Mapping[str, str] | None = None) -> NodeProcess:
        """Start an arbitrary command (a helper script) under the same supervision."""
        return self._add(cmd, label, env)

    def _add(self, cmd: list[str], label: str, env: Mapping[str, str] | None) -> NodeProcess:
        proc = NodeProcess(cmd, self.workdir / f"{label}_{len(self.processes)}.log", env)
        self.processes.append(proc)
        return proc

    def stop_all(self, at_once: bool = False) -> dict[str, int]:
        """Stop every process still running, the last started first, each one's stop awaited
        before the next (a recorder started first records the others' last messages);
        ``at_once``: the stop requested of all together, then awaited (a run's end, where no
        process waits for another's messages: the stops overlap)."""
        if at_once:
            for p in self.processes:
                p.signal(signal.SIGINT)
        codes = {}
        for p in reversed(self.processes):
            codes[p.log_path.stem] = p.stop() if p.alive() else p.popen.wait(5.0)
        return codes
