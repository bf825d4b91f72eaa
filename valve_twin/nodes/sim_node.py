"""Simulation node: integrates the valve in soft real time and publishes its telemetry.

Publishes (sim-time stamps): /valve/telemetry (Float64MultiArray, [n x 5] block of every
sample t, x, v, p, q per chunk; reliable, keep-last 200), /valve/envelope (Float64MultiArray,
[n x 7] per chunk: min and max of x, v, p over each `scalar_rate` interval),
/valve/displacement and /valve/velocity (Float64), /valve/pressure (FluidPressure),
/valve/joint_states (JointState 'poppet': x, v, net force) at `scalar_rate`, low-passed
before decimation so that nothing aliases (`core.decimation`; sensor QoS), /clock, and
/diagnostics (timing, commands, integrator status), and /valve/model (std_msgs/String, a
JSON object of every ValveParams field; latched; again on every live change). A chunk's
messages are serialized for the whole chunk at once (`_cdr`); the envelope and the scalar
topics are written only while someone subscribes to them.

Follows /dyno/flow_command (Float64MultiArray [n x 2]: t [s], q [m^3/s], the dyno's samples
ahead of time; each applies at its own time, linear between) and, while no block stream
runs, plain /dyno/flow_rate commands (Float64, m^3/s, from the next sample on): the sim
stops listening to /dyno/flow_rate when the first block arrives (the dyno sends every
sample there too, 1000 callbacks/s that would change nothing) and listens again once the
blocks have stopped covering its time for PLAIN_AFTER_S of sim time. Parameters: every
field of ValveParams and SimConfig, settable live, and those of the services below.

Services (std_srvs/Trigger, private: /valve_sim/pause for the default node name):

- ~/pause: freeze. No telemetry, no /clock (it stays at the last sample's time, so the
  dyno's sim-time timer and look-ahead stop with it), no clock lock in /diagnostics (its
  keys are nan: no sample is due). Pausing a paused sim succeeds and changes nothing.
- ~/resume: run on from the frozen state; sim time is continuous across the pause and the
  clock lock is re-anchored at (now, the last sample's time), published at once, so no
  burst catches up the pause and no overrun is counted.
- ~/step (while paused): advance by the parameter `step_duration` [s of sim time, rounded
  to whole output samples], as fast as possible (waiting for the dyno's blocks as with
  real_time_factor 0), then stay paused; the response comes when the step has ended.
- ~/reset: the valve at rest (x = v = p = 0) from the next sample on; ~/reset_to_state:
  in the state of the parameters reset_x [m], reset_v [m/s], reset_p [Pa]. Sim time runs
  on (the reset state is the sample one period after the last; /clock stays monotonic)
  and the flow input stays what the dyno commands at that time; `reset_sim_time` in
  /diagnostics says when the reset state starts (the monitor restarts its detector
  there). A reset keeps a paused sim paused.

Diagnostics ('valve_sim: timing', hardware_id and key 'node': the node's fully qualified
name): ERROR while the integrator holds after a failure; otherwise WARN or ERROR for
`_sim_control.HOLD_S` (5 s wall) after the last rejected command, overrun or failure
that reset the state, then OK again.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.task import Future

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger

from valve_twin.contract import (LOCK_KEYS, NODE_SIM, node_names, relative, SIM_PAUSE,
                                 SIM_RESET, SIM_RESET_TO_STATE, SIM_RESUME, SIM_STEP,
                                 status_name, STATUS_SIM)
from valve_twin.core.command_table import CommandTable
from valve_twin.core.decimation import Decimator
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel
from valve_twin.core.params import field_names, ValveParams
from valve_twin.core.run_config import SimConfig
from valve_twin.integrate.pacing import Pacer
from valve_twin.integrate.session import advance, ValveSession
from valve_twin.nodes._compile import compile_part
from valve_twin.integrate.status import Status
from valve_twin.nodes._cdr import envelope_cdr, scalar_cdr, telemetry_cdr
from valve_twin.nodes._convert import command_array, model_message, stamp
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._sim_control import (ERROR, HeldLevel, OK, reset_state, SimControl,
                                           step_target, WARN)
from valve_twin.nodes._spin import run_node
from valve_twin.nodes._subscribers import listeners_lacking
from valve_twin.nodes.graph_topics import (CLOCK, COMMAND_BLOCK_QOS, COMMAND_QOS, DEFAULT_QOS,
                                           DIAGNOSTICS, DISPLACEMENT, ENVELOPE, FLOW_COMMAND,
                                           FLOW_RATE, JOINT_STATES, MODEL, MODEL_QOS, PRESSURE,
                                           SCALAR_QOS, TELEMETRY, TELEMETRY_QOS, VELOCITY)

FAST_SPAN_CHUNKS = 5.0      # as fast as possible: sim time per chunk = 5 chunk periods
                            # (fewer, larger telemetry blocks for the subscribers)
FAST_BUDGET = 0.8           # ... and chunks back to back for 80 % of each timer period
PLAIN_AFTER_S = 1.0         # [s] sim time past the last block's end: plain commands again
FAST_WAIT_S = 1.0           # [s] wall: as fast as possible, wait this long for a block


READ_AT_START = frozenset({'initial_flow', 'wait_subscribers', 'wait_commands', 'wait_timeout'})
"""SimConfig fields the sim uses once, before its first chunk (read-only parameters); every
other field applies live."""

class SimNode(Node):
    """The valve twin's simulation node (see the module docstring for its interface)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_SIM, **kwargs)
        self.model_params = DataclassParameters(self, ValveParams(), self._on_model)
        self.config_params = DataclassParameters(self, SimConfig(), self._on_config,
                                                 read_only=READ_AT_START)
        cfg = self.config_params.current
        self.rejected_commands = 0
        self.last_rejection = ''
        self.superseded_commands = 0        # plain commands inside a block's time span
        self.commands = CommandTable()
        self._last_block_wall = -math.inf             # time.monotonic() of the last block
        self.levels = HeldLevel()       # WARN / ERROR held after their last cause
        self.samples_published = 0
        self.failures = 0
        self.holding = False
        self.paused = False
        self.resets = 0
        self.reset_sim_time = math.nan      # the first sample of the last reset's state
        self._step_to: float | None = None  # while a ~/step runs: the sim time it ends at
        self._step_done: Future | None = None
        self.control_params = DataclassParameters(self, SimControl())   # read at each call
        self._chunk_ms: list[float] = []
        self._announced = False
        compile_part('sim')         # load (or compile, saying so) before the clock starts
        self._new_session(0.0, np.zeros(3))
        now = time.monotonic()
        self.pacer = Pacer(cfg.real_time_factor, 0.0, now, self._max_lag(cfg))
        self._wall0, self._sim0 = now, 0.0
        self.pub_telemetry = self.create_publisher(Float64MultiArray, relative(TELEMETRY),
                                                   TELEMETRY_QOS)
        self.pub_envelope = self.create_publisher(Float64MultiArray, relative(ENVELOPE),
                                                  TELEMETRY_QOS)
        self.pub_x = self.create_publisher(Float64, relative(DISPLACEMENT), SCALAR_QOS)
        self.pub_v = self.create_publisher(Float64, relative(VELOCITY), SCALAR_QOS)
        self.pub_p = self.create_publisher(FluidPressure, relative(PRESSURE), SCALAR_QOS)
        self.pub_joint = self.create_publisher(JointState, relative(JOINT_STATES), SCALAR_QOS)
        self._scalar_pubs = (self.pub_x, self.pub_v, self.pub_p, self.pub_joint)
        self.pub_clock = self.create_publisher(Clock, relative(CLOCK), DEFAULT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DEFAULT_QOS)
        self.pub_model = self.create_publisher(String, relative(MODEL), MODEL_QOS)
        self._publish_model(self.model_params.current)
        self._plain_sub = None
        self._listen_plain(True)
        self.create_subscription(Float64MultiArray, relative(FLOW_COMMAND),
                                 self._on_command_block,
                                 COMMAND_BLOCK_QOS)
        self._waiting_since = now if cfg.wait_subscribers > 0 or cfg.wait_commands >= 1 \
            or cfg.wait_nodes else None
        self._timer = self.create_timer(cfg.chunk_period, self.step_chunk)
        self._diag_timer = self.create_timer(1.0 / cfg.diagnostics_rate, self.publish_diagnostics)
        self.create_service(Trigger, SIM_PAUSE, self._srv_pause)
        self.create_service(Trigger, SIM_RESUME, self._srv_resume)
        # its own group: the step's task awaits the chunk timer (of the default group)
        self.create_service(Trigger, SIM_STEP, self._srv_step,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self.create_service(Trigger, SIM_RESET, self._srv_reset)
        self.create_service(Trigger, SIM_RESET_TO_STATE, self._srv_reset_to_state)

    # -- configuration -------------------------------------------------------------------
    @staticmethod
    def _max_lag(cfg: SimConfig) -> float:
        return 5.0 * cfg.chunk_period * max(cfg.real_time_factor, 1.0)

    def _new_session(self, t0: float, y0: np.ndarray, flow: float | None = None,
                     continues: bool = False) -> None:
        """A fresh integration from (t0, y0); continues=True: t0 was already published."""
        cfg = self.config_params.current
        q = cfg.initial_flow if flow is None else flow
        self.session = ValveSession(ValveModel(self.model_params.current), constant_flow(q),
                                    y0=y0, t0=t0, rate_hz=cfg.output_rate, rtol=cfg.rtol)
        if continues:
            self.session.skip_first_sample()
        self.flow = q
        if self.commands.active:
            self.session.set_flow(self.commands.spec())
        self._decimator = Decimator(cfg.output_rate,
                                    max(1, int(round(cfg.output_rate / cfg.scalar_rate))), 4)
        self._scalar_index = 0

    def _on_model(self, params: ValveParams) -> None:
        self.session.set_model(ValveModel(params))
        self.holding = False
        self._publish_model(params)

    def _publish_model(self, params: ValveParams) -> None:
        """The model on /valve/model (latched): the monitor and recordings follow it."""
        self.pub_model.publish(model_message({n: getattr(params, n)
                                              for n in field_names(ValveParams)}))

    def _on_config(self, cfg: SimConfig) -> None:
        last = self.session.last_sample
        t = self.session.t_emitted
        y = last[1] if last else self.session.y.copy()
        self._new_session(t, y, self.flow, continues=last is not None)
        self.pacer = Pacer(cfg.real_time_factor, t, time.monotonic(), self._max_lag(cfg))
        self._wall0, self._sim0 = time.monotonic(), t
        self._timer.timer_period_ns = int(cfg.chunk_period * 1e9)
        self._diag_timer.timer_period_ns = int(1e9 / cfg.diagnostics_rate)
        self.holding = False

    # -- input ---------------------------------------------------------------------------
    def _on_flow(self, msg: Float64) -> None:
        cfg = self.config_params.current
        q = float(msg.data)
        if not math.isfinite(q):
            self._reject(f'flow command {q} m^3/s is not finite')
            return
        if self.commands.end >= self.session.t_emitted:     # a block covers now: it rules
            self.superseded_commands += 1
            return
        following_blocks = self.commands.active
        self.commands.clear()
        if abs(q) > cfg.flow_limit:
            if cfg.bad_command == 'reject':
                self._reject(f'flow command {q:.6g} m^3/s exceeds the limit '
                             f'{cfg.flow_limit:.6g} m^3/s')
                return
            q = math.copysign(cfg.flow_limit, q)
            self._reject(f'flow command {msg.data:.6g} m^3/s clamped to {q:.6g} m^3/s')
        if q != self.flow or following_blocks:
            self.flow = q
            self.session.set_flow(constant_flow(q))

    def _listen_plain(self, on: bool) -> None:
        """Subscribe to plain /dyno/flow_rate commands (on) or stop (off)."""
        if on and self._plain_sub is None:
            self._plain_sub = self.create_subscription(Float64, relative(FLOW_RATE), self._on_flow,
                                                       COMMAND_QOS)
        elif not on and self._plain_sub is not None:
            self.destroy_subscription(self._plain_sub)
            self._plain_sub = None

    def _on_command_block(self, msg: Float64MultiArray) -> None:
        """Flow samples (t [s], q [m^3/s]) ahead of time: each applies at its own time."""
        cfg = self.config_params.current
        t_now = self.session.t_emitted
        try:
            block = command_array(msg).copy()
        except ValueError:
            self._reject(f'flow command block of {len(msg.data)} values is not rows of t, q')
            return
        reason = self.commands.check(block, t_now)
        if reason:
            self._reject(reason)
            return
        over = np.abs(block[:, 1]) > cfg.flow_limit
        if over.any():
            worst = float(block[over, 1][np.argmax(np.abs(block[over, 1]))])
            if cfg.bad_command == 'reject':
                self._reject(f'flow command {worst:.6g} m^3/s exceeds the limit '
                             f'{cfg.flow_limit:.6g} m^3/s')
                return
            block[:, 1] = np.clip(block[:, 1], -cfg.flow_limit, cfg.flow_limit)
            self._reject(f'flow command {worst:.6g} m^3/s clamped to '
                         f'{math.copysign(cfg.flow_limit, worst):.6g} m^3/s')
        self.commands.merge(block, t_keep=t_now)
        self._last_block_wall = time.monotonic()
        self.session.set_flow(self.commands.spec())
        self._listen_plain(False)

    def _reject(self, reason: str) -> None:
        self.rejected_commands += 1
        self.last_rejection = reason
        self.levels.note('command', WARN, reason, time.monotonic())
        self.get_logger().warning(reason, throttle_duration_sec=1.0)

    # -- the real-time loop ----------------------------------------------------------------
    def step_chunk(self) -> None:
        """Timer callback: one chunk when clock-locked; chunks back to back for 80 % of the
        timer period when as fast as possible or stepping; nothing while paused."""
        if self.holding and self._step_to is not None:
            self._end_step()                       # a step cannot go on: it failed
        if self.holding or self._still_waiting() or (self.paused and self._step_to is None):
            return
        cfg = self.config_params.current
        if not self._announced:                    # the line a user (or a test) waits for
            self._announced = True
            self.get_logger().info(f'running: {self.pub_telemetry.topic_name} at '
                                   f'{cfg.output_rate:g} Hz, real-time factor '
                                   f'{cfg.real_time_factor:g}')
        start = time.perf_counter()
        stepping = self._step_to is not None
        while self.run_chunk() and (stepping or cfg.real_time_factor == 0):
            if stepping and self._step_reached() or \
                    time.perf_counter() - start >= FAST_BUDGET * cfg.chunk_period:
                break
        if stepping and (self._step_reached() or self.holding):
            self._end_step()

    def _still_waiting(self) -> bool:
        """Hold t = 0 until wait_subscribers telemetry subscribers match (or the timeout);
        the clock lock starts when the wait ends."""
        if self._waiting_since is None:
            return False
        cfg = self.config_params.current
        now = time.monotonic()
        lacking = listeners_lacking(self, self.pub_telemetry, cfg.wait_subscribers,
                                    node_names(cfg.wait_nodes))
        dyno_pending = not self.commands.active and (
            cfg.wait_commands >= 1 or self.count_publishers(relative(FLOW_COMMAND)) > 0)
        if (lacking or dyno_pending) and now - self._waiting_since < cfg.wait_timeout:
            return True
        for text in lacking:
            self.get_logger().warning(f'starting with telemetry {text} after '
                                      f'{cfg.wait_timeout:g} s')
        if dyno_pending:
            self.get_logger().warning(f'starting without a flow command block after '
                                      f'{cfg.wait_timeout:g} s')
        self._waiting_since = None
        self.pacer.rebase(self.session.t_emitted, now)
        self._wall0, self._sim0 = now, self.session.t_emitted
        self.publish_diagnostics()            # the lock, at once: the monitor's lag needs it
        return False

    def run_chunk(self) -> bool:
        """Advance to the pacer's target and publish the samples; False after a failure
        or when nothing could be advanced.

        As fast as possible (RTF 0) with a dyno streaming blocks, the target is also held
        at the last command sample (the sim goes as fast as its input comes), unless no
        block came for FAST_WAIT_S of wall time (then it runs on, holding the last one)."""
        cfg = self.config_params.current
        overruns = self.pacer.overruns
        fast_span = FAST_SPAN_CHUNKS * cfg.chunk_period
        if self._step_to is not None:                  # a step: as fast as possible
            target = min(self.session.t_emitted + fast_span, self._step_to)
        else:
            target = self.pacer.target(time.monotonic(), self.session.t_emitted, fast_span)
        if self.pacer.overruns > overruns:
            self.levels.note('overrun', WARN, f'overruns ({self.pacer.overruns} so far)',
                             time.monotonic())
        if (cfg.real_time_factor == 0 or self._step_to is not None) and \
                self.commands.active and time.monotonic() - self._last_block_wall < FAST_WAIT_S:
            target = min(target, self.commands.end)
            if target <= self.session.t_emitted:
                return False                           # wait for the dyno's next block
        t0 = time.perf_counter()
        t_before = self.session.t_emitted
        chunk = advance(self.session, target)
        self._chunk_ms.append((time.perf_counter() - t0) * 1e3)
        if chunk.t.size:
            self.commands.note_advance(t_before, float(chunk.t[-1]))
            if self._plain_sub is None and \
                    chunk.t[-1] > self.commands.end + PLAIN_AFTER_S:   # the blocks stopped
                self._listen_plain(True)
        if chunk.t.size:
            self._publish(chunk)
        if chunk.status != Status.SUCCESS:
            self._on_failure(chunk.status)
            return False
        return True

    def _on_failure(self, status: Status) -> None:
        self.failures += 1
        dump = os.environ.get('VALVE_TWIN_DUMP_FAILURES')
        if dump and self.failures <= 3:
            ss = self.session
            np.savez(f'{dump}_{os.getpid()}_{self.failures}.npz', fs=ss.fs, ist=ss.ist, cs=ss.cs,
                     y=ss.y, y_old=ss.y_old, dense=ss.dense, h_mem=ss.h_mem,
                     spec=ss.flow_spec, pv=ss.model.pv, last=np.append(ss.last_sample[0],
                                                                      ss.last_sample[1]))
        self.get_logger().error(f'integrator stopped ({self.failures} so far): {status.message}',
                                throttle_duration_sec=5.0)
        cfg = self.config_params.current
        if cfg.on_failure == 'hold':
            self.holding = True
            return
        self.levels.note('failure', ERROR, f'integrator failed {self.failures} time(s); '
                         'state reset to rest', time.monotonic())
        self._new_session(self.session.t_emitted, np.zeros(3), self.flow,
                          continues=self.session.last_sample is not None)

    def _publish(self, chunk) -> None:
        """One chunk's messages, serialized here for the whole chunk (`_cdr`): telemetry,
        envelope, the scalar topics' samples picked from the decimated ones, /clock.

        The envelope and the scalar topics (volatile: a sample written while no reader is
        matched reaches no one) are built and written only while someone subscribes; the
        decimator runs on regardless, so that a late subscriber gets the same samples."""
        self.pub_telemetry.publish(telemetry_cdr(chunk.t, chunk.y, chunk.q))
        self.samples_published += chunk.t.size
        model = self.session.model
        force = model.net_force(chunk.y.T)
        low = self._decimator.push(chunk.t, np.column_stack([chunk.y, force]))
        if low.t.size and self.pub_envelope.get_subscription_count():
            self.pub_envelope.publish(envelope_cdr(low.t, low.low, low.high))
        rtf = self.config_params.current.real_time_factor
        if rtf == 0.0:            # as fast as possible: one scalar sample per block
            picks = slice(low.t.size - 1, low.t.size)
        else:                     # scalar_rate in sim time, at most scalar_rate per wall s
            step = max(1, int(round(rtf)))
            picks = slice((-self._scalar_index) % step, low.t.size, step)
        values = low.values[picks]
        pubs = self._scalar_pubs
        listened = [pub.get_subscription_count() > 0 for pub in pubs]
        if values.shape[0] and any(listened):
            topics = [msgs for msgs, on in zip(scalar_cdr(low.t[picks], *values.T), listened,
                                               strict=True) if on]
            on_pubs = [pub for pub, on in zip(pubs, listened, strict=True) if on]
            for sample in zip(*topics, strict=True):      # sample by sample, x v p joint
                for pub, msg in zip(on_pubs, sample, strict=True):
                    pub.publish(msg)
        self._scalar_index += low.t.size
        self.pub_clock.publish(Clock(clock=stamp(chunk.t[-1])))

    # -- control services ------------------------------------------------------------------

    def pause(self) -> None:
        """Freeze: no chunk, no /clock, no clock lock (published at once)."""
        self.paused = True
        self.publish_diagnostics()

    def resume(self) -> None:
        """Run on from the last sample: the clock lock re-anchored at now (published at
        once), the wait for the dyno's blocks restarted."""
        self.paused = False
        now = time.monotonic()
        self.pacer.rebase(self.session.t_emitted, now)
        self._wall0, self._sim0 = now, self.session.t_emitted
        if self.commands.active:
            self._last_block_wall = now
        self.publish_diagnostics()

    def reset(self, y0: np.ndarray) -> float:
        """The valve in state y0 (x, v, p) from the next output sample on; returns its time."""
        last = self.session.last_sample
        t0 = self.session.t_emitted + (1.0 / self.config_params.current.output_rate
                                       if last is not None else 0.0)
        self._new_session(t0, y0, self.flow)
        self.holding = False
        self.resets += 1
        self.reset_sim_time = t0
        self.publish_diagnostics()                # the monitor restarts its detector at t0
        return t0

    def _step_reached(self) -> bool:
        return self._step_to is not None and \
            self.session.t_emitted >= self._step_to - 0.5 / self.config_params.current.output_rate

    def _end_step(self) -> None:
        done, self._step_done, self._step_to = self._step_done, None, None
        if done is not None and not done.done():
            done.set_result(not self.holding)
        self.publish_diagnostics()

    def _srv_pause(self, request: Trigger.Request, response: Trigger.Response):
        response.success = True
        t = self.session.t_emitted
        response.message = f'already paused at sim t = {t:.6f} s' if self.paused else \
            f'paused at sim t = {t:.6f} s'
        if not self.paused:
            self.pause()
        return response

    def _srv_resume(self, request: Trigger.Request, response: Trigger.Response):
        t = self.session.t_emitted
        if self._step_to is not None:
            response.success, response.message = False, 'a step is in progress'
        elif not self.paused:
            response.success, response.message = True, f'already running at sim t = {t:.6f} s'
        else:
            self.resume()
            response.success, response.message = True, f'resumed at sim t = {t:.6f} s'
        return response

    async def _srv_step(self, request: Trigger.Request, response: Trigger.Response):
        """Advance by step_duration as fast as possible (in the chunk timer), then answer."""
        cfg = self.config_params.current
        t = self.session.t_emitted
        reason = ('not paused (call ~/pause first)' if not self.paused else
                  'a step is in progress' if self._step_to is not None else
                  'the integrator holds after a failure' if self.holding else '')
        try:
            target = step_target(t, self.control_params.current.step_duration, cfg.output_rate)
        except ValueError as exc:
            reason = reason or str(exc)
        if reason:
            response.success, response.message = False, reason
            return response
        self._step_to = target
        self._step_done = done = Future()
        if self.commands.active:
            self._last_block_wall = time.monotonic()
        ok = await done
        t_end = self.session.t_emitted
        response.success = bool(ok)
        response.message = (f'stepped from sim t = {t:.6f} s to {t_end:.6f} s' if ok else
                            f'integrator failed at sim t = {t_end:.6f} s during the step')
        return response

    def _srv_reset(self, request: Trigger.Request, response: Trigger.Response):
        return self._reset_response(np.zeros(3), response)

    def _srv_reset_to_state(self, request: Trigger.Request, response: Trigger.Response):
        params = self.model_params.current
        try:
            ctl = self.control_params.current
            y0 = reset_state(ctl.reset_x, ctl.reset_v, ctl.reset_p, params.lift_min,
                             params.lift_max)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        return self._reset_response(y0, response)

    def _reset_response(self, y0: np.ndarray, response: Trigger.Response):
        if self._step_to is not None:
            response.success, response.message = False, 'a step is in progress'
            return response
        t0 = self.reset(y0)
        response.success = True
        response.message = (f'reset to x = {y0[0]:g} m, v = {y0[1]:g} m/s, p = {y0[2]:g} Pa '
                            f'at sim t = {t0:.6f} s')
        return response

    # -- diagnostics -----------------------------------------------------------------------
    def timing(self) -> dict[str, float]:
        """Achieved RTF since the last (re)start or resume, chunk compute times [ms],
        counters, the control state (paused 1 or 0, resets, reset_sim_time)."""
        waiting = self._waiting_since is not None or self.paused
        sim = self.session.t_emitted - self._sim0
        wall = time.monotonic() - self._wall0
        ms = self._chunk_ms or [0.0]
        return {'achieved_rtf': sim / wall if wall > 0 else 0.0,
                'chunk_ms_mean': float(np.mean(ms)), 'chunk_ms_max': float(np.max(ms)),
                'overruns': self.pacer.overruns, 'rejected_commands': self.rejected_commands,
                'superseded_commands': self.superseded_commands,
                'command_blocks': self.commands.blocks,
                'command_starved_s': self.commands.starved_s,
                'samples_published': self.samples_published, 'failures': self.failures,
                'sim_time': self.session.t_emitted, 'paused': float(self.paused),
                'resets': self.resets, 'reset_sim_time': self.reset_sim_time,
                # the wall-clock lock (time.monotonic, the same clock in every process):
                # sample t is due at lock_wall0 + (t - lock_sim0) / real_time_factor;
                # none while sim time is held at its start or paused (nan: no sample due)
                **dict(zip(LOCK_KEYS, (math.nan if waiting else self.pacer.wall0,
                                       math.nan if waiting else self.pacer.t_sim0,
                                       self.pacer.rtf), strict=True))}

    def state_text(self) -> str:
        """What the sim does now: running, paused, stepping or waiting at its start."""
        t = self.session.t_emitted
        if self._step_to is not None:
            return f'stepping to sim t = {self._step_to:.6f} s'
        if self.paused:
            return f'paused at sim t = {t:.6f} s'
        if self._waiting_since is not None:
            return 'waiting at sim t = 0 for subscribers and commands'
        return 'running'

    def publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[self.diagnostic_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)
        self._chunk_ms = self._chunk_ms[-100:]

    def diagnostic_status(self) -> DiagnosticStatus:
        """The current state: ERROR while holding after a failure, else the worst cause
        of the last HOLD_S (HeldLevel), else OK with what the sim does."""
        stats = self.timing()
        held = self.levels.current(time.monotonic())
        if self.holding:
            level, message = ERROR, 'integrator failed; holding the last state'
        elif held is not None:
            level, message = held
        else:
            level, message = OK, self.state_text()
        node = self.get_fully_qualified_name()
        status = DiagnosticStatus(level=bytes([level]),
                                  name=status_name(STATUS_SIM, self.get_namespace()),
                                  hardware_id=node,
                                  message=message)
        status.values = [KeyValue(key='node', value=node)] + [
            KeyValue(key=k, value=repr(float(v))) for k, v in stats.items()]
        return status


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin sim` and `valve-twin sim`."""
    return run_node(SimNode, list(sys.argv if args is None else args), doc=__doc__, name='sim',
                    events=True)


if __name__ == '__main__':
    sys.exit(main())
