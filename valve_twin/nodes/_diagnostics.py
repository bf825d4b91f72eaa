"""One node's figures as a /diagnostics message (diagnostic_msgs/DiagnosticArray)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from valve_twin.contract import status_name


def status_array(node, status: str, warn: bool, message: str,
                 figures: dict[str, object]) -> DiagnosticArray:
    """A DiagnosticArray of one status: named `status` in the node's namespace, level
    WARN or OK, hardware_id and key 'node' the node's fully qualified name, then every
    figure (strings as they are, numbers as repr of a float), stamped now."""
    name = node.get_fully_qualified_name()
    entry = DiagnosticStatus(level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
                             name=status_name(status, node.get_namespace()),
                             hardware_id=name, message=message)
    entry.values = [KeyValue(key='node', value=name)] + [
        KeyValue(key=k, value=v if isinstance(v, str) else repr(float(v)))
        for k, v in figures.items()]
    msg = DiagnosticArray(status=[entry])
    msg.header.stamp = node.get_clock().now().to_msg()
    return msg
