"""Which named nodes subscribe to a publisher's topic: what a source waits on before its
t = 0, since a subscriber count is met early by a subscriber from outside the graph (a
recorder started first, another twin's observer) while the graph's own monitor is still
being discovered."""

from __future__ import annotations

from rclpy.node import Node
from rclpy.publisher import Publisher

from valve_twin.contract import qualified


def missing_subscribers(node: Node, publisher: Publisher, names: tuple[str, ...]) -> list[str]:
    """The nodes of `names` (relative ones in `node`'s namespace) not (yet) subscribed to
    the publisher's topic, fully qualified."""
    if not names:
        return []
    present = {qualified(info.node_namespace, info.node_name)
               for info in node.get_subscriptions_info_by_topic(publisher.topic_name)}
    wanted = [qualified(node.get_namespace(), name) for name in names]
    return [name for name in wanted if name not in present]
