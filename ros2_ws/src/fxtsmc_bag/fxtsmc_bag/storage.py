"""Bag folders on disk: a crash-tolerant rosbag2-layout MCAP writer, a reader, and recovery.

Writer: chunks of at most `chunk_bytes` (uncompressed), zstd-compressed, each written straight
to the OS (no user-space buffer) together with its message indexes as soon as it closes, and
closed also when it has been open `chunk_max_age_s`. A killed recorder therefore loses only
the open chunk: at most `chunk_bytes` of messages and at most `chunk_max_age_s` (plus one
polling period of the caller) of recording. `close()` writes the rosbag2 Metadata record, the
summary (schemas, channels, Statistics, chunk indexes, summary offsets) and metadata.yaml.
"""

from __future__ import annotations

import heapq
import os
import struct
import time
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import NamedTuple

import yaml
from mcap import __version__ as MCAP_VERSION
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from fxtsmc_bag import layout

CHUNK_BYTES = 128 * 1024  # open-chunk limit (uncompressed): the crash-loss bound in bytes
CHUNK_MAX_AGE_S = 0.5  # open-chunk age limit: the crash-loss bound in time
LIBRARY = f"fxtsmc-bag (rosbag2_storage_mcap layout), mcap-python/{MCAP_VERSION}"
_READ_ERRORS = (McapError, EOFError, struct.error, ValueError, KeyError, IndexError,
                UnicodeDecodeError, zlib.error, MemoryError, OverflowError)


class BagError(RuntimeError):
    """A bag that cannot be opened, read or written; the message says why and what to do."""


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: rosbag2's TopicMetadata plus the schema text."""

    name: str
    type: str
    offered_qos_profiles: tuple[dict, ...] = ()
    type_description_hash: str = ""
    definition: str = ""
    definition_encoding: str = layout.SCHEMA_ENCODING
    serialization_format: str = layout.MESSAGE_ENCODING

    def channel_metadata(self) -> dict[str, str]:
        return {"offered_qos_profiles": layout.dump_qos_profiles(self.offered_qos_profiles),
                "topic_type_hash": self.type_description_hash}


class BagMessage(NamedTuple):
    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class _DirectFile:
    """A write-only file whose every write reaches the OS at once (survives SIGKILL)."""

    def __init__(self, path: str) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        os.close(self._fd)


def mcap_file_name(folder: str) -> str:
    """rosbag2's name for the first file of a bag folder: `<folder name>_0.mcap`."""
    return f"{os.path.basename(os.path.normpath(folder))}_0.mcap"


