"""Tests of cylinder_hydro.recording: definitions, BagWriter and open_bag.

Files written by BagWriter are checked by the project's reader and by two independent ones
(rosbags, and the mcap library with CRC validation); the reader is checked on the rosbag2
reference bags in ../shared/ref_bags, on files cut short, on damaged files, and on the file
of a writer killed with SIGKILL.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import StreamReader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from std_msgs.msg import Float64, String

from cylinder_hydro.recording import (
    METADATA_VERSION,
    PARAMETERS_METADATA_NAME,
    BagError,
    BagWriter,
    DefinitionNotFoundError,
    message_definition,
    open_bag,
    type_description_hash,
)
from cylinder_hydro.recording.definitions import DELIMITER

REPO = Path(__file__).resolve().parents[1]
REF_BAGS = REPO.parent / "shared" / "ref_bags"
needs_ref_bags = pytest.mark.skipif(
    not REF_BAGS.is_dir(),
    reason=f"rosbag2 reference bags not found at {REF_BAGS} (../shared beside the repo root)",
)

FLOAT_TOPIC = "/wave_elevation"
WRENCH_TOPIC = "/wave_force/first_order"
DIAG_TOPIC = "/diagnostics"
N = 25
T0 = 1_700_000_000_000_000_000  # ns
DT = 10_000_000  # ns


def _wrench(i: int) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.frame_id = "cylinder"
    msg.header.stamp.sec = 100 + i
    msg.header.stamp.nanosec = 7 * i
    msg.wrench.force.x = 0.25 * i
    msg.wrench.force.z = -1.5 * i
    msg.wrench.torque.y = 1e-3 * i
    return msg


def _diagnostics(i: int) -> DiagnosticArray:
    status = DiagnosticStatus(
        level=DiagnosticStatus.WARN if i % 2 else DiagnosticStatus.OK,
        name="wave_load",
        message=f"step {i}",
        values=[KeyValue(key="panels", value=str(40 + i))],
    )
    return DiagnosticArray(status=[status])


PARAMETERS = {"rho": 1025.0, "radius": 0.5, "mode": "fixed", "panels": [40, 80], "free": False}


def _write_sample_bag(target: Path, **writer_options) -> BagWriter:
    """Write N Float64 and N WrenchStamped messages and N // 5 DiagnosticArray ones."""
    qos = QoSProfile(
        depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
    )
    with BagWriter(target, **writer_options) as writer:
        writer.add_topic(FLOAT_TOPIC, Float64, qos)
        writer.add_topic(WRENCH_TOPIC, WrenchStamped)
        writer.add_topic(DIAG_TOPIC, "diagnostic_msgs/msg/DiagnosticArray")
        writer.write_parameters(PARAMETERS)
        for i in range(N):
            t = T0 + i * DT
            writer.write(FLOAT_TOPIC, Float64(data=0.1 * i), t)
            writer.write(WRENCH_TOPIC, _wrench(i), t + 1, publish_time_ns=t)
            if i % 5 == 0:
                writer.write(DIAG_TOPIC, _diagnostics(i), t + 2)
    return writer


def _expected_messages() -> list[tuple[str, int, object]]:
    """Return (topic, log time, message) in the order written."""
    expected = []
    for i in range(N):
        t = T0 + i * DT
        expected.append((FLOAT_TOPIC, t, Float64(data=0.1 * i)))
        expected.append((WRENCH_TOPIC, t + 1, _wrench(i)))
        if i % 5 == 0:
            expected.append((DIAG_TOPIC, t + 2, _diagnostics(i)))
    return expected


EXPECTED_TYPES = {
    FLOAT_TOPIC: "std_msgs/msg/Float64",
    WRENCH_TOPIC: "geometry_msgs/msg/WrenchStamped",
    DIAG_TOPIC: "diagnostic_msgs/msg/DiagnosticArray",
}
EXPECTED_COUNTS = {FLOAT_TOPIC: N, WRENCH_TOPIC: N, DIAG_TOPIC: (N + 4) // 5}


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory) -> BagWriter:
    """Write a bag directory once for the round-trip tests; return its closed writer."""
    return _write_sample_bag(tmp_path_factory.mktemp("recording") / "sample")


# --- round trip ------------------------------------------------------------------------


