"""Reading bags: a rosbag2 bag directory (``metadata.yaml`` and its ``.mcap`` files) or a bare
``.mcap`` file, whole or cut short by a crash (no rclpy).

A complete file is read through its index. A file without a usable summary (a recorder
killed by SIGKILL, a truncated copy) is read record by record up to the damage: every chunk
written before it reads back, and a warning says how much of the file that was. A file that
is no MCAP file at all (empty, text) raises :class:`NotABagError`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

MCAP_MAGIC = b"\x89MCAP0\r\n"


class NotABagError(ValueError):
    """The path is no bag: not an MCAP file, or a directory without one."""


@dataclass
class RawMessage:
    log_ns: int
    publish_ns: int
    topic: str
    data: bytes


@dataclass
class BagContents:
    """What could be read: topics with their type (``pkg/msg/Type``), schema text and channel
    metadata, the messages in log-time order, and a warning per damaged file."""

    files: list[Path]
    types: dict[str, str] = field(default_factory=dict)
    schemas: dict[str, bytes] = field(default_factory=dict)
    channel_metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    messages: list[RawMessage] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    bag_metadata: list[dict] = field(default_factory=list)   # each file's rosbag2 record


def bag_files(path: str | Path) -> list[Path]:
    """The ``.mcap`` files of a bag: a directory's (in ``metadata.yaml`` order, else sorted)
    or the file itself. Raises :class:`NotABagError` with the reason."""
    p = Path(path)
    if p.is_dir():
        meta = p / "metadata.yaml"
        files: list[Path] = []
        if meta.is_file():
            try:
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                files = [p / f for f in info["relative_file_paths"]]
            except (yaml.YAMLError, KeyError, TypeError) as exc:
                raise NotABagError(f"{meta} is no rosbag2 metadata file ({exc})") from None
            files = [f for f in files if f.exists()] or sorted(p.glob("*.mcap"))
        else:
            files = sorted(p.glob("*.mcap"))
        if not files:
            raise NotABagError(f"{p} is a directory without a .mcap file")
    elif p.is_file():
        files = [p]
    else:
        raise NotABagError(f"{p} does not exist")
    for f in files:
        with open(f, "rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            what = "empty" if not head else "not an MCAP file"
            raise NotABagError(f"{f} is {what} (no MCAP magic at its start)")
    return files


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> BagContents:
    """Every message of the bag at ``path`` (on ``topics`` only, when given)."""
    wanted = None if topics is None else set(topics)
    contents = BagContents(files=bag_files(path))
    for f in contents.files:
        _read_file(f, wanted, contents)
    contents.messages.sort(key=lambda m: m.log_ns)
    return contents


def _read_file(path: Path, wanted: set[str] | None, out: BagContents) -> None:
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        try:
            reader = make_reader(fh)
            summary = reader.get_summary()
        except Exception:
            summary = None
        if summary is not None and summary.statistics is not None:
            for schema in summary.schemas.values():
                out.schemas.setdefault(schema.name, schema.data)
            for ch in summary.channels.values():
                if wanted is None or ch.topic in wanted:
                    out.types.setdefault(ch.topic, summary.schemas[ch.schema_id].name)
                    out.channel_metadata.setdefault(ch.topic, dict(ch.metadata))
            for rec in reader.iter_metadata():
                if rec.name == "rosbag2":
                    out.bag_metadata.append(dict(rec.metadata))
            if summary.chunk_indexes:
                _read_chunks(fh, path, summary, wanted, out)
                return
            for _schema, ch, m in reader.iter_messages(topics=None if wanted is None
                                                       else list(wanted)):
                out.messages.append(RawMessage(m.log_time, m.publish_time, ch.topic, m.data))
            return
    _read_linear(path, wanted, out)


def _read_chunks(fh, path: Path, summary, wanted: set[str] | None, out: BagContents) -> None:
    """Chunk by chunk through the summary's index, each checked (its CRC, its compression):
    a damaged chunk (a flipped bit, a bad copy) is skipped with one warning naming what it
    held, and every other chunk is read."""
    from mcap.data_stream import ReadDataStream
    from mcap.reader import breakup_chunk
    from mcap.records import Chunk, Message

    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        try:
            fh.seek(ci.chunk_start_offset + 1 + 8)
            chunk = Chunk.read(ReadDataStream(fh))
            taken = []
            for rec in breakup_chunk(chunk, validate_crc=True):
                if isinstance(rec, Message):
                    ch = summary.channels[rec.channel_id]
                    if wanted is None or ch.topic in wanted:
                        taken.append(RawMessage(rec.log_time, rec.publish_time, ch.topic,
                                                rec.data))
        except Exception as exc:   # a damaged chunk: its CRC, its compressed data
            out.warnings.append(
                f"{path}: the chunk at byte {ci.chunk_start_offset} ({ci.chunk_length} bytes, "
                f"messages logged from {ci.message_start_time * 1e-9:.3f} to "
                f"{ci.message_end_time * 1e-9:.3f} s) is damaged and was skipped "
                f"({type(exc).__name__}); the other chunks are read")
            continue
        out.messages.extend(taken)


def _read_linear(path: Path, wanted: set[str] | None, out: BagContents) -> None:
    """Record by record from the start, up to the first damaged record."""
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    size = path.stat().st_size
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    n = 0
    with open(path, "rb") as fh:
        reader = StreamReader(fh, record_size_limit=size)
        good = 0
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                    out.schemas.setdefault(rec.name, rec.data)
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                    if (wanted is None or rec.topic in wanted) and rec.schema_id in schemas:
                        out.types.setdefault(rec.topic, schemas[rec.schema_id].name)
                        out.channel_metadata.setdefault(rec.topic, dict(rec.metadata))
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is not None and (wanted is None or ch.topic in wanted):
                        out.messages.append(RawMessage(rec.log_time, rec.publish_time,
                                                       ch.topic, rec.data))
                        n += 1
                elif isinstance(rec, Metadata) and rec.name == "rosbag2":
                    out.bag_metadata.append(dict(rec.metadata))
                good = fh.tell()
            return   # complete after all (a summary the indexed reader could not use)
        except Exception as exc:   # the damage: truncation, garbage
            reason = type(exc).__name__
    out.warnings.append(
        f"{path} is damaged or cut short (a crash, a truncated copy): read {n} messages from "
        f"its first {good} of {size} bytes; the {size - good} bytes after that are lost "
        f"({reason})")


def schema_fields(text: bytes | str) -> tuple[tuple[str, str], ...]:
    """The fields ``(type, name)`` a ``ros2msg`` schema declares for its message itself (the
    text before the first ``===`` line, which the definitions it uses follow), comments and
    constants left out."""
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    fields = []
    for line in text.split("\n"):
        if line.startswith("==="):
            break
        words = line.split("#", 1)[0].split()
        if len(words) >= 2 and "=" not in words[1] and (len(words) == 2 or words[2] != "="):
            fields.append((words[0], words[1]))
    return tuple(fields)


def mcap_decoder(contents: BagContents, topic: str):
    """mcap_ros2's decoder of ``topic``'s schema as the bag holds it."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    name = contents.types[topic]
    schema = Schema(id=1, name=name, encoding="ros2msg", data=contents.schemas[name])
    return DecoderFactory().decoder_for("cdr", schema)


def decoder(contents: BagContents, topic: str):
    """A function decoding ``topic``'s bytes to a message object: :func:`mcap_decoder`, or,
    for a controller's ``~/state`` whose schema declares the fields this suite's wire
    decoder reads, that decoder (2.4x faster; bytes it does not read, another
    encapsulation, go to mcap_ros2)."""
    from smc_ros import wire

    name = contents.types[topic]
    slow = mcap_decoder(contents, topic)
    if name not in ("mm_interfaces/msg/SlidingModeState", "mm_interfaces/SlidingModeState") \
            or schema_fields(contents.schemas[name]) != wire.SLIDING_MODE_STATE_FIELDS:
        return slow

    def fast(data: bytes):
        try:
            return wire.decode_sliding_mode_state(data)
        except wire.UnsupportedEncodingError:
            return slow(data)
    return fast