class BagWriter:
    """Writes one bag folder: `<name>_0.mcap` in rosbag2's layout, then metadata.yaml."""

    def __init__(self, folder: str, *, chunk_bytes: int = CHUNK_BYTES,
                 chunk_max_age_s: float = CHUNK_MAX_AGE_S, ros_distro: str = layout.ROS_DISTRO,
                 custom_data: dict | None = None, file_name: str | None = None,
                 new_folder: bool = True) -> None:
        if new_folder:
            if os.path.exists(folder):
                raise BagError(f"Output folder '{folder}' already exists.")
            try:
                os.makedirs(folder)
            except OSError as error:
                raise BagError(f"cannot create output folder '{folder}': {error.strerror}") from None
        self.folder = folder
        self.file_name = file_name or mcap_file_name(folder)
        self.ros_distro = ros_distro
        self.custom_data = custom_data
        self._chunk_max_age_s = chunk_max_age_s
        self._file = _DirectFile(os.path.join(folder, self.file_name))
        self._mcap = Writer(self._file, chunk_size=chunk_bytes, compression=CompressionType.ZSTD)
        self._mcap.start(profile=layout.PROFILE, library=LIBRARY)
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self.counts: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._unflushed_since: float | None = None
        self._closed = False

    def add_topic(self, topic: TopicInfo) -> None:
        if topic.name in self._channel_ids:
            return
        if topic.type not in self._schema_ids:
            self._schema_ids[topic.type] = self._mcap.register_schema(
                topic.type, topic.definition_encoding, topic.definition.encode())
        self._channel_ids[topic.name] = self._mcap.register_channel(
            topic.name, topic.serialization_format, self._schema_ids[topic.type],
            topic.channel_metadata())
        self.topics[topic.name] = topic
        self.counts[topic.name] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int = 0) -> None:
        self._mcap.add_message(self._channel_ids[topic], log_time_ns, bytes(data),
                               publish_time_ns or log_time_ns)
        self.counts[topic] += 1
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
        self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
        if self._unflushed_since is None:
            self._unflushed_since = time.monotonic()

    def flush_stale_chunk(self) -> None:
        """Close the open chunk if it holds messages older than `chunk_max_age_s`."""
        if self._unflushed_since is not None and \
                time.monotonic() - self._unflushed_since >= self._chunk_max_age_s:
            # Writer.flush (public since mcap 1.6): closes the open chunk and writes it with its
            # message indexes; _DirectFile has no buffer, so its flush() has nothing to do.
            self._mcap.flush()
            self._unflushed_since = None

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def information(self) -> dict:
        topics = [{**_topic_fields(t), "message_count": self.counts[t.name]}
                  for t in self.topics.values()]
        files = [{"path": self.file_name, "start_ns": self._start_ns or 0,
                  "end_ns": self._end_ns or 0, "message_count": self.message_count}]
        return layout.bag_information(topics=topics, files=files, ros_distro=self.ros_distro,
                                      custom_data=self.custom_data)

    def close(self, *, write_metadata_file: bool = True) -> dict:
        """Finish the MCAP (metadata record, summary) and write metadata.yaml; the information."""
        if self._closed:
            return self.information()
        self._closed = True
        information = self.information()
        self._mcap.add_metadata(layout.METADATA_RECORD_NAME, {
            "serialized_metadata": layout.dump_yaml(information),
            "ROS_DISTRO": self.ros_distro,
        })
        self._mcap.finish()
        self._file.close()
        if write_metadata_file:
            save_metadata_file(self.folder, information)
        return information


def _topic_fields(topic: TopicInfo) -> dict:
    return {"name": topic.name, "type": topic.type,
            "serialization_format": topic.serialization_format,
            "offered_qos_profiles": list(topic.offered_qos_profiles),
            "type_description_hash": topic.type_description_hash}


def save_metadata_file(folder: str, information: dict) -> None:
    path = os.path.join(folder, layout.METADATA_FILE)
    with open(path + ".tmp", "w", encoding="utf-8") as out:
        out.write(layout.metadata_file_text(information))
    os.replace(path + ".tmp", path)


# --- reading -------------------------------------------------------------------------------

@dataclass
class McapContents:
    """What one MCAP file holds, from its summary or, for an unfinished file, from a scan."""

    path: str
    complete: bool
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    start_ns: int = 0
    end_ns: int = 0
    metadata: dict[str, dict] = field(default_factory=dict)
    chunk_count: int = 0
    scanned: bool = False  # read by a scan of the records (no usable summary)
    scanned_messages: list[Message] = field(default_factory=list)  # only when scanned
    good_bytes: int = 0  # scan: end of the last complete record

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def topic_info(self, channel: Channel) -> TopicInfo:
        schema = self.schemas.get(channel.schema_id)
        try:
            profiles = layout.parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
        except (yaml.YAMLError, layout.LayoutError):
            profiles = []
        return TopicInfo(
            name=channel.topic, type=schema.name if schema else "",
            offered_qos_profiles=tuple(profiles),
            type_description_hash=channel.metadata.get("topic_type_hash", ""),
            definition=schema.data.decode(errors="replace") if schema else "",
            definition_encoding=schema.encoding if schema else "",
            serialization_format=channel.message_encoding)


def read_contents(path: str) -> McapContents:
    """The summary of a finished MCAP file, or a scan of an unfinished one."""
    try:
        with open(path, "rb") as stream:
            reader = SeekingReader(stream)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise McapError("no summary")
            contents = McapContents(path, complete=True, header=reader.get_header(),
                                    schemas=dict(summary.schemas), channels=dict(summary.channels))
            stats = summary.statistics
            contents.counts = {cid: stats.channel_message_counts.get(cid, 0) for cid in summary.channels}
            contents.start_ns, contents.end_ns = stats.message_start_time, stats.message_end_time
            contents.chunk_count = stats.chunk_count
            for record in reader.iter_metadata():
                contents.metadata[record.name] = dict(record.metadata)
            return contents
    except OSError as error:
        raise BagError(f"cannot read '{path}': {error.strerror}") from None
    except _READ_ERRORS:
        return scan_contents(path)