def test_round_trip_with_project_reader(sample_bag):
    with open_bag(sample_bag.bag_directory) as bag:
        assert bag.truncation is None
        assert bag.profile == "ros2"
        assert {c.topic: c.type_name for c in bag.channels} == EXPECTED_TYPES
        assert {c.topic: c.message_count for c in bag.channels} == EXPECTED_COUNTS
        assert bag.skipped_channels == ()
        assert bag.parameters == PARAMETERS
        got = [(m.topic, m.log_time_ns, m.message) for m in bag.messages()]
        assert got == _expected_messages()
        wrench_publish = [m.publish_time_ns for m in bag.messages([WRENCH_TOPIC])]
        assert wrench_publish == [T0 + i * DT for i in range(N)]


def test_single_file_target_has_no_metadata_yaml(tmp_path):
    writer = _write_sample_bag(tmp_path / "run.mcap")
    assert writer.bag_directory is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]
    with open_bag(tmp_path / "run.mcap") as bag:
        assert bag.message_count == sum(EXPECTED_COUNTS.values())


@pytest.mark.parametrize("target", ["directory", "mcap file"])
def test_round_trip_with_rosbags_reader(sample_bag, target):
    path = sample_bag.bag_directory if target == "directory" else sample_bag.mcap_path
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == EXPECTED_TYPES
        assert {c.topic: c.msgcount for c in reader.connections} == EXPECTED_COUNTS
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    expected = _expected_messages()
    assert [(topic, t) for topic, t, _ in got] == [(topic, t) for topic, t, _ in expected]
    assert [_plain(m) for _, _, m in got] == [_plain(m) for _, _, m in expected]


def _plain(message) -> tuple:
    """Return the fields these tests set, from an rclpy or a rosbags message alike."""
    if hasattr(message, "data"):
        return (message.data,)
    if hasattr(message, "wrench"):
        stamp, wrench = message.header.stamp, message.wrench
        return (message.header.frame_id, stamp.sec, stamp.nanosec, wrench.force.x,
                wrench.force.z, wrench.torque.y)  # fmt: skip
    [status] = message.status
    # rclpy holds a 'byte' field as bytes of length 1, rosbags as an int.
    level = status.level if isinstance(status.level, int) else ord(status.level)
    return (level, status.name, status.message, [(v.key, v.value) for v in status.values])


def test_file_passes_mcap_validation(sample_bag):
    with sample_bag.mcap_path.open("rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        seeking = list(reader.iter_messages())
        stream.seek(0)
        # The linear pass checks every record's framing and each chunk's CRC up to the footer.
        records = list(StreamReader(stream, validate_crcs=True).records)
    assert header.profile == "ros2"
    assert header.library.startswith("cylinder_hydro.recording")
    assert summary is not None
    stats = summary.statistics
    assert stats.message_count == sum(EXPECTED_COUNTS.values()) == len(seeking)
    assert stats.message_start_time == T0
    assert stats.message_end_time == T0 + (N - 1) * DT + 1
    counts = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
    assert counts == EXPECTED_COUNTS
    assert {s.name: s.encoding for s in summary.schemas.values()} == {
        t: "ros2msg" for t in EXPECTED_TYPES.values()
    }
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert summary.schemas[channel.schema_id].name == EXPECTED_TYPES[channel.topic]
    assert sum(1 for r in records if isinstance(r, Footer)) == 1
    # rosbag2's default: chunks, uncompressed.
    assert summary.chunk_indexes
    assert all(ci.compression == "" for ci in summary.chunk_indexes)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_compressed_chunks_round_trip(tmp_path, compression):
    writer = _write_sample_bag(tmp_path / "bag", compression=compression, flush_every=7)
    with writer.mcap_path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert {ci.compression for ci in summary.chunk_indexes} == {compression}
    assert len(summary.chunk_indexes) > 1
    with open_bag(tmp_path / "bag") as bag:
        assert [(m.topic, m.log_time_ns, m.message) for m in bag.messages()] == (
            _expected_messages()
        )
    with AnyReader([tmp_path / "bag"]) as reader:
        assert sum(c.msgcount for c in reader.connections) == sum(EXPECTED_COUNTS.values())


def test_metadata_yaml_is_rosbag2_version_9(sample_bag):
    directory = sample_bag.bag_directory
    info = yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == METADATA_VERSION == 9
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["sample_0.mcap"] == [f["path"] for f in info["files"]]
    assert (
        info["message_count"] == sum(EXPECTED_COUNTS.values()) == info["files"][0]["message_count"]
    )
    assert info["starting_time"]["nanoseconds_since_epoch"] == T0
    assert info["duration"]["nanoseconds"] == (N - 1) * DT + 1
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in topics.items()} == EXPECTED_COUNTS
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for name, entry in topics.items():
        meta = entry["topic_metadata"]
        assert meta["type"] == EXPECTED_TYPES[name]
        assert meta["serialization_format"] == "cdr"
        # rosbags computes the RIHS01 hash from its own copy of the Jazzy types.
        assert meta["type_description_hash"] == jazzy.hash_rihs01(meta["type"])
    [float_qos] = topics[FLOAT_TOPIC]["topic_metadata"]["offered_qos_profiles"]
    assert float_qos["history"] == "keep_last"
    assert float_qos["depth"] == 5
    assert float_qos["reliability"] == "best_effort"
    assert float_qos["durability"] == "volatile"
    # The same metadata, as rosbag2 keeps it inside the MCAP file too.
    with open_bag(sample_bag.mcap_path) as bag:
        assert yaml.safe_load(bag.metadata["rosbag2"]["serialized_metadata"]) == info
        stored = bag.channel(FLOAT_TOPIC).metadata
    assert yaml.safe_load(stored["offered_qos_profiles"]) == [float_qos]
    assert (
        stored["topic_type_hash"] == topics[FLOAT_TOPIC]["topic_metadata"]["type_description_hash"]
    )


