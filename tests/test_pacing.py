"""DDS flow control between the graph's publishers (interface.PUBLISHER_QOS, keep-all) and the
readers that must hear every message of a lockstep run (interface.PACING_QOS: the bring-up's
monitor, the recorder): a reader that takes its messages slower than they are published makes
the publisher wait instead of losing any. A keep-last reader that lags as much loses some (the
reason for keep-all: measured before the choice, here as the test that it still holds).
Real processes over real DDS; the slow reader sleeps in its callback."""

import subprocess
import sys
import textwrap

import pytest

COUNT = 3000
READER = textwrap.dedent("""
    import sys, time, rclpy
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray
    from fxtsmc_msgs_py import interface as fx
    from fxtsmc_node.dds_transport import init_rclpy
    init_rclpy()
    node = Node("slow_reader")
    got = []
    qos = fx.PACING_QOS if sys.argv[1] == "pacing" else fx.STREAM_QOS
    node.create_subscription(Float64MultiArray, "/fxtsmc_pacing", lambda m: (got.append(m.data[0]), time.sleep(0.001)), qos)
    print("ready", flush=True)
    deadline = time.monotonic() + 120
    last = time.monotonic()
    while len(got) < int(sys.argv[2]) and time.monotonic() < deadline and time.monotonic() - last < 10:
        before = len(got)
        rclpy.spin_once(node, timeout_sec=0.5)
        last = time.monotonic() if len(got) > before else last
    print(len(got), len(set(got)) == len(got) and got == sorted(got), flush=True)
""")
WRITER = textwrap.dedent("""
    import sys, rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray
    from fxtsmc_msgs_py import interface as fx
    from fxtsmc_node.dds_transport import init_rclpy
    init_rclpy()
    node = Node("fast_writer")
    publisher = node.create_publisher(Float64MultiArray, "/fxtsmc_pacing", fx.PUBLISHER_QOS)
    while publisher.get_subscription_count() < 1:
        rclpy.spin_once(node, timeout_sec=0.01)
    for i in range(int(sys.argv[1])):  # as fast as it can: far faster than the reader takes them
        publisher.publish(Float64MultiArray(data=[float(i)] * 20))
    publisher.wait_for_all_acked(Duration(seconds=120))
""")


@pytest.mark.parametrize("reader, loses", [("pacing", False), ("stream", True)])
def test_a_pacing_reader_slows_the_writer_and_misses_nothing(ros_env, reader, loses):
    slow = subprocess.Popen([sys.executable, "-c", READER, reader, str(COUNT)], env=ros_env, stdout=subprocess.PIPE,
                            text=True)
    try:
        assert slow.stdout.readline().strip() == "ready"
        subprocess.run([sys.executable, "-c", WRITER, str(COUNT)], env=ros_env, timeout=180, check=True)
        received, in_order = slow.stdout.readline().split()
        slow.wait(timeout=60)
    finally:
        slow.kill()
        slow.stdout.close()
        slow.wait()
    if loses:
        assert int(received) < COUNT  # keep-last: what it lagged on is gone
    else:
        assert int(received) == COUNT and in_order == "True"