def scan_contents(path: str) -> McapContents:
    """Every complete record of a possibly truncated MCAP file, in file order."""
    contents = McapContents(path, complete=False, scanned=True)
    with open(path, "rb") as stream:
        records = StreamReader(stream, emit_chunks=True, record_size_limit=1 << 30).records
        try:
            for record in records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                    contents.chunk_count += 1
                else:
                    inner = [record]
                for item in inner:
                    _take_record(contents, item)
                contents.good_bytes = stream.tell()
                if isinstance(record, Footer):
                    contents.complete = True
                    break
        except _READ_ERRORS:
            pass
    if contents.header is None:
        raise BagError(f"'{path}' is not an MCAP file (or is corrupt from its first bytes)")
    return contents


def _take_record(contents: McapContents, record) -> None:
    if isinstance(record, Header):
        contents.header = record
    elif isinstance(record, Schema):
        contents.schemas[record.id] = record
    elif isinstance(record, Channel):
        contents.channels[record.id] = record
        contents.counts.setdefault(record.id, 0)
    elif isinstance(record, Metadata):
        contents.metadata[record.name] = dict(record.metadata)
    elif isinstance(record, Message) and record.channel_id in contents.channels:
        contents.scanned_messages.append(record)
        contents.counts[record.channel_id] += 1
        first = len(contents.scanned_messages) == 1
        contents.start_ns = record.log_time if first else min(contents.start_ns, record.log_time)
        contents.end_ns = record.log_time if first else max(contents.end_ns, record.log_time)


def iter_file_messages(contents: McapContents, topics: set[str] | None = None) -> Iterator[BagMessage]:
    """Messages of one file in log-time order."""
    if contents.scanned:
        chosen = [m for m in contents.scanned_messages
                  if topics is None or contents.channels[m.channel_id].topic in topics]
        for m in sorted(chosen, key=lambda m: m.log_time):
            yield BagMessage(contents.channels[m.channel_id].topic, m.log_time, m.publish_time, m.data)
        return
    with open(contents.path, "rb") as stream:
        try:
            for _, channel, m in SeekingReader(stream).iter_messages(
                    topics=sorted(topics) if topics is not None else None, log_time_order=True):
                yield BagMessage(channel.topic, m.log_time, m.publish_time, m.data)
        except _READ_ERRORS as error:
            raise BagError(f"'{contents.path}' is corrupt: {error}") from None


# --- bag folders ---------------------------------------------------------------------------

@dataclass
class Bag:
    """An opened bag folder (or a single .mcap file)."""

    folder: str
    files: list[McapContents]
    metadata_file: dict | None  # rosbag2_bagfile_information from metadata.yaml, if any

    @property
    def complete(self) -> bool:
        return all(f.complete for f in self.files)

    @property
    def topics(self) -> list[TopicInfo]:
        seen: dict[str, TopicInfo] = {}
        for contents in self.files:
            for channel in contents.channels.values():
                seen.setdefault(channel.topic, contents.topic_info(channel))
        return list(seen.values())

    @property
    def counts(self) -> dict[str, int]:
        counts = {t.name: 0 for t in self.topics}
        for contents in self.files:
            for cid, n in contents.counts.items():
                counts[contents.channels[cid].topic] += n
        return counts

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def start_ns(self) -> int:
        return min((f.start_ns for f in self.files if f.message_count), default=0)

    @property
    def end_ns(self) -> int:
        return max((f.end_ns for f in self.files if f.message_count), default=0)

    @property
    def size_bytes(self) -> int:
        return sum(os.path.getsize(f.path) for f in self.files)

    @property
    def ros_distro(self) -> str:
        if self.metadata_file and self.metadata_file.get("ros_distro"):
            return str(self.metadata_file["ros_distro"])
        for contents in self.files:
            record = contents.metadata.get(layout.METADATA_RECORD_NAME, {})
            if record.get("ROS_DISTRO"):
                return record["ROS_DISTRO"]
            try:
                serialized = yaml.safe_load(record.get("serialized_metadata", "") or "{}")
                if isinstance(serialized, dict) and serialized.get("ros_distro"):
                    return str(serialized["ros_distro"])
            except yaml.YAMLError:
                pass
        return ""

    def relative_paths(self) -> list[str]:
        return [os.path.relpath(f.path, self.folder) for f in self.files]

    def information(self) -> dict:
        """rosbag2_bagfile_information (v9) describing what the files hold."""
        topics = [{**_topic_fields(t), "message_count": self.counts[t.name]} for t in self.topics]
        files = [{"path": os.path.relpath(f.path, self.folder), "start_ns": f.start_ns,
                  "end_ns": f.end_ns, "message_count": f.message_count} for f in self.files]
        custom = (self.metadata_file or {}).get("custom_data")
        return layout.bag_information(topics=topics, files=files,
                                      ros_distro=self.ros_distro or layout.ROS_DISTRO,
                                      custom_data=custom if isinstance(custom, dict) else None)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """All messages (of `topics`, if given) in log-time order across files."""
        chosen = set(topics) if topics is not None else None
        yield from heapq.merge(*(iter_file_messages(f, chosen) for f in self.files),
                               key=lambda m: m.log_time_ns)