def test_parameters_record_holds_json_strings(sample_bag):
    with sample_bag.mcap_path.open("rb") as stream:
        records = [
            m for m in make_reader(stream).iter_metadata() if m.name == PARAMETERS_METADATA_NAME
        ]
    assert [r.metadata for r in records] == [
        {
            "rho": "1025.0",
            "radius": "0.5",
            "mode": '"fixed"',
            "panels": "[40, 80]",
            "free": "false",
        }
    ]


def test_writer_closes_on_exception_in_with_block(tmp_path):
    with pytest.raises(RuntimeError, match="stop"), BagWriter(tmp_path / "x.mcap") as writer:
        writer.add_topic(FLOAT_TOPIC, Float64)
        writer.write(FLOAT_TOPIC, Float64(data=2.0), 5)
        raise RuntimeError("stop")
    with open_bag(tmp_path / "x.mcap") as bag:
        assert bag.truncation is None
        assert [m.message.data for m in bag.messages()] == [2.0]


def test_writer_rejects_misuse(tmp_path):
    (tmp_path / "taken").mkdir()
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / "taken")
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "a.mcap", compression="gzip")
    with BagWriter(tmp_path / "b.mcap") as writer:
        with pytest.raises(ValueError, match="fully qualified"):
            writer.add_topic("wave_elevation", Float64)
        writer.add_topic(FLOAT_TOPIC, Float64)
        with pytest.raises(ValueError, match="already added"):
            writer.add_topic(FLOAT_TOPIC, Float64)
        with pytest.raises(KeyError, match="not added"):
            writer.write("/other", Float64(data=1.0), 1)
        with pytest.raises(TypeError, match="carries std_msgs/msg/Float64"):
            writer.write(FLOAT_TOPIC, String(data="x"), 1)
        with pytest.raises(TypeError, match="int"):
            writer.write(FLOAT_TOPIC, Float64(data=1.0), 1.5)
        with pytest.raises(ValueError, match=">= 0"):
            writer.write(FLOAT_TOPIC, Float64(data=1.0), -1)
        with pytest.raises(DefinitionNotFoundError, match="test_msgs"):
            writer.add_topic("/strings", "test_msgs/msg/Strings")
    with pytest.raises(ValueError, match="closed"):
        writer.write(FLOAT_TOPIC, Float64(data=1.0), 1)
    with open_bag(tmp_path / "b.mcap") as bag:
        assert bag.message_count == 0


# --- definitions -----------------------------------------------------------------------


def _sections(definition: str) -> list[tuple[str, str]]:
    """Split a ros2msg definition into (type, text): the root first, with type ""."""
    parts = definition.split(f"\n{DELIMITER}\nMSG: ")
    sections = [("", parts[0])]
    for part in parts[1:]:
        name, _, text = part.partition("\n")
        sections.append((name, text))
    return sections


