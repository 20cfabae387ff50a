"""Known traffic for the bag tests, and a listener that prints what it hears.

`publish`: /joint_states (sensor_msgs/JointState) and /effort_controller/commands
(std_msgs/Float64MultiArray, transient_local) every second tick, /clock (rosgraph_msgs/Clock)
every tick of a 100 Hz loop, for a fixed number of ticks; message k of each topic carries the
values `joint_state(k)`, `commands(k)`, `clock(k)` below. It waits for `--subscribers` matched
subscriptions per topic before the first message (exit 2 if they do not come within
`--match-timeout`), waits for acknowledgements at the end, and prints the counts it published
as one JSON line. With `--sent-log FILE` it appends one JSON line per message, written out
before the message is published: {"topic", "k", "sent_ns"}, `sent_ns` the wall time
(time.time_ns) just before `publish`, so the tests can hold the recorder's and the player's
timing against the sender's own clock; the file survives the publisher being stopped (its
last line may then be a message the stop kept from going out).

`listen`: subscribes to the same topics and prints each message as a JSON line until it has
heard `--count` messages (not counting /clock) or `--timeout` passes; each line carries the
sender's `source_ns` (DDS source timestamp) and the wall time `received_ns` of the callback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

TICK_HZ = 100.0
JOINT_NAMES = ["base_yaw", "shoulder_pitch", "elbow_pitch"]
STAMP_ORIGIN_NS = 1_000_000_000_000  # 1000 s of simulated time: stamps are origin + k·period
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
    "/clock": "rosgraph_msgs/msg/Clock",
}


def _stamp(time_ns: int) -> list[int]:
    return [time_ns // 1_000_000_000, time_ns % 1_000_000_000]


def joint_state(k: int) -> dict:
    """Values of the k-th /joint_states message (50 Hz)."""
    return {
        "stamp": _stamp(STAMP_ORIGIN_NS + k * 20_000_000),
        "frame_id": "base_link",
        "name": list(JOINT_NAMES),
        "position": [math.sin(0.1 * k + i) for i in range(3)],
        "velocity": [math.cos(0.1 * k + i) / 3.0 for i in range(3)],
        "effort": [float(k) * (i + 1) - 0.125 for i in range(3)],
    }


def commands(k: int) -> dict:
    """Values of the k-th /effort_controller/commands message (50 Hz)."""
    return {
        "dim": [{"label": "joints", "size": 3, "stride": 3}],
        "data_offset": 0,
        "data": [0.5 * k, -float(k), k * k / 7.0],
    }


def clock(k: int) -> dict:
    """Values of the k-th /clock message (100 Hz)."""
    return {"clock": _stamp(STAMP_ORIGIN_NS + k * 10_000_000)}


def expected(topic: str, k: int) -> dict:
    return {"/joint_states": joint_state, "/effort_controller/commands": commands,
            "/clock": clock}[topic](k)


def counts_for_ticks(ticks: int) -> dict[str, int]:
    every_second = (ticks + 1) // 2
    return {"/joint_states": every_second, "/effort_controller/commands": every_second,
            "/clock": ticks}


# --- ROS side ------------------------------------------------------------------------------

def _to_message(topic: str, values: dict):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    if topic == "/joint_states":
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = values["stamp"]
        msg.header.frame_id = values["frame_id"]
        msg.name, msg.position = values["name"], values["position"]
        msg.velocity, msg.effort = values["velocity"], values["effort"]
    elif topic == "/clock":
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = values["clock"]
    else:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(**d) for d in values["dim"]]
        msg.layout.data_offset = values["data_offset"]
        msg.data = values["data"]
    return msg


def from_message(topic: str, msg) -> dict:
    """The values of a received rclpy message, in the form `expected` returns."""
    if topic == "/joint_states":
        return {"stamp": [msg.header.stamp.sec, msg.header.stamp.nanosec],
                "frame_id": msg.header.frame_id, "name": list(msg.name),
                "position": list(msg.position), "velocity": list(msg.velocity),
                "effort": list(msg.effort)}
    if topic == "/clock":
        return {"clock": [msg.clock.sec, msg.clock.nanosec]}
    return {"dim": [{"label": d.label, "size": d.size, "stride": d.stride} for d in msg.layout.dim],
            "data_offset": msg.layout.data_offset, "data": list(msg.data)}


def _qos(topic: str, *, listener: bool = False):
    """Publishers: reliable, /effort_controller/commands transient_local. The listener takes
    /clock best effort, so that it also hears a player's /clock (which is best effort)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    durability = (DurabilityPolicy.TRANSIENT_LOCAL if topic == "/effort_controller/commands"
                  else DurabilityPolicy.VOLATILE)
    reliability = (ReliabilityPolicy.BEST_EFFORT if listener and topic == "/clock"
                   else ReliabilityPolicy.RELIABLE)
    return QoSProfile(depth=50, reliability=reliability, durability=durability)


