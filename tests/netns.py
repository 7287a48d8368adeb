"""Two test hosts on one machine: two network namespaces joined by one veth pair, with fault
injection (packet loss each way, link down/up). Needs root and iproute2/iptables; nothing is
attached to the root namespace and everything is deleted at the end.

DDS in these hosts runs over UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: Fast DDS would
otherwise carry traffic between processes of one machine through shared memory, past the
link under test) with discovery on the subnet.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

SUBNET = "10.231.{n}.0/24"


def available() -> str | None:
    """Why these tests cannot run here, or None."""
    if os.geteuid() != 0:
        return "they need root (network namespaces): run `sudo make test` or CI"
    for tool in ("ip", "iptables"):
        if shutil.which(tool) is None:
            return f"`{tool}` is missing (apt-get install iproute2 iptables)"
    return None


def _run(*cmd: str) -> None:
    subprocess.run(cmd, check=True, capture_output=True, text=True)


class TwoHosts:
    """``robot`` (10.231.N.1) and ``base`` (10.231.N.2), one veth link between them."""

    def __init__(self, tag: int):
        self.tag = tag % 200 + 20
        self.ns = {"robot": f"mmr{self.tag}", "base": f"mmb{self.tag}"}
        self.dev = {"robot": f"vr{self.tag}", "base": f"vb{self.tag}"}
        self.addr = {"robot": f"10.231.{self.tag}.1", "base": f"10.231.{self.tag}.2"}
        self.up()

    def up(self) -> None:
        self.down_all()
        for host in ("robot", "base"):
            _run("ip", "netns", "add", self.ns[host])
        _run("ip", "link", "add", self.dev["robot"], "type", "veth", "peer", "name",
             self.dev["base"])
        for host in ("robot", "base"):
            ns, dev = self.ns[host], self.dev[host]
            _run("ip", "link", "set", dev, "netns", ns)
            _run("ip", "-n", ns, "addr", "add", f"{self.addr[host]}/24", "dev", dev)
            _run("ip", "-n", ns, "link", "set", "lo", "up")
            _run("ip", "-n", ns, "link", "set", dev, "up")
        for host in ("robot", "base"):
            self._routes(host)

    def _mac(self, host: str) -> str:
        out = subprocess.run(["ip", "-n", self.ns[host], "-j", "link", "show", self.dev[host]],
                             capture_output=True, text=True, check=True).stdout
        return json.loads(out)[0]["address"]

    def _routes(self, host: str) -> None:
        """The multicast route of discovery, and the peer's address resolved for good: a
        link set down loses both, and without them the first packets after link-up wait
        for an ARP reply (retried after 1 s if the first request went out too early), which
        would measure the kernel's neighbour table, not the nodes."""
        ns, dev = self.ns[host], self.dev[host]
        peer = "base" if host == "robot" else "robot"
        _run("ip", "-n", ns, "route", "replace", "224.0.0.0/4", "dev", dev)
        _run("ip", "-n", ns, "neigh", "replace", self.addr[peer], "lladdr", self._mac(peer),
             "dev", dev, "nud", "permanent")

    def down_all(self) -> None:
        for ns in self.ns.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)

    def command(self, host: str, cmd: list[str]) -> list[str]:
        """``cmd`` run inside ``host``."""
        return ["ip", "netns", "exec", self.ns[host], *cmd]

    @staticmethod
    def env() -> dict[str, str]:
        return {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}

    def loss(self, fraction: float) -> None:
        """Drop ``fraction`` of the packets leaving each host on the link (each way)."""
        for host in ("robot", "base"):
            _run("ip", "netns", "exec", self.ns[host], "iptables", "-A", "OUTPUT", "-o",
                 self.dev[host], "-m", "statistic", "--mode", "random", "--probability",
                 f"{fraction:.4f}", "-j", "DROP")

    def link(self, up: bool) -> None:
        """The link down (a partition) or up again."""
        _run("ip", "-n", self.ns["robot"], "link", "set", self.dev["robot"],
             "up" if up else "down")
        if up:
            self._routes("robot")

    def dropped(self) -> int:
        """Packets the loss rules dropped so far (both hosts)."""
        total = 0
        for host in ("robot", "base"):
            out = subprocess.run(["ip", "netns", "exec", self.ns[host], "iptables", "-L",
                                  "OUTPUT", "-v", "-n", "-x"], capture_output=True,
                                 text=True).stdout
            for line in out.splitlines():
                parts = line.split()
                if "DROP" in parts and parts[0].isdigit():
                    total += int(parts[0])
        return total

    def close(self) -> None:
        self.down_all()
        leftovers = [n for n in self.ns.values()
                     if Path("/run/netns", n).exists() or Path("/var/run/netns", n).exists()]
        assert not leftovers, leftovers