def test_definition_nests_types_depth_first_in_sorted_order():
    sections = _sections(message_definition("geometry_msgs/msg/WrenchStamped"))
    assert [name for name, _ in sections] == [
        "",
        "geometry_msgs/Wrench",
        "geometry_msgs/Vector3",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ]
    share = Path(sys.prefix) / "share"
    files = ["geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/Wrench"]
    files += ["geometry_msgs/msg/Vector3", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"]
    assert [text for _, text in sections] == [(share / f"{f}.msg").read_text() for f in files]


@pytest.mark.parametrize(
    "type_name",
    [
        "std_msgs/msg/Float64",
        "geometry_msgs/msg/WrenchStamped",
        "diagnostic_msgs/msg/DiagnosticArray",
    ],
)
def test_definition_is_complete_for_an_independent_parser(type_name):
    # rosbags parses the text into types on its own; their hash must be the installed one.
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(message_definition(type_name), type_name))
    assert store.hash_rihs01(type_name) == type_description_hash(type_name)
    assert type_description_hash(type_name).startswith("RIHS01_")


def test_missing_definitions_raise_clear_errors():
    with pytest.raises(DefinitionNotFoundError, match="package 'test_msgs' is not installed"):
        message_definition("test_msgs/msg/Strings")
    with pytest.raises(DefinitionNotFoundError, match=r"std_msgs/msg/NoSuchType.*does not exist"):
        message_definition("std_msgs/msg/NoSuchType")
    with pytest.raises(DefinitionNotFoundError, match="not a ROS type name"):
        message_definition("Float64")


@needs_ref_bags
def test_schema_equals_rosbag2s_for_std_msgs_string(tmp_path):
    ref = open_bag(REF_BAGS / "talker")
    with ref:
        ours_target = tmp_path / "talker_copy"
        with BagWriter(ours_target) as writer:
            writer.add_topic("/topic", String)
            for message in ref.messages(["/topic"]):
                writer.write_serialized("/topic", message.data, message.log_time_ns)
        ref_schema = ref.channel("/topic").definition
    with open_bag(ours_target) as ours:
        assert ours.channel("/topic").definition == ref_schema
        assert ours.channel("/topic").schema_encoding == "ros2msg"
    with AnyReader([ours_target]) as reader:
        texts = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert texts == [f"Hello, world! {i}" for i in range(10)]


def _fake_prefix(root: Path, definition: str, root_type: str) -> Path:
    """Install the sections of a rosbag2 schema as .msg files of an ament prefix under root."""
    for name, text in _sections(definition):
        package, _, type_ = (name or root_type).replace("/msg/", "/").partition("/")
        (root / "share" / package / "msg").mkdir(parents=True, exist_ok=True)
        (root / "share" / package / "msg" / f"{type_}.msg").write_text(text)
        index = root / "share" / "ament_index" / "resource_index" / "packages"
        index.mkdir(parents=True, exist_ok=True)
        (index / package).touch()
    return root


@needs_ref_bags
@pytest.mark.parametrize(
    ("bag", "type_name"),
    [("cdr_test", "test_msgs/msg/Arrays"), ("talker", "rcl_interfaces/msg/Log")],
)
def test_definition_rebuilds_rosbag2_schema_from_its_files(tmp_path, bag, type_name):
    # Given the .msg files rosbag2 had (recovered from its schema), the same text comes out:
    # which nested types, their order, names and separators are rosbag2's.
    with open_bag(REF_BAGS / bag) as ref:
        [channel] = [c for c in ref.channels if c.type_name == type_name]
    prefix = _fake_prefix(tmp_path, channel.definition, type_name)
    assert len(_sections(channel.definition)) > 1
    assert message_definition(type_name, prefixes=[prefix]) == channel.definition


