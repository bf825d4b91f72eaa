"""The valve twin's graph for `ros2 launch valve_twin valve_twin.launch.py`: sim, dyno and
monitor, optionally the recorder and the Rerun viewer node.

Arguments (`name:=value`):
  namespace    the twin's namespace, e.g. /damper/compression (default: none)
  params_file  a ROS parameter file for every node of the twin, e.g. the installed
               share/valve_twin/config/heavy_poppet.yaml (default: none, the defaults)
  profile      the dyno's flow profile: constant, step, ramp, sine, chirp, sequence, csv
               (default: sine, the 8 Hz dynamometer sine)
  record       a recording path for the record node (default: none, no recorder)
  rerun        a Rerun sink for the viz node: spawn, save:PATH.rrd, connect[:URL],
               serve[:PORT] (default: none, no viewer node)

`valve-twin up` starts the same graph without a ROS install (docs/commands.md). The sim
holds sim time at 0 until the monitor (and the recorder and viewer node, when started)
subscribe and the dyno's first command block arrives, so every node sees the run from
t = 0. In a namespace the twin's topics, its clock and its status names are its own
(docs/topics.md): the dyno and the other nodes run on the sim's `clock` there.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node, PushRosNamespace

PACKAGE = 'valve_twin'
ARGUMENTS = {
    'namespace': ('', "the twin's namespace (e.g. /damper/compression)"),
    'params_file': ('', 'ROS parameter file for every node of the twin'),
    'profile': ('sine', "the dyno's flow profile"),
    'record': ('', 'recording path for the record node (empty: no recorder)'),
    'rerun': ('', 'Rerun sink for the viz node (empty: no viewer node)'),
}


def _given(name: str):
    """A condition: the launch argument `name` is not empty."""
    return IfCondition(PythonExpression(["'", LaunchConfiguration(name), "' != ''"]))


OWN_CLOCK = [('/clock', 'clock')]
"""Every node but the sim takes its sim time from the twin's own clock (the sim publishes
`clock` in the twin's namespace: /clock in the root one)."""


def _node(executable: str, name: str, parameters: list) -> list[Node]:
    """The node twice, under opposite conditions: with the params file when one is given
    (its values first, the launch file's own on top), without it otherwise."""
    params_file = LaunchConfiguration('params_file')
    without = IfCondition(PythonExpression(["'", params_file, "' == ''"]))
    remappings = [] if executable == 'sim' else OWN_CLOCK
    return [Node(package=PACKAGE, executable=executable, name=name, output='screen',
                 parameters=extra + parameters, condition=condition, remappings=remappings)
            for condition, extra in ((_given('params_file'), [params_file]), (without, []))]


def generate_launch_description() -> LaunchDescription:
    record, rerun = LaunchConfiguration('record'), LaunchConfiguration('rerun')
    listeners = PythonExpression(["1.0 + ('", record, "' != '') + ('", rerun, "' != '')"])
    by_name = PythonExpression([      # relative: in the sim's namespace, wherever that is
        "'valve_monitor' + (',valve_record' if '", record, "' else '') + "
        "(',valve_viz' if '", rerun, "' else '')"])
    twin = [PushRosNamespace(LaunchConfiguration('namespace'))]
    twin += _node('sim', 'valve_sim', [{'wait_subscribers': listeners, 'wait_nodes': by_name,
                                        'wait_commands': 1.0}])
    twin += _node('dyno', 'valve_dyno', [{'use_sim_time': True,
                                          'profile': LaunchConfiguration('profile')}])
    twin += _node('monitor', 'valve_monitor', [])
    twin.append(Node(package=PACKAGE, executable='record', name='valve_record',
                     parameters=[{'path': LaunchConfiguration('record')}],
                     condition=_given('record'), output='screen', remappings=OWN_CLOCK))
    twin.append(Node(package=PACKAGE, executable='viz', name='valve_viz',
                     parameters=[{'sink': LaunchConfiguration('rerun')}],
                     condition=_given('rerun'), output='screen', remappings=OWN_CLOCK))
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()] + [GroupAction(twin)])
