"""The plant's reset epoch for a node that judges stamps: one subscription and its StampRule."""

from __future__ import annotations

from std_msgs.msg import UInt32

from fxtsmc_msgs_py import interface as fx
from fxtsmc_node import rclpy_internals as internals


def stamp_rule_following_the_plant(node) -> fx.StampRule:
    """A StampRule fed by the node's subscription to TOPIC_EPOCH: each epoch heard is logged,
    and the rule takes one still pending in the reader when it asks (before it judges a stamp
    that does not advance)."""

    def on_epoch(msg: UInt32) -> None:
        if rule.heard(msg.data):
            node.get_logger().info(f"the plant's reset epoch is {msg.data}")

    def take_pending() -> None:
        msg = internals.take_latest(subscription)
        if msg is not None:
            on_epoch(msg)

    rule = fx.StampRule(take_epoch=take_pending)
    subscription = node.create_subscription(UInt32, fx.TOPIC_EPOCH, on_epoch, fx.EPOCH_QOS)
    return rule