@needs_ref_bags
def test_layout_matches_rosbag2_jazzy_bag(sample_bag):
    ref_path = REF_BAGS / "bag_with_topics_and_service_events"
    with open_bag(ref_path) as ref, open_bag(sample_bag.bag_directory) as ours:
        assert ours.profile == ref.profile == "ros2"
        for theirs in ref.channels:
            assert theirs.message_encoding == "cdr" and theirs.schema_encoding == "ros2msg"
            assert set(theirs.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        for mine in ours.channels:
            assert mine.message_encoding == "cdr" and mine.schema_encoding == "ros2msg"
            assert set(mine.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert set(yaml.safe_load(ref.metadata["rosbag2"]["serialized_metadata"])) == set(
            yaml.safe_load(ours.metadata["rosbag2"]["serialized_metadata"])
        )


# --- reference bags --------------------------------------------------------------------


def _metadata_counts(directory: Path) -> dict[str, int]:
    info = yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }


@needs_ref_bags
@pytest.mark.parametrize("bag", ["talker", "cdr_test", "bag_with_topics_and_service_events"])
def test_reference_bags_open_and_list_channels(bag):
    with open_bag(REF_BAGS / bag) as opened:
        assert opened.truncation is None
        assert {c.topic: c.message_count for c in opened.channels} == _metadata_counts(
            REF_BAGS / bag
        )
        assert opened.message_count == sum(1 for _ in opened.messages())


@needs_ref_bags
def test_reference_talker_deserialises():
    with open_bag(REF_BAGS / "talker") as bag:
        assert bag.skipped_channels == ()
        strings = [m.message.data for m in bag.messages(["/topic"])]
        logs = [m.message for m in bag.messages(["/rosout"])]
        times = [m.log_time_ns for m in bag.messages()]
    assert strings == [f"Hello, world! {i}" for i in range(10)]
    assert [log.msg for log in logs] == [f"Publishing: 'Hello, world! {i}'" for i in range(10)]
    assert times == sorted(times) and times[0] == 1585866235112411371


@needs_ref_bags
def test_reference_bags_report_what_cannot_be_replayed():
    with open_bag(REF_BAGS / "cdr_test") as bag:
        reasons = {c.topic: c.skip_reason for c in bag.skipped_channels}
        message = next(iter(bag.messages(["/test_topic"])))
        with pytest.raises(BagError, match="test_msgs/msg/BasicTypes is not importable"):
            _ = message.message
    missing = "is not importable: No module named 'test_msgs'"
    assert reasons == {
        "/array_topic": f"type test_msgs/msg/Arrays {missing}",
        "/test_topic": f"type test_msgs/msg/BasicTypes {missing}",
    }
    assert len(message.data) > 0
    with open_bag(REF_BAGS / "bag_with_topics_and_service_events") as bag:
        channels = {c.topic: c for c in bag.channels}
    events = {t for t, c in channels.items() if c.service_event}
    assert events == {"/test_service1/_service_event", "/test_service2/_service_event"}
    for topic in events:
        assert (
            channels[topic].skip_reason == "service-event channel (test_msgs/srv/BasicTypes_Event)"
        )
    assert "not importable" in channels["/test_topic1"].skip_reason
    assert "not importable" in channels["/events/write_split"].skip_reason


# --- truncation, damage, SIGKILL -------------------------------------------------------


def _chunked_file(path: Path, per_chunk: int = 5, count: int = 40) -> list[tuple[int, int]]:
    """Write `count` Float64 messages, `per_chunk` per chunk; return (start, length) of chunks."""
    with BagWriter(path, flush_every=per_chunk, flush_interval_s=None) as writer:
        writer.add_topic(FLOAT_TOPIC, Float64)
        for i in range(count):
            writer.write(FLOAT_TOPIC, Float64(data=float(i)), T0 + i)
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


def test_truncated_file_yields_whole_chunks_before_the_cut(tmp_path):
    full = tmp_path / "full.mcap"
    chunks = _chunked_file(full)
    assert len(chunks) == 8
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    for k, (start, length) in enumerate(chunks):
        for end, expected in ((start + length, 5 * (k + 1)), (start + length - 1, 5 * k)):
            cut.write_bytes(data[:end])
            with open_bag(cut) as bag:
                assert bag.truncated
                assert bag.truncation == (
                    f"cut.mcap: truncated after {expected} messages "
                    "(no summary: the writer did not close the file)"
                )
                values = [m.message.data for m in bag.messages()]
                assert bag.message_count == expected
            assert values == [float(i) for i in range(expected)]


@pytest.mark.parametrize(
    ("damage", "match"),
    [
        ("empty", "not a readable MCAP file"),
        ("garbage", "not a readable MCAP file: InvalidMagic"),
        ("cut in header", "not a readable MCAP file"),
        ("chunk bytes flipped", "damaged chunk: CRCValidationError"),
        ("summary bytes flipped", "damaged summary"),
        ("middle chunk of unclosed file flipped", "damaged record"),
    ],
)
def test_damaged_files_raise_one_line_bag_error(tmp_path, damage, match):
    full = tmp_path / "full.mcap"
    chunks = _chunked_file(full)
    data = bytearray(full.read_bytes())
    start, length = chunks[3]
    if damage == "empty":
        data = bytearray()
    elif damage == "garbage":
        data = bytearray(random.Random(6).randbytes(4000))
    elif damage == "cut in header":
        data = data[:20]
    elif damage == "chunk bytes flipped":
        data[start + length // 2] ^= 0xFF
    elif damage == "summary bytes flipped":
        data[_summary_start(full) + 30] ^= 0xFF
    else:
        data = data[: chunks[-1][0] + 10]
        data[start + length // 2] ^= 0xFF
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    with pytest.raises(BagError, match=match) as raised:
        with open_bag(damaged) as bag:
            for _ in bag.messages():
                pass
    assert "\n" not in str(raised.value)


def _summary_start(path: Path) -> int:
    with path.open("rb") as stream:
        records = list(StreamReader(stream).records)
    [footer] = [r for r in records if isinstance(r, Footer)]
    return footer.summary_start


def test_unreadable_paths_raise_bag_error(tmp_path):
    with pytest.raises(BagError, match="no such file or directory"):
        open_bag(tmp_path / "absent.mcap")
    (tmp_path / "empty_dir").mkdir()
    with pytest.raises(BagError, match="no metadata.yaml and no .mcap file"):
        open_bag(tmp_path / "empty_dir")
    sqlite = tmp_path / "sqlite_bag"
    sqlite.mkdir()
    (sqlite / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n"
        "  relative_file_paths: [sqlite_bag_0.db3]\n"
    )
    with pytest.raises(BagError, match="storage 'sqlite3' is not supported"):
        open_bag(sqlite)


def test_time_flush_reaches_disk_without_further_writes(tmp_path):
    path = tmp_path / "live.mcap"
    with BagWriter(path, flush_interval_s=0.05) as writer:
        writer.add_topic(FLOAT_TOPIC, Float64)
        writer.write(FLOAT_TOPIC, Float64(data=3.0), 11)
        deadline = time.monotonic() + 10.0
        while writer.flushed_count == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert writer.flushed_count == 1
        with open_bag(path) as live:
            writer.write(FLOAT_TOPIC, Float64(data=4.0), 12)
            writer.flush()
            # The bag holds what was on disk when it was opened, not what came after.
            assert live.truncated
            assert [(m.log_time_ns, m.message.data) for m in live.messages()] == [(11, 3.0)]


_CHILD = """
import sys, time
from std_msgs.msg import Float64
from cylinder_hydro.recording import BagWriter

path, policy = sys.argv[1], sys.argv[2]
if policy == "count":
    options = {"flush_every": 20, "flush_interval_s": None}
else:
    options = {"flush_interval_s": 0.05}
writer = BagWriter(path, **options)
writer.add_topic("/wave_elevation", Float64)
reported = 0
i = 0
stop = time.monotonic() + 60.0  # never outlive a failed test by long
while time.monotonic() < stop:
    writer.write("/wave_elevation", Float64(data=float(i)), 1_000_000 * i)
    i += 1
    if writer.flushed_count != reported:
        reported = writer.flushed_count
        print(reported, flush=True)
    time.sleep(0.001)
"""


@pytest.mark.parametrize(("policy", "target"), [("count", "run.mcap"), ("time", "run_bag")])
def test_sigkilled_writer_keeps_every_flushed_message(tmp_path, policy, target):
    path = tmp_path / target
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    )
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(path), policy],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    reports = []
    try:
        while len(reports) < 4 or reports[-1] < 100:
            line = child.stdout.readline()
            assert line, f"writer child exited early with code {child.poll()}"
            reports.append(int(line))
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=30)
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    if policy == "count":
        assert reports[:4] == [20, 40, 60, 80]
    assert not (tmp_path / target / "metadata.yaml").exists()
    with open_bag(path) as bag:
        assert bag.truncated
        values = [m.message.data for m in bag.messages()]
        times = [m.log_time_ns for m in bag.messages()]
    assert len(values) >= reports[-1]
    assert bag.message_count == len(values)
    assert values == [float(i) for i in range(len(values))]
    assert times == [1_000_000 * i for i in range(len(values))]


