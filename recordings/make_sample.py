"""Write recordings/sample_chatter.mcap: a small, deterministic recording of the graph.

A heavy poppet (mass = 0.0205 kg, the paper's Tab. 1 row) at rest, the dyno stepping the
flow from 0 to 100 L/min at t = 0.1 s, 0.6 s of sim time: the poppet opens, hits the
upper stop and chatters; the monitor's alarm rises. The messages are what the live graph
publishes (the sim's telemetry blocks per 20 ms chunk, its envelope blocks, its 1 kHz
low-passed scalar topics and /clock, the dyno's 1 kHz flow samples and its look-ahead
command blocks, the sim's /valve/model, the monitor's /valve/chatter), computed offline
with the same core and converters, stamped with sim time from 2026-01-01T00:00:00Z and
serialized by mcap_ros2's CDR encoder (zero padding; rclpy's leaves the padding bytes
uninitialised), so the file is the same bytes on every machine. The model parameters go into a
`valve_twin` metadata record, with the monitor's alarm changes at their exact sim times.

    python recordings/make_sample.py [OUT.mcap]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Float64

from valve_twin.contract import (CHATTER, CLOCK, ENVELOPE, FLOW_COMMAND, FLOW_RATE, MODEL,
                                 OUTPUT_RATE_HZ, SCALAR_TOPICS, TELEMETRY)
from valve_twin.core.decimation import Decimator
from valve_twin.core.flow_input import flow_at, table_flow
from valve_twin.core.model import LPM, ValveModel
from valve_twin.core.params import field_names, ValveParams
from valve_twin.integrate.session import advance, ValveSession
from valve_twin.io.log_config import RecordConfig
from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
from valve_twin.io.msg_definitions import schema_text
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.nodes._convert import (command_block, envelope_block, model_message,
                                       scalar_messages, stamp, telemetry_block)
from valve_twin.nodes._qos_yaml import qos_to_yaml
from valve_twin.nodes.graph_topics import GRAPH_TOPICS

OUT = Path(__file__).with_name('sample_chatter.mcap')
EPOCH_NS = 1_767_225_600 * 10**9          # 2026-01-01T00:00:00Z
MASS = 0.0205                             # [kg]
Q_STEP = 100.0 * LPM                      # [m^3/s]
T_STEP = 0.1                              # [s]
DURATION = 0.6                            # [s] sim time
CHUNK = 0.02                              # [s] sim time per telemetry block
RATE_HZ = OUTPUT_RATE_HZ
SCALAR_EVERY = 20                         # 1 kHz scalar topics
LOOKAHEAD = 1.0                           # [s] the dyno's command blocks (its default)
TOPICS = [TELEMETRY, *SCALAR_TOPICS, ENVELOPE, FLOW_RATE, FLOW_COMMAND, CHATTER, MODEL, CLOCK]


class _FixedClock:
    """Wall clock for the recorder's chunk/fsync intervals: never due (size-only chunks)."""

    def __call__(self) -> float:
        return 0.0


def main(out: Path = OUT) -> Path:
    params = ValveParams().replace(mass=MASS)
    model = ValveModel(params)
    spec = table_flow([0.0, T_STEP], [0.0, Q_STEP], hold=True)
    session = ValveSession(model, spec, rate_hz=RATE_HZ)
    monitor = OnlineMonitor(model, MonitorConfig(), RATE_HZ)
    if out.exists():
        out.unlink()
    recorder = McapRecorder(out, RecordConfig(fsync_interval=0.0), clock=_FixedClock())
    encoders = {}
    for topic in TOPICS:
        t = GRAPH_TOPICS[topic]
        recorder.add_channel(ChannelSpec(topic, t.type_name, schema_text(t.type_name),
                                         {'offered_qos_profiles': qos_to_yaml(t.qos)}))
        encoders[topic] = serialize_dynamic(t.type_name, schema_text(t.type_name))[t.type_name]

    pending: list[tuple[int, int, str, object]] = []

    def write(topic: str, msg, t: float) -> None:
        pending.append((EPOCH_NS + int(round(t * 1e9)), len(pending), topic, msg))

    def flush() -> None:                  # each chunk's messages in log-time order
        for ns, _, topic, msg in sorted(pending):
            recorder.write(topic, encoders[topic](msg), ns, ns)
        pending.clear()

    decimator = Decimator(RATE_HZ, SCALAR_EVERY, 4)
    write(CHATTER, Bool(data=False), 0.0)
    write(MODEL, model_message({n: getattr(params, n) for n in field_names(ValveParams)}),
          0.0)
    alarms = []
    n_chunks = int(round(DURATION / CHUNK))
    for k in range(n_chunks):
        t_end = (k + 1) * CHUNK
        for i in range(k * int(CHUNK * 1000), (k + 1) * int(CHUNK * 1000)):
            write(FLOW_RATE, Float64(data=float(flow_at(i * 1e-3, spec))), i * 1e-3)
        if k % 13 == 0:                       # a block once a quarter of the look-ahead passed
            ahead = np.arange(int(round(k * CHUNK * 1000)),
                              int(round((k * CHUNK + LOOKAHEAD) * 1000)) + 1) / 1000
            q_ahead = np.array([flow_at(float(ti), spec) for ti in ahead])
            write(FLOW_COMMAND, command_block(ahead, q_ahead), k * CHUNK)
        chunk = advance(session, t_end)
        write(TELEMETRY, telemetry_block(chunk.t, chunk.y, chunk.q), t_end)
        low = decimator.push(chunk.t, np.column_stack([chunk.y, model.net_force(chunk.y.T)]))
        write(ENVELOPE, envelope_block(low.t, low.low, low.high), t_end)
        for i in range(low.t.size):
            msgs = scalar_messages(low.t[i], *low.values[i])
            for topic, msg in zip(SCALAR_TOPICS, msgs, strict=True):
                write(topic, msg, float(low.t[i]))
        write(CLOCK, Clock(clock=stamp(chunk.t[-1])), t_end)
        block = np.column_stack([chunk.t, chunk.y, chunk.q])
        for event in monitor.push(block):
            write(CHATTER, Bool(data=event.active), max(event.t, t_end))
            alarms.append([float(event.t), bool(event.active)])
        flush()
    recorder.add_metadata('valve_twin', {
        'description': __doc__.split('\n\n')[1].replace('\n', ' '),
        'params': json.dumps({'mass': MASS}), 'flow_step_lpm': '100', 't_step_s': str(T_STEP),
        'alarms': json.dumps(alarms)})          # [sim time s, raised], exact
    recorder.close()
    return out


if __name__ == '__main__':
    print(main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT))
