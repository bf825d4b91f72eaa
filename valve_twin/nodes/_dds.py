"""The graph's DDS settings (Fast DDS under rmw_fastrtps_cpp), as environment variables.

- Loopback only, by default: FASTDDS_DEFAULT_PROFILES_FILE points at `dds/loopback.xml`
  (a UDPv4 transport allowed on 127.0.0.1 only, shared memory, unicast discovery on
  127.0.0.1), so that no socket of a node listens on another address. rmw_fastrtps
  replaces a profile's transports with its own (UDP on every interface) when
  ROS_AUTOMATIC_DISCOVERY_RANGE is LOCALHOST, so the loopback profile runs with
  SYSTEM_DEFAULT instead: discovery stays on this machine because the profile's transport
  reaches nothing else. Other ROS 2 processes of this machine on the same domain (a
  `ros2 topic echo` with its default settings) still find the graph.
- `network=True` (`valve-twin up --network`, or VALVE_TWIN_NETWORK=1 in the environment,
  which also reaches a node started alone): Fast DDS's built-in transports on every
  interface, and ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET unless it is set.
- A FASTDDS_DEFAULT_PROFILES_FILE of the user's own wins over both: it is left as it is
  (and ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST, rmw's own localhost set-up).
- Always, unless set: RMW_FASTRTPS_PUBLICATION_MODE=ASYNCHRONOUS: a publisher hands its
  sample to Fast DDS's sending thread and returns, so a reader that stalls (a stopped
  recorder, a slow `ros2 topic echo`) costs that reader samples, never the publisher's
  (the sim's) time; rmw_fastrtps's default is synchronous, sending in publish().

No ROS import: the launcher computes its children's environment with it before any rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

PROFILES_ENV = 'FASTDDS_DEFAULT_PROFILES_FILE'
RANGE_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
NETWORK_ENV = 'VALVE_TWIN_NETWORK'          #: 1: the graph reachable from the network
LOOPBACK_PROFILE = Path(__file__).resolve().parent / 'dds' / 'loopback.xml'
_OURS = 'VALVE_TWIN_DDS_PROFILE'            # marks the profile variable as set by us


def network_requested(env: Mapping[str, str]) -> bool:
    """Whether env asks for the network (VALVE_TWIN_NETWORK set, not empty or 0)."""
    return env.get(NETWORK_ENV, '').strip().lower() not in ('', '0', 'false', 'no')


def dds_environment(env: Mapping[str, str], network: bool | None = None) -> dict[str, str]:
    """env with the graph's DDS settings (module docstring); network=None: from env.

    Idempotent: a child given the launcher's result computes the same settings again."""
    out = dict(env)
    if network is None:
        network = network_requested(out)
    elif network:
        out[NETWORK_ENV] = '1'
    else:
        out.pop(NETWORK_ENV, None)
    out.setdefault('RMW_FASTRTPS_PUBLICATION_MODE', 'ASYNCHRONOUS')
    ours = out.get(_OURS) is not None and out.get(PROFILES_ENV) == out.get(_OURS)
    if out.get(PROFILES_ENV) and not ours:
        out.setdefault(RANGE_ENV, 'LOCALHOST')  # the user's own profile: as it says
        return out
    if network:
        for name in (PROFILES_ENV, _OURS):
            out.pop(name, None)
        if out.get(RANGE_ENV, 'SYSTEM_DEFAULT') == 'SYSTEM_DEFAULT' and ours:
            out.pop(RANGE_ENV, None)            # the loopback mode's setting, not the user's
        out.setdefault(RANGE_ENV, 'SUBNET')
        return out
    out[PROFILES_ENV] = out[_OURS] = str(LOOPBACK_PROFILE)
    if out.get(RANGE_ENV, 'LOCALHOST') == 'LOCALHOST':
        out[RANGE_ENV] = 'SYSTEM_DEFAULT'       # LOCALHOST would replace the profile
    return out


def apply(network: bool | None = None) -> None:
    """Set this process's environment to the graph's DDS settings (before rclpy.init)."""
    settings = dds_environment(os.environ, network)
    for name in set(os.environ) - set(settings):
        del os.environ[name]
    os.environ.update(settings)