# --- atomic groups, recover -------------------------------------------------------------


def test_atomic_block_reaches_the_file_whole(tmp_path):
    with BagWriter(tmp_path / "a.mcap", flush_every=1, flush_interval_s=0.01) as writer:
        writer.add_topic(FLOAT_TOPIC, Float64)
        with writer.atomic():
            for i in range(3):
                writer.write(FLOAT_TOPIC, Float64(data=float(i)), T0 + i)
                time.sleep(0.05)  # 5 flush intervals: the flusher waits for the block
            assert writer.flushed_count == 0
        assert writer.flushed_count == 3  # flush_every is due at the block's end


def test_chunks_close_at_chunk_size_between_blocks(tmp_path):
    path = tmp_path / "c.mcap"
    # Float64 CDR is 16 bytes: a chunk closes after the block that reaches 40 bytes.
    with BagWriter(path, flush_interval_s=None, chunk_size=40) as writer:
        writer.add_topic(FLOAT_TOPIC, Float64)
        for i in range(5):
            with writer.atomic():
                writer.write(FLOAT_TOPIC, Float64(data=float(2 * i)), T0 + 2 * i)
                writer.write(FLOAT_TOPIC, Float64(data=float(2 * i + 1)), T0 + 2 * i + 1)
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    # Blocks of 32 bytes: every second one closes its chunk (64 bytes), the last at close.
    assert [c.message_end_time - c.message_start_time + 1 for c in summary.chunk_indexes] == [
        4, 4, 2]


