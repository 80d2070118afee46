"""`BagWriter`: one MCAP file in rosbag2's (Jazzy) layout, flushed so that a kill loses little.

What the file holds, as ``ros2 bag record -s mcap`` on Jazzy writes it:

- header profile ``"ros2"``; the library string names this module and the mcap version;
- one schema per message type: name ``pkg/msg/Type``, encoding ``"ros2msg"``, data the
  full definition text (`definitions.message_definition`);
- one channel per topic: message encoding ``"cdr"``, metadata ``offered_qos_profiles`` (the
  publisher's QoS as a YAML list, policies named as in rosbag2's metadata version 9) and
  ``topic_type_hash`` (the type's RIHS01 hash);
- messages serialised by ``rclpy.serialization.serialize_message``, with ``log_time`` (when
  received or produced) and ``publish_time`` in integer nanoseconds;
- chunks uncompressed by default, as rosbag2's MCAP plugin writes them (``"zstd"`` and
  ``"lz4"`` can be chosen); unlike rosbag2, chunk CRCs are written, so readers can detect
  corruption;
- at `close`, a metadata record ``"rosbag2"`` with ``serialized_metadata`` (the bag's
  metadata in YAML, version 9), then the summary: schemas, channels, statistics, chunk and
  metadata indexes.

Beyond rosbag2: the node's parameters go into MCAP metadata records named
`PARAMETERS_METADATA_NAME`, one key per parameter, each value JSON-encoded (rosbag2 stores no
parameters). A later record supersedes an earlier one.

Durability: the open chunk is closed and handed to the operating system at most
``flush_interval_s`` (default 1 s) of wall time after its first message (a background thread
does it), and also every ``flush_every`` messages if set. A process killed with SIGKILL
therefore loses only the messages after the last flush; the file then has no summary:
`reader.open_bag` reads what is there and reports the truncation, and
`recover.recover_bag` rewrites it as a complete file. Messages written inside `atomic` are
flushed together or not at all (the node writes each sample's input and outputs so, and a
cut recording then holds whole samples). ``fsync=True`` also syncs the file to disk at each
flush, which only matters for a machine that loses power.

Target: a path ending in ``.mcap`` is written as that single file. Any other path is made a
rosbag2 bag directory, ``<dir>/<dir name>_0.mcap``, with ``<dir>/metadata.yaml`` (version 9)
written at `close`. Neither may exist beforehand, as with ``ros2 bag record``.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml
from mcap import __version__ as MCAP_VERSION
from mcap.writer import CompressionType, Writer
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message

from cylinder_hydro.recording.definitions import (
    message_definition,
    type_description_hash,
    type_name_of,
)

PARAMETERS_METADATA_NAME = "cylinder_hydro.parameters"
"""Name of the MCAP metadata records holding the node's parameters (JSON-encoded values)."""

METADATA_VERSION = 9
"""rosbag2 bag metadata version written (Jazzy's)."""

LIBRARY = f"cylinder_hydro.recording; mcap-python {MCAP_VERSION}"
"""The MCAP header's library string."""

_COMPRESSION = {
    "none": CompressionType.NONE,
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
}
# rosbag2's (and libmcap's) default chunk size, bytes.
_CHUNK_SIZE = 768 * 1024
# rosbag2 writes this starting time for a bag without messages (INT64_MAX ns).
_NO_START = 2**63 - 1


def _duration(duration: Any) -> dict[str, int]:
    """Return an rclpy Duration as rosbag2's ``{sec, nsec}`` mapping."""
    sec, nsec = divmod(duration.nanoseconds, 10**9)
    return {"sec": sec, "nsec": nsec}


