"""Dynamometer-profile node: publishes the commanded flow rate of a profile on sim time.

Publishes /dyno/flow_rate (std_msgs/Float64, m^3/s; reliable, keep-last 10) at `rate`
(a steady wall-clock timer reading the node clock, so with use_sim_time it follows the
simulation's /clock, which is the default of this node). Parameters: every field of
DynoConfig (profile kind and its parameters), settable live.
"""

from __future__ import annotations

import sys

from rclpy.node import Node

from std_msgs.msg import Float64

from valve_twin.core.flow_input import flow_at
from valve_twin.core.run_config import DynoConfig
from valve_twin.io.profile_files import profile_from_config
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import run_node
from valve_twin.nodes.graph_topics import COMMAND_QOS



class DynoNode(Node):
    """The dyno: Q(t) of the configured profile on /dyno/flow_rate."""

    def __init__(self, **kwargs) -> None:
        super().__init__('valve_dyno', **kwargs)
        self.config = DataclassParameters(self, DynoConfig(), self._on_config,
                                          check=profile_from_config)
        self.spec = profile_from_config(self.config.current)
        self.published = 0
        self.pub = self.create_publisher(Float64, '/dyno/flow_rate', COMMAND_QOS)
        self._timer = self.create_timer(1.0 / self.config.current.rate, self.publish_flow)

    def _on_config(self, cfg: DynoConfig) -> None:
        self.spec = profile_from_config(cfg)
        self._timer.timer_period_ns = int(1e9 / cfg.rate)

    def flow_now(self) -> float:
        """Q [m^3/s] of the profile at the node clock's time."""
        t = self.get_clock().now().nanoseconds * 1e-9
        return float(flow_at(t, self.spec))

    def publish_flow(self) -> None:
        self.pub.publish(Float64(data=self.flow_now()))
        self.published += 1


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin dyno` and `valve-twin dyno`."""
    argv = list(sys.argv if args is None else args)
    asks_help = any(a in ('-h', '--help') for a in argv[1:]) and '--ros-args' not in argv
    if not asks_help and not any('use_sim_time' in a for a in argv):   # follow /clock
        argv += ['--ros-args', '-p', 'use_sim_time:=true']
    return run_node(DynoNode, argv, doc=__doc__, name='dyno')


if __name__ == '__main__':
    sys.exit(main())
