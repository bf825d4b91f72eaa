"""The graph's contract (`valve_twin.contract`) pinned: the one test that writes it out.

Every node, io module, bench script and other test imports the names; this file states
their values (a change here changes the graph's interface: docs/topics.md, recordings,
other tools), checks that the sim node and the topic table publish what the contract
says, and that no other source writes one of its values out.
"""

from __future__ import annotations

import ast
import re

import numpy as np

from conftest import REPO
from valve_twin import contract
from valve_twin.core.params import ValveParams

TOPICS = {name: getattr(contract, name) for name in (
    'TELEMETRY', 'ENVELOPE', 'DISPLACEMENT', 'VELOCITY', 'PRESSURE', 'JOINT_STATES', 'MODEL',
    'CHATTER', 'CHATTER_WARNING', 'STABILITY_MARGIN', 'FLOW_RATE', 'FLOW_COMMAND', 'CLOCK',
    'DIAGNOSTICS', 'ROSOUT', 'RIG_PRESSURE',
    'RIG_LIFT', 'TRACKER_RESIDUAL', 'TRACKER_MISMATCH')}


def test_the_contract_values():
    assert TOPICS == {
        'TELEMETRY': '/valve/telemetry', 'ENVELOPE': '/valve/envelope',
        'DISPLACEMENT': '/valve/displacement', 'VELOCITY': '/valve/velocity',
        'PRESSURE': '/valve/pressure', 'JOINT_STATES': '/valve/joint_states',
        'MODEL': '/valve/model', 'CHATTER': '/valve/chatter',
        'CHATTER_WARNING': '/valve/chatter_warning',
        'STABILITY_MARGIN': '/valve/stability_margin',
        'FLOW_RATE': '/dyno/flow_rate', 'FLOW_COMMAND': '/dyno/flow_command',
        'CLOCK': '/clock', 'DIAGNOSTICS': '/diagnostics', 'ROSOUT': '/rosout',
        'RIG_PRESSURE': '/rig/pressure', 'RIG_LIFT': '/rig/lift',
        'TRACKER_RESIDUAL': '/tracker/residual', 'TRACKER_MISMATCH': '/tracker/mismatch'}
    assert contract.SCALAR_TOPICS == ('/valve/displacement', '/valve/velocity',
                                      '/valve/pressure', '/valve/joint_states')
    assert contract.RECOMPUTED_ON_REPLAY == ('/valve/chatter', '/valve/chatter_warning',
                                             '/valve/stability_margin', '/diagnostics',
                                             '/rosout')
    assert contract.TELEMETRY_COLUMNS == ('t', 'x', 'v', 'p', 'q')
    assert (contract.T, contract.X, contract.V, contract.P, contract.Q) == (0, 1, 2, 3, 4)
    assert contract.N_TELEMETRY == 5
    assert contract.COMMAND_COLUMNS == ('t', 'q')
    assert contract.ENVELOPE_COLUMNS == ('t', 'x_min', 'x_max', 'v_min', 'v_max', 'p_min',
                                         'p_max')
    assert contract.MARGIN_COLUMNS == ('t', 'q', 'growth_rate', 'frequency_hz',
                                       'damping_ratio', 'distance', 'nearest_lo',
                                       'nearest_hi', 'multiple', 'bistable')
    assert (contract.OUTPUT_RATE_HZ, contract.SCALAR_RATE_HZ) == (20000.0, 1000.0)
    assert (contract.STATUS_SIM, contract.STATUS_MONITOR, contract.STATUS_RECORD,
            contract.STATUS_VIZ, contract.STATUS_TRACKER) == (
        'valve_sim: timing', 'valve_monitor: chatter', 'valve_record: status',
        'valve_viz: status', 'valve_tracker: mismatch')
    assert contract.TRACKER_COLUMNS == ('t0', 't1', 'r_mean', 'r_rms', 'r_freq', 'r_lift',
                                        'z_mean', 'z_rms', 'z_freq', 'z_lift', 'cusum',
                                        'bias', 'alarm')
    assert contract.LOCK_KEYS == ('lock_wall0', 'lock_sim0', 'real_time_factor')
    assert contract.SIM_SERVICES == (contract.SIM_PAUSE, contract.SIM_RESUME, contract.SIM_STEP,
                                     contract.SIM_RESET, contract.SIM_RESET_TO_STATE) == (
        '~/pause', '~/resume', '~/step', '~/reset', '~/reset_to_state')
    assert ValveParams.lift_max == 1.7e-3          # the baseline stroke [m] (x_2)


