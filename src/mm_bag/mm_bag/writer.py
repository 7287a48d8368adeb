"""rosbag2 bags as Jazzy's ``ros2 bag record -s mcap`` writes them (no rclpy).

* a bag directory ``NAME/`` holding ``NAME_0.mcap`` and, once the recording is finished,
  ``metadata.yaml`` (the bag's metadata under ``rosbag2_bagfile_information:``); a path
  ending in ``.mcap`` is written as that one bare file instead;
* MCAP profile ``ros2``; schemas named ``pkg/msg/Type`` with encoding ``ros2msg`` and the full
  concatenated definition (the root ``.msg``, then every nested type after a line of 80 ``=``
  and ``MSG: pkg/Type``); channels with message encoding ``cdr`` and the metadata
  ``offered_qos_profiles`` (a YAML list of the publishers' QoS, version 9 spelling) and
  ``topic_type_hash``;
* a ``rosbag2`` metadata record whose ``serialized_metadata`` is the metadata as one YAML map
  with the version 9 fields at top level (what the MCAP storage plugin decodes), written at
  open and again at close, as rosbag2 does;
* chunked, indexed, with a Statistics record (the ``mcap`` writer's summary).

Log time is the receive time, publish time the sender's; messages keep their own (sim-time)
stamps.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.writer import CompressionType, Writer

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80
ROS_DISTRO = "jazzy"
BAG_VERSION = 9


#: Definitions of types whose package may be missing (the ROS 2 wheels have no tf2_msgs): the
#: root ``.msg`` text; its nested types come from packages that are installed.
KNOWN_DEFINITIONS = {"tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms\n"}


def _msg_text(pkg: str, name: str) -> str:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return (Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg").read_text()
    except (PackageNotFoundError, FileNotFoundError):
        known = KNOWN_DEFINITIONS.get(f"{pkg}/{name}")
        if known is None:
            raise
        return known


def _nested_types(text: str, pkg: str) -> list[str]:
    """``pkg/Type`` of every non-primitive field of a ``.msg`` text, in order."""
    out: list[str] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) < 2 or "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("=")):
            continue   # a constant
        base = re.sub(r"\[.*\]$", "", parts[0])
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if base == "Header":
            full = "std_msgs/Header"
        elif "/" in base:
            full = base.replace("/msg/", "/")
        else:
            full = f"{pkg}/{base}"
        if full not in out:
            out.append(full)
    return out


def message_definition(type_name: str) -> str:
    """The concatenated ``ros2msg`` definition of ``pkg/msg/Type`` (as rosbag2 writes it)."""
    pkg, _, name = type_name.split("/")
    root = _msg_text(pkg, name)
    seen: list[str] = []
    queue = _nested_types(root, pkg)
    texts: dict[str, str] = {}
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.append(dep)
        dpkg, dname = dep.split("/")
        texts[dep] = _msg_text(dpkg, dname)
        queue.extend(t for t in _nested_types(texts[dep], dpkg) if t not in seen)
    parts = [root.rstrip("\n")]
    for dep in seen:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{texts[dep].rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


def _duration(ns: int) -> dict[str, int]:
    return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}


@dataclass
class QosOffer:
    """The parts of a publisher's QoS that rosbag2 records (enum names in lower case)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0x7FFFFFFFFFFFFFFF
    lifespan_ns: int = 0x7FFFFFFFFFFFFFFF
    liveliness: str = "automatic"
    lease_ns: int = 0x7FFFFFFFFFFFFFFF
    avoid_ros_namespace_conventions: bool = False

    def as_yaml_node(self) -> dict[str, Any]:
        return {"history": self.history, "depth": self.depth, "reliability": self.reliability,
                "durability": self.durability, "deadline": _duration(self.deadline_ns),
                "lifespan": _duration(self.lifespan_ns), "liveliness": self.liveliness,
                "liveliness_lease_duration": _duration(self.lease_ns),
                "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions}


def qos_yaml(offers: Iterable[QosOffer]) -> str:
    return yaml.safe_dump([o.as_yaml_node() for o in offers], sort_keys=False)


@dataclass
class TopicInfo:
    name: str
    type: str                       # pkg/msg/Type
    offers: list[QosOffer] = field(default_factory=list)
    type_hash: str = ""
    count: int = 0
    channel_id: int = -1
    #: The channel's metadata as another bag had it (copied as is; else from the above).
    metadata: dict[str, str] | None = None


class BagWriter:
    """A rosbag2 bag (directory, or one ``.mcap`` file). Refuses to overwrite a bag unless
    ``overwrite``; opens the file at construction so an unwritable path fails before
    recording starts."""

    def __init__(self, path: str | os.PathLike, overwrite: bool = False,
                 chunk_size: int = 256 * 1024, compression: str = "zstd"):
        target = Path(path)
        if target.suffix == ".mcap":
            self.directory: Path | None = None
            self.path = target
            existing = [target] if target.exists() else []
        else:
            self.directory = target
            self.path = target / f"{target.name}_0.mcap"
            existing = [f for f in (target / "metadata.yaml", self.path) if f.exists()]
        if existing and not overwrite:
            raise FileExistsError(f"a bag exists at {target} (use --overwrite to replace it)")
        if self.directory is not None and (self.directory / "metadata.yaml").exists():
            (self.directory / "metadata.yaml").unlink()   # rewritten when this one finishes
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: BinaryIO = open(self.path, "wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}[compression]
        self._writer = Writer(self._fh, chunk_size=chunk_size, compression=comp)
        self._writer.start(profile="ros2", library="mm_bag record")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self.first_ns: int | None = None
        self.last_ns = 0
        self.closed = False
        self._write_metadata_record()
        try:
            self._fh.flush()   # a full disk (ENOSPC) or a size limit shows here, not mid-run
        except OSError:
            self._fh.close()
            raise

    @property
    def bag_path(self) -> Path:
        """What a reader opens: the bag directory, or the bare file."""
        return self.directory or self.path

    def add_topic(self, info: TopicInfo) -> TopicInfo:
        if info.name in self.topics:
            return self.topics[info.name]
        if info.type not in self._schemas:
            self._schemas[info.type] = self._writer.register_schema(
                name=info.type, encoding="ros2msg",
                data=message_definition(info.type).encode())
        info.channel_id = self._writer.register_channel(
            topic=info.name, message_encoding="cdr", schema_id=self._schemas[info.type],
            metadata=info.metadata or {"offered_qos_profiles": qos_yaml(info.offers),
                                        "topic_type_hash": info.type_hash})
        self.topics[info.name] = info
        return info

    def write(self, topic: str, data: bytes, log_ns: int, publish_ns: int | None = None) -> None:
        info = self.topics[topic]
        self._writer.add_message(channel_id=info.channel_id, log_time=log_ns, data=data,
                                 publish_time=log_ns if publish_ns is None else publish_ns,
                                 sequence=info.count)
        info.count += 1
        if self.first_ns is None:
            self.first_ns = log_ns
        self.last_ns = max(self.last_ns, log_ns)

    def flush(self) -> None:
        """Close the current chunk and push it to the file (survives a SIGKILL after this)."""
        if not self.closed:
            self._writer.flush()

    def metadata(self) -> dict[str, Any]:
        """The bag's metadata, rosbag2 version 9 (``BagMetadata`` as rosbag2 encodes it)."""
        start = self.first_ns or 0
        duration = max(0, self.last_ns - start)
        total = sum(t.count for t in self.topics.values())
        topics = [{"topic_metadata": {"name": t.name, "type": t.type,
                                      "serialization_format": "cdr",
                                      "offered_qos_profiles": [o.as_yaml_node()
                                                               for o in t.offers],
                                      "type_description_hash": t.type_hash},
                   "message_count": t.count} for t in self.topics.values()]
        return {
            "version": BAG_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total, "topics_with_message_count": topics,
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": {}, "ros_distro": ROS_DISTRO}

    def _write_metadata_record(self) -> None:
        self._writer.add_metadata("rosbag2", {
            "serialized_metadata": yaml.safe_dump(self.metadata(), sort_keys=False)})

    def close(self) -> None:
        """Write the rosbag2 metadata record and the summary (statistics, indexes), then the
        bag directory's ``metadata.yaml``."""
        if self.closed:
            return
        self.closed = True
        try:
            self._write_metadata_record()
            self._writer.finish()
        except BaseException:
            try:
                self._fh.close()
            except OSError:
                pass   # finish()'s own error is the one raised
            raise
        self._fh.close()   # its flush error (a full disk) propagates
        if self.directory is not None:
            (self.directory / "metadata.yaml").write_text(yaml.safe_dump(
                {"rosbag2_bagfile_information": self.metadata()}, sort_keys=False))