def open_bag(path: str, *, require_complete: bool = True, use_metadata_file: bool = True) -> Bag:
    """Open a bag folder or .mcap file; BagError with the reason if it cannot be used."""
    if not os.path.exists(path):
        raise BagError(f"Bag '{path}' does not exist.")
    if os.path.isfile(path):
        folder, file_paths, metadata = os.path.dirname(path) or ".", [path], None
    else:
        folder, metadata = path, _read_metadata_file(path) if use_metadata_file else None
        file_paths = _bag_file_paths(path, metadata)
    bag = Bag(folder, [read_contents(p) for p in file_paths], metadata)
    if require_complete and not bag.complete:
        broken = [f for f in bag.files if not f.complete]
        raise BagError(
            f"Bag '{path}' is incomplete: {os.path.basename(broken[0].path)} has no summary "
            f"(recording killed, or file truncated/corrupt after byte {broken[0].good_bytes}). "
            f"{sum(f.message_count for f in broken)} messages in complete chunks can be "
            f"recovered with `ros2 bag reindex {path}`.")
    return bag


def _read_metadata_file(folder: str) -> dict | None:
    path = os.path.join(folder, layout.METADATA_FILE)
    if not os.path.exists(path):
        return None
    try:
        with open(path, encoding="utf-8") as meta:
            information = (yaml.safe_load(meta) or {})["rosbag2_bagfile_information"]
        if not isinstance(information, dict):
            raise TypeError
        return information
    except (yaml.YAMLError, KeyError, TypeError, OSError):
        raise BagError(f"'{path}' is not a rosbag2 metadata file; remove it and run "
                       f"`ros2 bag reindex {folder}` to rebuild it") from None


def _bag_file_paths(folder: str, metadata: dict | None) -> list[str]:
    if metadata is not None:
        storage = metadata.get("storage_identifier", layout.STORAGE_IDENTIFIER)
        if storage != layout.STORAGE_IDENTIFIER:
            raise BagError(f"Bag '{folder}' uses storage '{storage}'; only 'mcap' is supported here.")
        relative = metadata.get("relative_file_paths") or []
        if not isinstance(relative, list) or not all(isinstance(p, str) for p in relative):
            raise BagError(f"Bag '{folder}': relative_file_paths in {layout.METADATA_FILE} is not a list of file names.")
        paths = [os.path.join(folder, p) for p in relative]
        missing = [p for p in paths if not os.path.isfile(p)]
        if missing:
            raise BagError(f"Bag '{folder}' lists {missing[0]}, which does not exist.")
        if paths:
            return paths
    paths = sorted(os.path.join(folder, n) for n in os.listdir(folder) if n.endswith(".mcap"))
    if not paths:
        raise BagError(f"'{folder}' holds no metadata.yaml and no .mcap file: not a bag.")
    return paths