def test_the_contract_imports_nothing():
    source = (REPO / 'valve_twin' / 'contract.py').read_text()
    assert not re.search(r'^\s*(import|from) (?!__future__)', source, re.M)


def test_the_topic_tables_and_their_doc_hold_exactly_the_contract_topics():
    from valve_twin.nodes.graph_topics import GRAPH_TOPICS, TRACKER_TOPICS
    assert not set(GRAPH_TOPICS) & set(TRACKER_TOPICS)
    tables = {**GRAPH_TOPICS, **TRACKER_TOPICS}
    assert set(tables) == set(TOPICS.values())
    doc = (REPO / 'docs' / 'topics.md').read_text()
    rows = dict(re.findall(r'^\| `(/[^`]+)` \| `([^`]+)` \|', doc, re.M))
    assert rows == {name: t.type_name.replace('/msg/', '/') for name, t in tables.items()}
    for status in (contract.STATUS_SIM, contract.STATUS_MONITOR, contract.STATUS_RECORD,
                   contract.STATUS_VIZ, contract.STATUS_TRACKER):
        assert f'`{status}`' in doc, status


def test_the_sim_publishes_the_contract_topics_columns_and_lock(context):
    from rclpy.parameter import Parameter
    from valve_twin.nodes._convert import envelope_block, telemetry_block
    from valve_twin.nodes.sim_node import SimNode
    sim = SimNode(context=context, parameter_overrides=[Parameter('real_time_factor',
                                                                  value=0.0)])
    sim._timer.cancel()
    try:
        published = {p.topic_name for p in sim.publishers} - {'/parameter_events', '/rosout'}
        assert published == {contract.TELEMETRY, contract.ENVELOPE, *contract.SCALAR_TOPICS,
                             contract.CLOCK, contract.DIAGNOSTICS, contract.MODEL}
        subscribed = {s.topic_name for s in sim.subscriptions}
        assert {contract.FLOW_COMMAND} <= subscribed <= {contract.FLOW_COMMAND,
                                                         contract.FLOW_RATE}
        assert set(contract.LOCK_KEYS) <= set(sim.timing())
        services = {name for name, types in sim.get_service_names_and_types_by_node(
            sim.get_name(), sim.get_namespace()) if types == ['std_srvs/srv/Trigger']}
        assert services == {sim.resolve_service_name(s) for s in contract.SIM_SERVICES}
    finally:
        sim.destroy_node()
    t, y = np.zeros(2), np.zeros((2, 3))
    assert telemetry_block(t, y, t).layout.dim[1].label == 't,x,v,p,q'
    assert envelope_block(t, y, y).layout.dim[1].label == 't,x_min,x_max,v_min,v_max,p_min,p_max'


def test_no_source_writes_a_contract_value_of_its_own():
    """Topic and status names, the output rate and the stroke appear as literals once:
    names and rates in contract.py, the stroke as ValveParams' default (tokens, so a
    docstring that mentions a topic is no copy). A rig's sensors (`calibrate/`) have
    sample rates of their own: a 20 kHz transducer there is no copy of the twin's rate."""
    import io
    import tokenize
    names = {getattr(contract, k) for k in dir(contract) if k.isupper()
             and isinstance(getattr(contract, k), str) and k != 'ROSOUT'} | {contract.ROSOUT}
    numbers = {contract.OUTPUT_RATE_HZ: 'contract.py', ValveParams.lift_max: 'params.py'}
    copies = []
    for path in sorted((REPO / 'valve_twin').rglob('*.py')):
        if path.name == 'contract.py':
            continue
        for tok in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
            where = f'{path.relative_to(REPO)}:{tok.start[0]}'
            if tok.type == tokenize.STRING and tok.string[1:-1] in names:
                copies.append(f'{where} {tok.string}')
            elif tok.type == tokenize.NUMBER and path.parent.name != 'calibrate':
                value = ast.literal_eval(tok.string)
                if value in numbers and numbers[value] != path.name:
                    copies.append(f'{where} {tok.string}')
    assert not copies, copies

