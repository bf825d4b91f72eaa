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


def listeners_lacking(node: Node, publisher: Publisher | None, count: float,
                      names: tuple[str, ...]) -> list[str]:
    """What the publisher's topic still lacks before a source may start: fewer than
    `count` matched subscribers ('1 of 2 subscribers'), and the nodes of `names` not
    subscribed ('without /ns/valve_monitor'); [] when both are met (and for no
    publisher, nothing to wait for by name)."""
    matched = publisher.get_subscription_count() if publisher is not None else 0
    lacking = [f'{matched} of {count:g} subscribers'] if matched < count else []
    missing = missing_subscribers(node, publisher, names) if publisher is not None else []
    return lacking + ([f'without {", ".join(missing)}'] if missing else [])
