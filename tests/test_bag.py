"""`ros2 bag` record/play/info/reindex: real processes, real DDS, checked with independent readers.

The traffic comes from tests/bag_demo_publisher.py, whose message k of each topic carries known
values; every recorded message is decoded by mcap_ros2 and by rosbags (neither is our code) and
compared field by field with what was published.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

import bag_demo_publisher as demo
from helpers.domains import fresh_domain_id
from fxtsmc_bag import layout
from fxtsmc_bag.info import file_size_text, seconds_text
from fxtsmc_bag.player import scheduled
from fxtsmc_bag.recorder import HOUSEKEEPING_PERIOD_S
from fxtsmc_bag.storage import CHUNK_BYTES, CHUNK_MAX_AGE_S, BagMessage
from fxtsmc_bringup.processes import ProcessGroup

ROOT = Path(__file__).resolve().parents[1]
TOOLS_SRC = ROOT / "ros2_ws" / "src" / "fxtsmc_tools"
DEMO = str(Path(__file__).with_name("bag_demo_publisher.py"))
BAG = [sys.executable, "-m", "fxtsmc_bag"]
TICKS = 200  # 2 s of the demo at 100 Hz: 100 /joint_states, 100 commands, 200 /clock
# Timing is held against the sender's own clock (the demo's --sent-log, a player's DDS source
# timestamps), never against how long the test waited, so a loaded machine cannot break it.
# The upper bounds below only bound a failure: they are far above what a healthy run shows.
DELIVERY_BOUND_S = 1.0  # a message reaches the recorder within this of being sent (~1 ms here)
# A SIGKILL loses only the open chunk (storage.py): it closes by CHUNK_MAX_AGE_S after its first
# message, looked at every HOUSEKEEPING_PERIOD_S, i.e. 0.6 s on the recorder's clock, and here
# (far below CHUNK_BYTES) never by size. Against the sender's clock add the message's delivery and
# the recorder's scheduling delay: SCHEDULING_SLACK_S, for a loaded machine.
SCHEDULING_SLACK_S = 0.4
SIGKILL_LOSS_BOUND_S = CHUNK_MAX_AGE_S + HOUSEKEEPING_PERIOD_S + SCHEDULING_SLACK_S  # 1.0 s


def _env(domain: int | None = None) -> dict:
    """conftest's ros_env (localhost DDS, own domain), usable in module-scoped fixtures too,
    with the bag package's sources first on PYTHONPATH."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain if domain is not None else fresh_domain_id())
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["PYTHONPATH"] = os.pathsep.join([str(TOOLS_SRC), env.get("PYTHONPATH", "")])
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _read_json_lines(stream) -> list[dict]:
    return [json.loads(line) for line in stream.splitlines() if line.startswith("{")]


def _wait_for_line(process: subprocess.Popen, key: str, timeout_s: float = 60.0) -> None:
    """Until the process prints a JSON line holding `key` on stdout (a deadline, not a delay)."""
    _wait_for_text(process.stdout, lambda line: line.startswith("{") and key in json.loads(line),
                   f"a {key} line", timeout_s)


def _wait_for_text(stream, matches, what: str, timeout_s: float = 60.0) -> str:
    """Read `stream` line by line until a line `matches`; that line. AssertionError at the
    deadline. (A thread reads, as lines may wait in the stream's buffer, unseen by select.)"""
    found: list[str] = []

    def read() -> None:
        for line in stream:
            if matches(line):
                found.append(line)
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout_s)
    if found:
        return found[0]
    raise AssertionError(f"no {what} within {timeout_s} s" if reader.is_alive()
                         else f"process ended before printing {what}")