@pytest.mark.parametrize("target", ["out.mcap", "out_bag"])
def test_recover_writes_every_complete_message_for_standard_readers(tmp_path, target):
    from cylinder_hydro.recording.recover import recover_bag

    full = tmp_path / "full_bag"
    _write_sample_bag(full, flush_every=7, flush_interval_s=None)
    with (full / "full_bag_0.mcap").open("rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
        stream.seek(0)
        data = stream.read()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: chunks[3].chunk_start_offset + 30])  # inside the fourth chunk
    with open_bag(cut) as bag:
        kept = bag.message_count
        expected = _expected_messages()[:kept]
    assert 0 < kept < len(_expected_messages())
    result = recover_bag(cut, tmp_path / target)
    assert result.messages == kept and result.truncation.startswith("cut.mcap: truncated")
    assert result.target == (tmp_path / target if target.endswith(".mcap")
                             else tmp_path / target / f"{target}_0.mcap")
    with open_bag(tmp_path / target) as bag:
        assert not bag.truncated
        assert [(m.topic, m.log_time_ns, m.message) for m in bag.messages()] == expected
        assert bag.parameters == PARAMETERS
        channel = bag.channel(FLOAT_TOPIC)
        assert "best_effort" in channel.metadata["offered_qos_profiles"]
    with result.target.open("rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == kept == len(list(reader.iter_messages()))
        assert summary.chunk_indexes
    with AnyReader([tmp_path / target],
                   default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(c.msgcount for c in reader.connections) == kept
        got = [(c.topic, t) for c, t, _ in reader.messages()]
    assert got == [(topic, t) for topic, t, _ in expected]
    if not target.endswith(".mcap"):
        info = yaml.safe_load((tmp_path / target / "metadata.yaml").read_text())
        assert info["rosbag2_bagfile_information"]["message_count"] == kept


def test_recover_command_reports_what_it_wrote(tmp_path, capsys):
    from cylinder_hydro.cli import main

    full = tmp_path / "full.mcap"
    chunks = _chunked_file(full)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: chunks[2][0] + chunks[2][1] + 3])  # 3 whole chunks
    assert main(["recover", str(cut), str(tmp_path / "whole.mcap")]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"15 messages on 1 topics from {cut}, cut (cut.mcap: truncated")
    with open_bag(tmp_path / "whole.mcap") as bag:
        assert [m.message.data for m in bag.messages()] == [float(i) for i in range(15)]
    # An existing target is refused in one line, and left as it is.
    assert main(["recover", str(cut), str(full)]) == 2
    err = capsys.readouterr().err
    assert err == f"cylinder-hydro recover: error: {full}: File exists\n"
    assert len(full.read_bytes()) > chunks[-1][0]