def qos_profiles_yaml(profiles: list[QoSProfile]) -> list[dict[str, Any]]:
    """Return QoS profiles in the form of rosbag2's metadata version 9.

    Parameters
    ----------
    profiles : list of rclpy.qos.QoSProfile
        The offered QoS profiles of a topic's publishers.

    Returns
    -------
    list of dict
        One mapping per profile: history, depth, reliability, durability, deadline, lifespan,
        liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions; policies by
        their rmw names (``keep_last``, ``reliable``, ``volatile``, ...), durations as
        ``{sec, nsec}``.
    """
    return [
        {
            "history": p.history.name.lower(),
            "depth": p.depth,
            "reliability": p.reliability.name.lower(),
            "durability": p.durability.name.lower(),
            "deadline": _duration(p.deadline),
            "lifespan": _duration(p.lifespan),
            "liveliness": p.liveliness.name.lower(),
            "liveliness_lease_duration": _duration(p.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": p.avoid_ros_namespace_conventions,
        }
        for p in profiles
    ]


def _dump_yaml(data: Any) -> str:
    """Dump block-style YAML in the key order given, without the final newline (as yaml-cpp)."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False).rstrip("\n")


class _Topic:
    """What the writer keeps about one topic; ``qos`` in the form of `qos_profiles_yaml`."""

    def __init__(self, channel_id: int, type_name: str, qos: list[dict[str, Any]],
                 type_hash: str):
        self.channel_id = channel_id
        self.type_name = type_name
        self.qos = qos
        self.type_hash = type_hash
        self.count = 0


class BagWriter:
    """Write ROS 2 messages to one MCAP file in rosbag2's layout; see the module docstring.

    Thread-safe: `write` may be called from several threads (e.g. executor callbacks).

    Parameters
    ----------
    path : str or Path
        ``*.mcap`` for a single file, anything else for a bag directory. Must not exist.
    compression : {"none", "zstd", "lz4"}
        Chunk compression; ``"none"`` is rosbag2's default.
    flush_interval_s : float or None
        Wall time (s), > 0, after which a chunk with messages is closed and flushed; None
        disables the time-based flush (then only `flush_every`, the chunk size and `close`
        flush).
    flush_every : int or None
        Also flush after this many messages (>= 1) since the last flush; None to disable.
    fsync : bool
        Call ``os.fsync`` at each flush.
    chunk_size : int
        Message bytes after which a chunk is closed regardless of time, at the end of the
        write or `atomic` block that reaches it (rosbag2's default, 768 KiB).

    Attributes
    ----------
    mcap_path : Path
        The MCAP file written.
    bag_directory : Path or None
        The bag directory, or None when writing a single file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        compression: str = "none",
        flush_interval_s: float | None = 1.0,
        flush_every: int | None = None,
        fsync: bool = False,
        chunk_size: int = _CHUNK_SIZE,
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(
                f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}"
            )
        if flush_interval_s is not None and not flush_interval_s > 0.0:
            raise ValueError(f"flush_interval_s must be > 0 s or None, got {flush_interval_s}")
        if flush_every is not None and flush_every < 1:
            raise ValueError(f"flush_every must be >= 1 or None, got {flush_every}")
        target = Path(path)
        if target.suffix == ".mcap":
            self.bag_directory: Path | None = None
            self.mcap_path = target
        else:
            target.mkdir()
            self.bag_directory = target
            self.mcap_path = target / f"{target.name}_0.mcap"
        self._file = open(self.mcap_path, "xb")
        # The mcap writer never closes a chunk by itself (it could, in the middle of an
        # `atomic` block): this class closes it at chunk_size, between blocks.
        self._writer = Writer(
            self._file, chunk_size=2**62, compression=_COMPRESSION[compression]
        )
        self._chunk_size = chunk_size
        self._pending_bytes = 0
        self._writer.start(profile="ros2", library=LIBRARY)
        # The header on disk at once: a writer killed before its first flush leaves an MCAP
        # file with no messages rather than an empty file.
        self._file.flush()
        self._fsync = fsync
        self._flush_every = flush_every
        # Re-entrant: `atomic` holds it around the writes of a group.
        self._lock = threading.RLock()
        self._atomic_depth = 0
        # Wakes the flusher thread when a first unflushed message arrives, and at close.
        self._wake = threading.Condition(self._lock)
        # time.monotonic() of the first message not yet flushed, None when all are.
        self._pending_since: float | None = None
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._count = 0
        self._flushed = 0
        self._start = _NO_START
        self._end = 0
        self._closed = False
        self._flush_error: OSError | None = None
        self._flusher: threading.Thread | None = None
        if flush_interval_s is not None:
            self._flusher = threading.Thread(
                target=self._flush_periodically,
                args=(flush_interval_s,),
                name=f"BagWriter flush {self.mcap_path.name}",
                daemon=True,
            )
            self._flusher.start()

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._count

    @property
    def flushed_count(self) -> int:
        """Messages handed to the operating system so far: what survives a SIGKILL."""
        return self._flushed

    def add_topic(self, topic: str, msg_type: str | type, qos: QoSProfile | None = None) -> None:
        """Declare a topic: registers its schema (once per type) and its channel.

        Parameters
        ----------
        topic : str
            Fully qualified topic name, e.g. ``"/wave_force/first_order"``.
        msg_type : str or type
            ``pkg/msg/Type`` or the rclpy message class.
        qos : rclpy.qos.QoSProfile, optional
            The publisher's offered QoS; ``QoSProfile(depth=10)`` (rclpy's default for
            ``create_publisher(..., 10)``) when omitted.

        Raises
        ------
        ValueError
            If the topic is not fully qualified or was already added.
        DefinitionNotFoundError
            If the type's definition is not installed.
        """
        type_name = msg_type if isinstance(msg_type, str) else type_name_of(msg_type)
        profiles = qos_profiles_yaml([QoSProfile(depth=10) if qos is None else qos])
        self._add_channel(
            topic, type_name, "ros2msg", message_definition(type_name),
            {"offered_qos_profiles": _dump_yaml(profiles),
             "topic_type_hash": type_description_hash(type_name)},
        )

    def add_recorded_topic(self, topic: str, type_name: str, schema_encoding: str,
                           definition: str, metadata: Mapping[str, str]) -> None:
        """Declare a topic as another bag recorded it: its schema and channel metadata as they are.

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        type_name : str
            ``pkg/msg/Type``.
        schema_encoding : str
            ``"ros2msg"`` or ``"ros2idl"``.
        definition : str
            The schema text.
        metadata : mapping of str to str
            The channel metadata (rosbag2: ``offered_qos_profiles``, ``topic_type_hash``).

        Raises
        ------
        ValueError
            If the topic is not fully qualified or was already added.
        """
        self._add_channel(topic, type_name, schema_encoding, definition, dict(metadata))

    def _add_channel(self, topic: str, type_name: str, schema_encoding: str, definition: str,
                     metadata: dict[str, str]) -> None:
        if not topic.startswith("/"):
            raise ValueError(f"topic must be fully qualified (start with '/'), got {topic!r}")
        try:  # for metadata.yaml; a recorded text that is not YAML stays in the channel only
            profiles = yaml.safe_load(metadata.get("offered_qos_profiles") or "[]") or []
        except yaml.YAMLError:
            profiles = []
        with self._lock:
            self._check_open()
            if topic in self._topics:
                raise ValueError(f"topic {topic} was already added")
            if type_name not in self._schemas:
                self._schemas[type_name] = self._writer.register_schema(
                    type_name, schema_encoding, definition.encode()
                )
            channel_id = self._writer.register_channel(
                topic, "cdr", self._schemas[type_name], metadata
            )
            self._topics[topic] = _Topic(
                channel_id, type_name, profiles, metadata.get("topic_type_hash", "")
            )

    def write(
        self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Serialise and write one message.

        Parameters
        ----------
        topic : str
            A topic declared with `add_topic`.
        msg : rclpy message
            An instance of the topic's type.
        log_time_ns : int
            Receive (or production) time, ns since the epoch of the clock used (ROS time).
        publish_time_ns : int, optional
            Publication time (ns); `log_time_ns` when omitted.

        Raises
        ------
        KeyError
            If the topic was not added.
        TypeError
            If the message is not of the topic's type, or a time is not an int.
        ValueError
            If a time is negative (MCAP times are unsigned).
        """
        entry = self._topic(topic)
        if type_name_of(type(msg)) != entry.type_name:
            raise TypeError(
                f"topic {topic} carries {entry.type_name}, got {type(msg).__module__}."
                f"{type(msg).__name__}"
            )
        self.write_serialized(topic, serialize_message(msg), log_time_ns, publish_time_ns)

    def write_serialized(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Write one message already serialised as CDR (e.g. copied from another bag).

        Parameters are those of `write`, with ``data`` the CDR bytes of the topic's type.
        """
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        for name, value in (("log_time_ns", log_time_ns), ("publish_time_ns", publish)):
            if not isinstance(value, int) or isinstance(value, bool):
                raise TypeError(f"{name} must be an int (ns), got {value!r}")
            if value < 0:
                raise ValueError(f"{name} must be >= 0 ns, got {value}")
        with self._lock:
            self._check_open()
            entry = self._topic(topic)
            self._writer.add_message(entry.channel_id, log_time_ns, bytes(data), publish)
            entry.count += 1
            self._count += 1
            self._pending_bytes += len(data)
            self._start = min(self._start, log_time_ns)
            self._end = max(self._end, log_time_ns)
            if self._pending_since is None:
                self._pending_since = time.monotonic()
                self._wake.notify()
            self._flush_if_due()

    @contextmanager
    def atomic(self) -> Iterator[None]:
        """Hold off every flush while the block writes: its messages reach the file together.

        Other threads' writes wait until the block ends. Blocks may nest.
        """
        with self._lock:
            self._atomic_depth += 1
            try:
                yield
            finally:
                self._atomic_depth -= 1
                if not self._closed:
                    self._flush_if_due()

    def write_parameters(self, parameters: Mapping[str, Any]) -> None:
        """Store the node's parameters as a metadata record, flushed at once.

        Parameters
        ----------
        parameters : mapping of str to JSON-serialisable value
            Parameter name to value (bool, int, float, str or lists of them).
        """
        self.write_metadata(
            PARAMETERS_METADATA_NAME,
            {name: json.dumps(value) for name, value in parameters.items()},
        )

    def write_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record, flushed at once (in an `atomic` block, with it).

        Parameters
        ----------
        name : str
            The record's name.
        data : mapping of str to str
            Its key-value pairs.
        """
        with self._lock:
            self._check_open()
            self._writer.add_metadata(name, dict(data))
            if self._atomic_depth == 0:
                self._flush_locked()
            elif self._pending_since is None:
                self._pending_since = time.monotonic()
                self._wake.notify()

    def flush(self) -> None:
        """Close the open chunk and hand everything written to the operating system."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    def close(self) -> None:
        """Flush, write the rosbag2 metadata record and the summary, close the file.

        In a bag directory, ``metadata.yaml`` is then written (atomically). Closing twice
        does nothing.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._wake.notify()
        if self._flusher is not None:
            self._flusher.join()
        with self._lock:
            self._writer.flush()
            metadata = self._bag_metadata()
            self._writer.add_metadata("rosbag2", {"serialized_metadata": _dump_yaml(metadata)})
            self._writer.finish()
            self._file.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
            self._file.close()
            self._flushed = self._count
        if self.bag_directory is not None:
            partial = self.bag_directory / "metadata.yaml.tmp"
            partial.write_text(
                _dump_yaml({"rosbag2_bagfile_information": metadata}) + "\n", encoding="utf-8"
            )
            partial.replace(self.bag_directory / "metadata.yaml")
        if self._flush_error is not None:
            raise OSError(f"periodic flush of {self.mcap_path} failed") from self._flush_error

    def __enter__(self) -> BagWriter:
        """Return the writer itself."""
        return self

    def __exit__(self, *exc_info: object) -> None:
        """Close the writer, also when the block raised: what was written is kept."""
        self.close()

    def _topic(self, topic: str) -> _Topic:
        try:
            return self._topics[topic]
        except KeyError:
            raise KeyError(f"topic {topic} was not added with add_topic") from None

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"BagWriter for {self.mcap_path} is closed")
        if self._flush_error is not None:
            raise OSError(f"periodic flush of {self.mcap_path} failed") from self._flush_error

    def _flush_if_due(self) -> None:
        if self._atomic_depth:
            return
        if self._pending_bytes >= self._chunk_size or (
                self._flush_every is not None
                and self._count - self._flushed >= self._flush_every):
            self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._flushed = self._count
        self._pending_since = None
        self._pending_bytes = 0

    def _flush_periodically(self, interval_s: float) -> None:
        # Sleeps until the first unflushed message is interval_s old, so no message waits
        # longer than that (plus the flush itself) to reach the operating system.
        with self._wake:
            while not self._closed:
                if self._pending_since is None:
                    self._wake.wait()
                    continue
                remaining = self._pending_since + interval_s - time.monotonic()
                if remaining > 0.0:
                    self._wake.wait(remaining)
                    continue
                try:
                    self._flush_locked()
                except OSError as error:
                    self._flush_error = error
                    return

    def _bag_metadata(self) -> dict[str, Any]:
        """Return rosbag2's bag metadata (version 9) for what has been written."""
        duration_ns = self._end - self._start if self._count else 0
        name = self.mcap_path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self._start},
            "message_count": self._count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": topic,
                        "type": entry.type_name,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": entry.qos,
                        "type_description_hash": entry.type_hash,
                    },
                    "message_count": entry.count,
                }
                for topic, entry in self._topics.items()
            ],
            # rosbag2 names only file and message compression here; chunk compression is
            # inside the MCAP file and shows as "" for both, as in its own MCAP bags.
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": self._start},
                    "duration": {"nanoseconds": duration_ns},
                    "message_count": self._count,
                }
            ],
            "custom_data": None,
            "ros_distro": os.environ.get("ROS_DISTRO", ""),
        }