def _wait_for_file(path: Path, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert path.exists(), f"{path} not created within {timeout_s} s"


def _wait_until(condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _sent_span_s(sent_log: Path) -> float:
    """How long the demo has been sending, by its own clock (0 before its first message)."""
    if not sent_log.exists():
        return 0.0
    sent = [ns for times in demo.read_sent_log(sent_log).values() for ns in times]
    return (max(sent) - min(sent)) / 1e9 if sent else 0.0


def _record_demo(folder: Path, record_args: list[str], env: dict, sent_log: Path, *, ticks: int = TICKS):
    """Record the demo traffic to `folder`; (published counts, recorder stderr, exit code).
    The demo's send times go to `sent_log` (bag_demo_publisher.read_sent_log reads them)."""
    with ProcessGroup(env) as group:
        recorder = group.start("recorder", BAG + ["record", "-o", str(folder), *record_args],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _wait_for_file(folder / f"{folder.name}_0.mcap")
        # The demo starts once the recorder has matched it on every topic.
        publisher = group.start("publisher", [sys.executable, DEMO, "publish", "--ticks", str(ticks),
                                              "--sent-log", str(sent_log)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out, pub_err = publisher.process.communicate(timeout=180)
        assert publisher.process.returncode == 0, pub_err
        codes = group.stop(["recorder"], grace_s=10)
        _, err = recorder.process.communicate(timeout=10)
    return _read_json_lines(out)[-1], err, codes["recorder"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recording of the demo traffic, named topics, finished with SIGINT."""
    folder = tmp_path_factory.mktemp("bags") / "demo"
    sent_log = folder.with_name("sent.jsonl")
    counts, err, code = _record_demo(
        folder, ["-s", "mcap", "/joint_states", "/effort_controller/commands", "/clock"], _env(), sent_log)
    return {"folder": folder, "mcap": folder / "demo_0.mcap", "counts": counts, "stderr": err,
            "code": code, "sent_ns": demo.read_sent_log(sent_log)}


def _decoded_by_mcap_ros2(path: Path, *, log_time_order: bool = True) -> dict[str, list]:
    """topic -> [(mcap Message, decoded)], in log-time order or in the order in the file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    by_topic: dict[str, list] = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=log_time_order):
            by_topic.setdefault(channel.topic, []).append((message, decoded))
    return by_topic


def _values(topic: str, msg) -> dict:
    """Values of a message decoded by mcap_ros2 or rosbags (same attribute names as rclpy)."""
    return demo.from_message(topic, msg)


# --- recording: content ------------------------------------------------------------------

def test_recorder_exits_cleanly_and_reports_counts(recorded):
    assert recorded["code"] == 0, recorded["stderr"]
    assert recorded["counts"] == demo.counts_for_ticks(TICKS)
    for topic, count in recorded["counts"].items():
        assert f"Topic: {topic} | Type: {demo.TOPICS[topic]} | Count: {count}" in recorded["stderr"]


def test_progress_line_is_shown_while_recording(recorded):
    assert "Recording: 3 topics," in recorded["stderr"] and "msg/s" in recorded["stderr"]


def test_every_message_equals_what_was_published_mcap_ros2(recorded):
    by_topic = _decoded_by_mcap_ros2(recorded["mcap"])
    assert {t: len(m) for t, m in by_topic.items()} == recorded["counts"]
    for topic, messages in by_topic.items():
        for k, (_, decoded) in enumerate(messages):
            assert _values(topic, decoded) == demo.expected(topic, k), (topic, k)


def test_every_message_equals_what_was_published_rosbags(recorded):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    typestore = get_typestore(Stores.EMPTY)
    with Reader(recorded["folder"]) as reader:
        types = {}
        for connection in reader.connections:  # types from the bag's own schemas
            types.update(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        typestore.register(types)
        seen = dict.fromkeys(recorded["counts"], 0)
        for connection, _, raw in reader.messages():
            message = typestore.deserialize_cdr(raw, connection.msgtype)
            assert _values(connection.topic, message) == demo.expected(connection.topic, seen[connection.topic])
            seen[connection.topic] += 1
        assert seen == recorded["counts"]
        assert reader.message_count == sum(recorded["counts"].values())


def test_log_times_are_reception_times_in_order(recorded):
    """Held against the demo's own send times: sent <= publish_time (the DDS source timestamp,
    stamped inside publish) <= log_time (reception) < sent + DELIVERY_BOUND_S."""
    by_topic = _decoded_by_mcap_ros2(recorded["mcap"], log_time_order=False)  # as written
    for topic, messages in by_topic.items():
        sent = recorded["sent_ns"][topic]
        assert len(sent) == len(messages) == recorded["counts"][topic]
        log_times = [m.log_time for m, _ in messages]
        assert log_times == sorted(log_times), topic  # written in the order received
        for k, (message, _) in enumerate(messages):
            assert sent[k] <= message.publish_time <= message.log_time, (topic, k)
            assert message.log_time - sent[k] < DELIVERY_BOUND_S * 1e9, (topic, k)


# --- recording: layout -------------------------------------------------------------------

def test_mcap_layout_is_rosbag2s(recorded):
    from mcap.reader import make_reader

    with open(recorded["mcap"], "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == set(demo.TOPICS.values())
    assert {s.encoding for s in schemas.values()} == {"ros2msg"}
    joint_state = schemas["sensor_msgs/msg/JointState"].data.decode()
    # Dependencies appended after the 80-'=' line and a MSG: header, nested ones too.
    assert f"\n{'=' * 80}\nMSG: std_msgs/Header\n" in joint_state
    assert f"\n{'=' * 80}\nMSG: builtin_interfaces/Time\n" in joint_state
    assert joint_state.startswith(layout.read_installed_msg("sensor_msgs", "msg", "JointState"))
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        schema_name = summary.schemas[channel.schema_id].name
        assert channel.metadata["topic_type_hash"] == layout.installed_type_hash(schema_name)
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        offers = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert len(offers) == 1 and offers[0]["reliability"] == "reliable"
        expected_durability = ("transient_local" if channel.topic == "/effort_controller/commands"
                               else "volatile")
        assert offers[0]["durability"] == expected_durability
    assert [m.name for m in metadata] == ["rosbag2"]
    assert set(metadata[0].metadata) == {"serialized_metadata", "ROS_DISTRO"}
    stats = summary.statistics
    assert stats.message_count == sum(recorded["counts"].values())
    counts = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
    assert counts == recorded["counts"]
    assert stats.chunk_count == len(summary.chunk_indexes) >= 1
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert all(c.message_index_offsets for c in summary.chunk_indexes)
    assert stats.metadata_count == 1 and stats.schema_count == 3 and stats.channel_count == 3


def test_metadata_yaml_is_version_9(recorded):
    with open(recorded["folder"] / "metadata.yaml") as meta:
        info = yaml.safe_load(meta)["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["demo_0.mcap"]
    assert info["message_count"] == sum(recorded["counts"].values())
    assert info["ros_distro"] == "jazzy"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert "custom_data" in info
    assert set(info["duration"]) == {"nanoseconds"}
    assert set(info["starting_time"]) == {"nanoseconds_since_epoch"}
    [file_info] = info["files"]
    assert file_info["path"] == "demo_0.mcap" and file_info["message_count"] == info["message_count"]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert {n: t["message_count"] for n, t in topics.items()} == recorded["counts"]
    for name, topic in topics.items():
        meta = topic["topic_metadata"]
        assert meta["type"] == demo.TOPICS[name] and meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == layout.installed_type_hash(meta["type"])
        [offer] = meta["offered_qos_profiles"]  # a list in v9, not a YAML string
        assert set(offer) == {"history", "depth", "reliability", "durability", "deadline",
                              "lifespan", "liveliness", "liveliness_lease_duration",
                              "avoid_ros_namespace_conventions"}
    # The same information is inside the MCAP's rosbag2 metadata record.
    from mcap.reader import make_reader

    with open(recorded["mcap"], "rb") as stream:
        [record] = list(make_reader(stream).iter_metadata())
    assert yaml.safe_load(record.metadata["serialized_metadata"]) == info


def test_info_prints_rosbag2s_layout(recorded):
    result = subprocess.run(BAG + ["info", str(recorded["folder"])], env=_env(),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == ""
    labels = [line[:19] for line in lines[1:10]]
    assert labels == ["Files:             ", "Bag size:          ", "Storage id:        ",
                      "ROS Distro:        ", "Duration:          ", "Start:             ",
                      "End:               ", "Messages:          ", "Topic information: "]
    assert lines[1].endswith("demo_0.mcap") and lines[3].endswith("mcap")
    assert lines[8] == f"Messages:          {sum(recorded['counts'].values())}"
    for topic, count in recorded["counts"].items():
        assert (f"Topic: {topic} | Type: {demo.TOPICS[topic]} | Count: {count} | "
                f"Serialization Format: cdr") in result.stdout
    assert lines[10].startswith(" " * 19 + "Topic: ")
    assert "Service:           0" in lines


# --- play --------------------------------------------------------------------------------

PLAY_DELAY_S = 0.5  # `play -d`: the player sleeps this long before its clock starts


def _play_into_listener(bag: Path, play_args: list[str], expected_count: int, env: dict,
                        ) -> tuple[list[dict], int]:
    """The listener's lines for what the player sent, and the wall time (ns) the player was
    started at: its playback clock starts PLAY_DELAY_S after that at the earliest."""
    with ProcessGroup(env) as group:
        listener = group.start("listener", [sys.executable, DEMO, "listen", "--count",
                                            str(expected_count), "--timeout", "150"],
                               stdout=subprocess.PIPE, text=True)
        _wait_for_line(listener.process, "ready")
        launched_ns = time.time_ns()
        player = group.start("player", BAG + ["play", str(bag), "--wait-for-subscribers", "60",
                                           "-d", str(PLAY_DELAY_S), *play_args],
                             stderr=subprocess.PIPE, text=True)
        out, _ = listener.process.communicate(timeout=180)
        _, err = player.process.communicate(timeout=60)
        assert player.process.returncode == 0, err
    return [line for line in _read_json_lines(out) if "topic" in line], launched_ns


def test_play_reproduces_counts_stamps_values_and_timing(recorded, tmp_path):
    played_topics = ["/joint_states", "/effort_controller/commands"]
    count = sum(recorded["counts"][t] for t in played_topics)
    heard, launched_ns = _play_into_listener(
        recorded["folder"], ["--topics", *played_topics, "--clock", "20"], count, _env())
    by_topic: dict[str, list[dict]] = {}
    for line in heard:
        by_topic.setdefault(line["topic"], []).append(line)
    for topic in played_topics:
        values = [line["values"] for line in by_topic[topic]]
        assert values == [demo.expected(topic, k) for k in range(recorded["counts"][topic])]
    with open(recorded["folder"] / "metadata.yaml") as meta:
        info = yaml.safe_load(meta)["rosbag2_bagfile_information"]
    start = info["starting_time"]["nanoseconds_since_epoch"]
    earliest_ns = launched_ns + PLAY_DELAY_S * 1e9  # the player's clock started after this
    # Original timing, held against the player's own send times (DDS source timestamps): message
    # k goes out no earlier than its log time's offset in the bag after the playback start (exact,
    # whatever the load), and on schedule: every message equally late, to within half the
    # recorded span (1.98 s of /joint_states, which the demo sent over 1.98 s, see
    # test_log_times_...), where sending them all at once would spread them over the whole span.
    recorded_by_topic = _decoded_by_mcap_ros2(recorded["mcap"])
    for topic in played_topics:
        log_times = [m.log_time for m, _ in recorded_by_topic[topic]]
        lateness = [line["source_ns"] - (earliest_ns + t - start)
                    for line, t in zip(by_topic[topic], log_times, strict=True)]
        assert min(lateness) >= 0, topic
        assert max(lateness) - min(lateness) < (log_times[-1] - log_times[0]) / 2, topic
    # --clock 20: the player's /clock carries playback (bag) time: non-decreasing, from the bag's
    # start, and never ahead of the time the player has been playing when it sent it.
    clocks = by_topic.get("/clock", [])
    assert len(clocks) >= 20  # about 40: 1.98 s at 20 Hz, best effort
    clock_ns = [c["values"]["clock"][0] * 1_000_000_000 + c["values"]["clock"][1] for c in clocks]
    assert clock_ns == sorted(clock_ns)
    for c, line in zip(clock_ns, clocks):
        assert start <= c <= start + (line["source_ns"] - earliest_ns)


def _write_rosbags_bag(folder: Path, topic: str, msgtype: str, messages: list, msgdef=None) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    if msgdef is not None:
        from rosbags.typesys import get_types_from_msg

        typestore.register(get_types_from_msg(msgdef, msgtype))
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection(topic, msgtype, typestore=typestore)
        for k, message in enumerate(messages):
            writer.write(connection, 1_700_000_000_000_000_000 + k * 20_000_000,
                         typestore.serialize_cdr(message, msgtype))


def test_play_a_bag_written_by_rosbags(tmp_path):
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.ROS2_JAZZY).types
    JointState, Header, Time = (types["sensor_msgs/msg/JointState"], types["std_msgs/msg/Header"],
                                types["builtin_interfaces/msg/Time"])
    import numpy as np

    count = 30
    messages = []
    for k in range(count):
        v = demo.joint_state(k)
        messages.append(JointState(
            header=Header(stamp=Time(sec=v["stamp"][0], nanosec=v["stamp"][1]), frame_id=v["frame_id"]),
            name=v["name"], position=np.array(v["position"]), velocity=np.array(v["velocity"]),
            effort=np.array(v["effort"])))
    folder = tmp_path / "from_rosbags"
    _write_rosbags_bag(folder, "/joint_states", "sensor_msgs/msg/JointState", messages)
    heard, _ = _play_into_listener(folder, [], count, _env())
    assert [line["values"] for line in heard] == [demo.joint_state(k) for k in range(count)]


# --- crash safety --------------------------------------------------------------------------

def test_sigkill_leaves_a_readable_bag_that_reindex_completes(tmp_path):
    """-a also records topics that appear after the recorder started (the demo's)."""
    from mcap.reader import NonSeekingReader, make_reader

    folder = tmp_path / "killed"
    mcap_path = folder / "killed_0.mcap"
    sent_log = tmp_path / "sent.jsonl"
    with ProcessGroup(_env()) as group:
        recorder = group.start("recorder", BAG + ["record", "-a", "-o", str(folder)],
                               stderr=subprocess.DEVNULL)
        _wait_for_file(mcap_path)
        # 6 s of traffic; the recorder is killed once the demo has sent for 2 s by its own clock.
        publisher = group.start("publisher", [sys.executable, DEMO, "publish", "--ticks", "600",
                                              "--sent-log", str(sent_log)],
                                stdout=subprocess.PIPE, text=True)
        _wait_for_line(publisher.process, "started")
        assert _wait_until(lambda: _sent_span_s(sent_log) >= 2.0, 120.0), "the demo stopped sending"
        killed_at_ns = time.time_ns()
        recorder.process.send_signal(signal.SIGKILL)
        recorder.process.wait(timeout=10)
        group.stop()
        publisher.process.communicate(timeout=10)
    assert not (folder / "metadata.yaml").exists()
    sent_ns = demo.read_sent_log(sent_log)

    # Readable as it is: a streaming MCAP reader yields the complete chunks, then hits the cut.
    streamed = []
    with open(mcap_path, "rb") as stream:
        try:
            for _, channel, message in NonSeekingReader(stream).iter_messages(log_time_order=False):
                streamed.append((channel.topic, message.log_time))
        except Exception:
            pass
    assert streamed, "no complete chunk on disk after 2 s of recording"

    info = subprocess.run(BAG + ["info", str(folder)], env=_env(), capture_output=True, text=True, timeout=60)
    assert info.returncode == 1 and "incomplete" in info.stderr and "reindex" in info.stderr
    assert "Traceback" not in info.stderr

    result = subprocess.run(BAG + ["reindex", str(folder)], env=_env(), capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "recovered" in result.stdout

    with open(mcap_path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.chunk_count >= 1
        assert [m.name for m in reader.iter_metadata()] == ["rosbag2"]
        assert all(c.message_index_offsets for c in summary.chunk_indexes)
    with open(folder / "metadata.yaml") as meta:
        info_yaml = yaml.safe_load(meta)["rosbag2_bagfile_information"]
    assert info_yaml["version"] == 9 and info_yaml["relative_file_paths"] == ["killed_0.mcap"]

    by_topic = _decoded_by_mcap_ros2(mcap_path)
    assert {"/joint_states", "/effort_controller/commands", "/clock"} <= set(by_topic)
    assert info_yaml["message_count"] == sum(len(m) for m in by_topic.values())
    for topic in demo.TOPICS:  # a gap-free prefix of what was published, values intact
        for k, (_, decoded) in enumerate(by_topic[topic]):
            assert _values(topic, decoded) == demo.expected(topic, k)
    # Loss bound: only the open chunk is lost. Every message the demo sent more than
    # SIGKILL_LOSS_BOUND_S before the kill is in the bag; the first one missing was sent after.
    recorded_bytes = sum(len(m.data) for messages in by_topic.values() for m, _ in messages)
    bytes_per_s = recorded_bytes / _sent_span_s(sent_log)
    assert bytes_per_s * SIGKILL_LOSS_BOUND_S < CHUNK_BYTES  # here time, not size, closes chunks
    first_lost_ns = min((sent_ns[topic][len(by_topic[topic])] for topic in demo.TOPICS
                         if len(by_topic[topic]) < len(sent_ns[topic])), default=killed_at_ns)
    print(f"SIGKILL loss window (kill - send time of the first message lost): "
          f"{(killed_at_ns - first_lost_ns) / 1e9:.3f} s")
    assert killed_at_ns - first_lost_ns <= SIGKILL_LOSS_BOUND_S * 1e9


def test_sigterm_finishes_the_bag(tmp_path):
    folder = tmp_path / "terminated"
    with ProcessGroup(_env()) as group:
        recorder = group.start("recorder", BAG + ["record", "-o", str(folder), "/clock"],
                               stderr=subprocess.PIPE, text=True)
        # rosbag2's "Listening for topics..." comes once SIGINT and SIGTERM finish the bag.
        _wait_for_text(recorder.process.stderr, lambda line: "Listening for topics..." in line,
                       "Listening for topics...")
        recorder.process.send_signal(signal.SIGTERM)
        _, err = recorder.process.communicate(timeout=20)
    assert recorder.process.returncode == 0, err
    assert (folder / "metadata.yaml").exists() and "Recording stopped" in err
    info = subprocess.run(BAG + ["info", str(folder)], env=_env(), capture_output=True, text=True, timeout=60)
    assert info.returncode == 0 and "Messages:          0" in info.stdout


# --- bad input -----------------------------------------------------------------------------

def _fails_cleanly(args: list[str], *fragments: str) -> str:
    result = subprocess.run(BAG + args, env=_env(), capture_output=True, text=True, timeout=60)
    assert result.returncode != 0, result.stdout
    assert "Traceback" not in result.stderr, result.stderr
    for fragment in fragments:
        assert fragment in result.stderr, result.stderr
    return result.stderr


def test_missing_folder_is_a_clear_error(tmp_path):
    for verb in ("info", "play", "reindex"):
        _fails_cleanly([verb, str(tmp_path / "nope")], "does not exist")


def test_corrupt_and_truncated_bags_are_clear_errors(recorded, tmp_path):
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "corrupt_0.mcap").write_bytes(os.urandom(4096))
    _fails_cleanly(["info", str(corrupt)], "not an MCAP file")
    _fails_cleanly(["play", str(corrupt)], "not an MCAP file")
    _fails_cleanly(["reindex", str(corrupt)], "not an MCAP file")

    truncated = tmp_path / "truncated"
    truncated.mkdir()
    data = recorded["mcap"].read_bytes()
    (truncated / "truncated_0.mcap").write_bytes(data[: len(data) // 2])
    _fails_cleanly(["info", str(truncated)], "incomplete", "reindex")
    _fails_cleanly(["play", str(truncated)], "incomplete")

    bad_yaml = tmp_path / "bad_yaml"
    bad_yaml.mkdir()
    (bad_yaml / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    _fails_cleanly(["info", str(bad_yaml)], "metadata")

    for listed in ("5", "[5]"):  # relative_file_paths that is not a list of names
        bad_list = tmp_path / f"bad_list_{len(listed)}"
        bad_list.mkdir()
        (bad_list / "metadata.yaml").write_text(
            f"rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: {listed}\n")
        for verb in ("info", "play"):
            _fails_cleanly([verb, str(bad_list)], "relative_file_paths")
        _fails_cleanly(["reindex", str(bad_list)], "no .mcap file")  # reindex writes metadata anew


def test_unknown_topic_for_play_is_a_clear_error(recorded):
    _fails_cleanly(["play", str(recorded["folder"]), "--topics", "/nope"], "/nope", "not in bag")


def test_bag_with_uninstalled_message_type_is_a_clear_error(tmp_path):
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    msgdef = "float64 value\n"
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(msgdef, "fxtsmc_fake_msgs/msg/Thing"))
    Thing = typestore.types["fxtsmc_fake_msgs/msg/Thing"]
    folder = tmp_path / "fake"
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/thing", "fxtsmc_fake_msgs/msg/Thing", typestore=typestore)
        writer.write(connection, 1, typestore.serialize_cdr(Thing(value=1.0), "fxtsmc_fake_msgs/msg/Thing"))
    _fails_cleanly(["play", str(folder)], "fxtsmc_fake_msgs/msg/Thing", "not installed")
    info = subprocess.run(BAG + ["info", str(folder)], env=_env(), capture_output=True, text=True, timeout=60)
    assert info.returncode == 0 and "fxtsmc_fake_msgs/msg/Thing" in info.stdout  # info needs no types


def test_record_refuses_an_existing_output_folder(tmp_path):
    _fails_cleanly(["record", "-o", str(tmp_path), "/clock"], "already exists")
    _fails_cleanly(["record", "-o", str(tmp_path / "x")], "--all")  # nothing selected


# --- pure parts ----------------------------------------------------------------------------

def test_schedule_follows_rate_and_start_offset():
    messages = [BagMessage("/t", 10_000_000_000 + k * 100_000_000, 0, b"") for k in range(10)]
    plan = list(scheduled(messages, first_ns=10_000_000_000, start_offset_s=0.25, rate=2.0))
    assert [m.log_time_ns for _, m in plan] == [m.log_time_ns for m in messages[3:]]
    assert [round(t, 9) for t, _ in plan] == [round((0.3 - 0.25 + 0.1 * i) / 2.0, 9) for i in range(7)]


def test_qos_adaptation_follows_rosbag2():
    reliable = layout.normalized_qos({"reliability": "reliable", "durability": "transient_local"})
    best_effort = layout.normalized_qos({"reliability": "best_effort", "durability": "volatile"})
    assert layout.subscription_qos_for_offers([reliable])["durability"] == "transient_local"
    mixed = layout.subscription_qos_for_offers([reliable, best_effort])
    assert (mixed["reliability"], mixed["durability"]) == ("best_effort", "volatile")
    assert layout.publisher_qos_for_recording([reliable])["durability"] == "transient_local"
    assert layout.publisher_qos_for_recording([reliable, best_effort])["reliability"] == "reliable"
    # v8 bags store policies as rmw enum integers; Foxy-era infinities become RMW's.
    old = layout.normalized_qos({"history": 1, "reliability": 2, "durability": 1, "liveliness": 1,
                                 "deadline": {"sec": 2147483647, "nsec": 4294967295}})
    assert (old["history"], old["reliability"], old["durability"]) == ("keep_last", "best_effort",
                                                                       "transient_local")
    assert old["deadline"] == layout.DURATION_INFINITE
    assert layout.parse_qos_profiles(layout.dump_qos_profiles([reliable])) == [reliable]


def test_qos_overrides_follow_rosbag2s_schema_and_refuse_the_rest():
    """--qos-profile-overrides-path: topic -> policies, the rest rosbag2's defaults (QoS(10))."""
    profiles = layout.qos_overrides("/a: {history: keep_all, reliability: best_effort}\n"
                                    "/b: {depth: 20000, deadline: {sec: 1, nsec: 5}}\n", "o.yaml")
    assert profiles["/a"] == layout.normalized_qos({"history": "keep_all", "depth": 10, "reliability": "best_effort"})
    assert (profiles["/b"]["history"], profiles["/b"]["depth"], profiles["/b"]["reliability"],
            profiles["/b"]["deadline"]) == ("keep_last", 20000, "reliable", {"sec": 1, "nsec": 5})
    for text, named in [("[1, 2]", "a mapping of topic names"), ("/a: keep_all", "/a"),
                        ("/a: {history: keep_some}", "/a: history: expected one of"),
                        ("/a: {depth: -1}", "/a: depth: expected an integer >= 0"),
                        ("/a: {depth: true}", "/a: depth"), ("/a: {deadline: {sec: 1}}", "/a: deadline"),
                        ("/a: {colour: red}", "/a: colour: not a QoS policy"), ("/a: [", "not YAML")]:
        with pytest.raises(layout.LayoutError, match=re.escape(named)):
            layout.qos_overrides(text, "o.yaml")


def test_a_bad_qos_overrides_file_is_a_clear_error(recorded, tmp_path):
    bad = tmp_path / "overrides.yaml"
    bad.write_text("/joint_states: {reliability: sometimes}\n")
    _fails_cleanly(["play", str(recorded["folder"]), "--qos-profile-overrides-path", str(bad)],
                   "overrides.yaml: /joint_states: reliability: expected one of")
    _fails_cleanly(["play", str(recorded["folder"]), "--qos-profile-overrides-path", str(tmp_path / "none.yaml")],
                   "none.yaml", "No such file")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(128, 256)))
    _fails_cleanly(["play", str(recorded["folder"]), "--qos-profile-overrides-path", str(binary)],
                   "binary.yaml: not a text file")


def test_message_definition_appends_each_dependency_once():
    texts = {"a/msg/Outer": "a/Inner first\nInner second\nb/Leaf leaf\n",
             "a/msg/Inner": "b/Leaf leaf\nint32 x\n", "b/msg/Leaf": "float64 y  # comment Word w\n"}
    text = layout.full_message_definition("a/msg/Outer", lambda p, n, t: texts[f"{p}/{n}/{t}"])
    sep = "=" * 80
    assert text == (texts["a/msg/Outer"] + f"\n{sep}\nMSG: a/Inner\n" + texts["a/msg/Inner"]
                    + f"\n{sep}\nMSG: b/Leaf\n" + texts["b/msg/Leaf"])


def test_info_number_formats():
    assert file_size_text(512) == "512 B" and file_size_text(30_003) == "29.3 KiB"
    assert seconds_text(1_989_658_649) == "1.989"