def _classes():
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    return {"/joint_states": JointState, "/effort_controller/commands": Float64MultiArray,
            "/clock": Clock}


def read_sent_log(path) -> dict[str, list[int]]:
    """`--sent-log` read back: topic -> [sent_ns of message 0, 1, ...]."""
    sent: dict[str, list[int]] = {topic: [] for topic in TOPICS}
    with open(path) as log:
        for line in log:
            if line.endswith("\n"):  # a line cut by a kill is not a message sent
                entry = json.loads(line)
                assert entry["k"] == len(sent[entry["topic"]]), entry
                sent[entry["topic"]].append(entry["sent_ns"])
    return sent


class NoSubscribers(RuntimeError):
    pass


def publish(ticks: int, subscribers: int, match_timeout_s: float, sent_log: str | None = None) -> dict[str, int]:
    import rclpy
    from rclpy.duration import Duration

    from fxtsmc_node.dds_transport import init_rclpy

    init_rclpy()  # loopback-only, as the suite's nodes
    node = rclpy.create_node("bag_demo_publisher")
    publishers = {t: node.create_publisher(c, t, _qos(t)) for t, c in _classes().items()}
    deadline = time.monotonic() + match_timeout_s
    while any(p.get_subscription_count() < subscribers for p in publishers.values()):
        if time.monotonic() > deadline:
            raise NoSubscribers(f"fewer than {subscribers} subscriptions per topic after {match_timeout_s} s")
        time.sleep(0.05)
    log = open(sent_log, "a", buffering=1) if sent_log else None  # line-buffered: each line reaches the OS
    counts = dict.fromkeys(publishers, 0)
    print(json.dumps({"started": True}), flush=True)
    start = time.monotonic()
    for tick in range(ticks):
        time.sleep(max(0.0, start + tick / TICK_HZ - time.monotonic()))
        due = ["/clock"] + (["/joint_states", "/effort_controller/commands"] if tick % 2 == 0 else [])
        for topic in due:
            message = _to_message(topic, expected(topic, counts[topic]))
            if log:
                log.write(json.dumps({"topic": topic, "k": counts[topic], "sent_ns": time.time_ns()}) + "\n")
            publishers[topic].publish(message)
            counts[topic] += 1
    if log:
        log.close()
    for publisher in publishers.values():
        publisher.wait_for_all_acked(Duration(seconds=5))
    time.sleep(0.3)
    node.destroy_node()
    rclpy.try_shutdown()
    return counts


def listen(count: int, timeout_s: float) -> int:
    import rclpy

    from fxtsmc_node.dds_transport import init_rclpy

    init_rclpy()  # loopback-only, as the suite's nodes
    node = rclpy.create_node("bag_demo_listener")
    heard = [0]

    def on_message(topic, msg, info):
        print(json.dumps({"topic": topic, "values": from_message(topic, msg),
                          "source_ns": info["source_timestamp"], "received_ns": time.time_ns()}),
              flush=True)
        heard[0] += topic != "/clock"

    for topic, msg_class in _classes().items():  # two-argument callbacks get the MessageInfo
        node.create_subscription(msg_class, topic, lambda m, info, t=topic: on_message(t, m, info),
                                 _qos(topic, listener=True))
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.monotonic() + timeout_s
    try:
        while heard[0] < count and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return heard[0]


def main() -> None:
    parser = argparse.ArgumentParser()
    verbs = parser.add_subparsers(dest="verb", required=True)
    pub = verbs.add_parser("publish")
    pub.add_argument("--ticks", type=int, default=200)
    pub.add_argument("--subscribers", type=int, default=1)
    pub.add_argument("--match-timeout", type=float, default=60.0)
    pub.add_argument("--sent-log", default=None)
    sub = verbs.add_parser("listen")
    sub.add_argument("--count", type=int, required=True)
    sub.add_argument("--timeout", type=float, default=30.0)
    args = parser.parse_args()
    try:
        if args.verb == "publish":
            print(json.dumps(publish(args.ticks, args.subscribers, args.match_timeout, args.sent_log)),
                  flush=True)
        else:
            listen(args.count, args.timeout)
    except KeyboardInterrupt:  # stopped by the test
        sys.exit(130)
    except Exception:
        import rclpy

        if rclpy.ok():
            raise
        sys.exit(130)  # stopped by the test: SIGINT shut the context down under a publish
    except NoSubscribers as error:
        print(error, file=sys.stderr, flush=True)
        sys.exit(2)
    sys.exit(0)


if __name__ == "__main__":
    main()
