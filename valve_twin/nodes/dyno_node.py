"""Dynamometer-profile node: the commanded flow rate of a profile, sampled on sim time.

The profile is sampled at `rate` in sim time (the node clock; with use_sim_time, the
default of this node, it follows the simulation's /clock, whatever that clock's own rate).
Publishes:

- /dyno/flow_command (std_msgs/Float64MultiArray, [n x 2] rows t [s sim time], q [m^3/s];
  reliable + transient-local, depth 1): the samples from now to `lookahead` ahead, with
  the profile's jumps (a step rises within 1 us) and corners between them, sent again as
  time passes and at once when the profile changes. The sim applies each
  sample at its own time (linear between samples), so the profile reaches the valve
  sample by sample, not one value per /clock tick.
- /dyno/flow_rate (std_msgs/Float64, m^3/s; reliable, keep-last 10): every sample as its
  time comes, for plots and for tools that send plain commands.

Nothing here runs on wall time: while the sim is paused its /clock stays, so no sample
comes due and no block is sent (the profile does not ramp on while the valve is frozen);
on resume or a step the profile goes on from the sim time it stopped at. A reset of the
sim keeps its time, so the profile runs on as well.

Parameters: every field of DynoConfig (profile kind and its parameters), settable live.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from rclpy.node import Node

from std_msgs.msg import Float64, Float64MultiArray

from valve_twin.core.flow_input import flow_at, samples_with_corners
from valve_twin.core.run_config import DynoConfig
from valve_twin.io.profile_files import profile_from_config
from valve_twin.nodes._convert import command_block
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import run_node
from valve_twin.contract import NODE_DYNO, relative
from valve_twin.nodes.graph_topics import (COMMAND_BLOCK_QOS, COMMAND_QOS, FLOW_COMMAND,
                                           FLOW_RATE)

MAX_BURST_S = 1.0
"""[s] at most this much sim time of /dyno/flow_rate samples is sent at once (a clock
that jumps far ahead is not replayed sample by sample)."""
REFRESH = 0.25
"""A new block is sent once this share of the look-ahead has passed."""


class DynoNode(Node):
    """The dyno: Q(t) of the configured profile on /dyno/flow_command and /dyno/flow_rate."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_DYNO, **kwargs)
        self.config = DataclassParameters(self, DynoConfig(), self._on_config,
                                          check=profile_from_config)
        self.spec = profile_from_config(self.config.current)
        self.published = 0              #: /dyno/flow_rate samples
        self.blocks = 0                 #: /dyno/flow_command blocks
        self._next_k: int | None = None   # grid index of the next /dyno/flow_rate sample
        self._block_t = -math.inf         # sim time the last block started at
        self.pub = self.create_publisher(Float64, relative(FLOW_RATE), COMMAND_QOS)
        self.pub_block = self.create_publisher(Float64MultiArray, relative(FLOW_COMMAND),
                                               COMMAND_BLOCK_QOS)
        self._timer = self.create_timer(1.0 / self.config.current.rate, self.publish_flow)
        self.publish_block(self.now_s())          # latched: the sim has it before t = 0

    def _on_config(self, cfg: DynoConfig) -> None:
        self.spec = profile_from_config(cfg)
        self._timer.timer_period_ns = int(1e9 / cfg.rate)
        self._next_k = None
        self.publish_block(self.now_s())          # the new profile overrides what was sent

    def now_s(self) -> float:
        """The node clock's time [s] (sim time under use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def flow_now(self) -> float:
        """Q [m^3/s] of the profile at the node clock's time."""
        return float(flow_at(self.now_s(), self.spec))

    def samples(self, t_from: float, t_to: float) -> tuple[np.ndarray, np.ndarray]:
        """The profile's grid samples k / rate in [t_from, t_to] [s], and its jumps and
        corners between them (`flow_input.samples_with_corners`): (t [s], q [m^3/s])."""
        rate = self.config.current.rate
        k = np.arange(math.ceil(t_from * rate - 1e-9), math.floor(t_to * rate + 1e-9) + 1)
        return samples_with_corners(self.spec, k / rate)

    def publish_block(self, t: float) -> None:
        """The samples from t [s] to t + lookahead on /dyno/flow_command."""
        ts, qs = self.samples(t, t + self.config.current.lookahead)
        if ts.size:
            self.pub_block.publish(command_block(ts, qs))
            self.blocks += 1
            self._block_t = t

    def publish_flow(self) -> None:
        """Timer: the samples whose time has come on /dyno/flow_rate; a new block when due."""
        cfg = self.config.current
        t = self.now_s()
        k_now = math.floor(t * cfg.rate + 1e-9)
        if self._next_k is None or self._next_k > k_now + 1:     # start, or time went back
            self._next_k = k_now
            self._block_t = -math.inf
        first = max(self._next_k, k_now - int(MAX_BURST_S * cfg.rate))
        for k in range(first, k_now + 1):
            self.pub.publish(Float64(data=float(flow_at(k / cfg.rate, self.spec))))
            self.published += 1
        self._next_k = k_now + 1
        if t - self._block_t >= REFRESH * cfg.lookahead:
            self.publish_block(t)


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin dyno` and `valve-twin dyno`."""
    argv = list(sys.argv if args is None else args)
    asks_help = any(a in ('-h', '--help') for a in argv[1:]) and '--ros-args' not in argv
    if not asks_help and not any('use_sim_time' in a for a in argv):   # follow /clock
        argv += ['--ros-args', '-p', 'use_sim_time:=true']
    return run_node(DynoNode, argv, doc=__doc__, name='dyno')


if __name__ == '__main__':
    sys.exit(main())
