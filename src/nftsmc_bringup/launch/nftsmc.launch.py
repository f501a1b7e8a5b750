"""Plant, observer, controller and the recorder as nodes, for ``ros2 launch`` on a stock Jazzy.

    ros2 launch nftsmc_bringup nftsmc.launch.py                 # Example 1, realtime
    ros2 launch nftsmc_bringup nftsmc.launch.py example:=2 mode:=lockstep
    ros2 launch nftsmc_bringup nftsmc.launch.py rate:=1000      # the paper's 1 ms
    ros2 launch nftsmc_bringup nftsmc.launch.py record:=false   # no bag
    ros2 launch nftsmc_bringup nftsmc.launch.py bag:=runs/kappa2
    ros2 launch nftsmc_bringup nftsmc.launch.py composed:=true  # one process, one executor
    ros2 launch nftsmc_bringup nftsmc.launch.py activate:=false # configured, left inactive
    ros2 launch nftsmc_bringup nftsmc.launch.py reference:=sine reference_amplitude:=0.5
    ros2 launch nftsmc_bringup nftsmc.launch.py reference:=topic   # then: ros2 topic pub
        --once /reference std_msgs/msg/Float64 "{data: 0.5}"
    ros2 launch nftsmc_bringup nftsmc.launch.py foxglove:=true  # + the Foxglove bridge

The processes, their order and the parameters beside the example's file are the ones
``nftsmc run --example N`` starts (nftsmc_bringup.api.loop): the recorder first, then
observer, controller and plant; the plant waits for the recorder as a third subscriber, and in
lockstep the recorder runs at the loop's priority.  In realtime the loop runs at the main
job's rate (nftsmc_bringup.api.loop.REALTIME_RATE_HZ) unless ``rate:=`` names one; in
lockstep at the example file's.  In lockstep the plant publishes /clock
(the loop nodes time every sample by its stamp, without sim time).  The recorder writes a
rosbag2 bag (default rosbag2_<date>-<time> in the current directory).  Each node keeps DDS on
this host over loopback UDP unless the user chose a range or transport
(nftsmc_ros.discovery).  (The pip path has no
ros2launch; its equivalent is ``nftsmc run``.)

The three loop nodes are managed nodes (docs/nodes.md) started with ``autostart: false``
and brought up here as a lifecycle manager does, with launch_ros's LifecycleNode and its
events: configure, then activate, in the order observer, controller, plant
(nftsmc_bringup.api.loop.LIFECYCLE_SEQUENCE), each transition once the one before reached its
state.  ``activate:=false`` stops after the configures (``nftsmc lifecycle NODE activate``
or ``ros2 lifecycle set`` then).  A failed configure or activate ends the launch with exit
code 1, naming the node (its log line gives the reason).  The composed process holds three
nodes, which launch_ros cannot drive as one LifecycleNode: they start themselves
(``autostart``).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

from nftsmc_bringup.api.loop import (LIFECYCLE_SEQUENCE, LOOP_NODES, loop_rate,
                                     plant_parameters, recorder_parameters)
from nftsmc_core.params import REFERENCE_PARAMS, coerce, for_example, specs_for

TRANSITION_IDS = {'configure': Transition.TRANSITION_CONFIGURE,
                  'activate': Transition.TRANSITION_ACTIVATE}


def _processes(context):
    """The Node actions of the chosen example, mode, recording and composition."""
    def argument(name):
        return LaunchConfiguration(name).perform(context)
    example, mode = argument('example'), argument('mode')
    record, composed = argument('record') == 'true', argument('composed') == 'true'
    params_file = os.path.join(get_package_share_directory('nftsmc_bringup'), 'config',
                               f'example{example}.yaml')
    overrides = {'mode': mode}
    rate = float(argument('rate')) if argument('rate') else loop_rate(mode)
    if rate is not None:
        overrides['rate_hz'] = rate
    plant = plant_parameters(record)
    # what x1 tracks, where given (else the example file's: none)
    tracking = {name: coerce(name, argument(name) if name == 'reference' else
                             float(argument(name)))
                for name in REFERENCE_PARAMS if argument(name)}
    processes = []
    if argument('foxglove') == 'true':
        # first, as the recorder: it has found the nodes when they start.  No name=: a
        # __node remap would rename both nodes of its process
        processes.append(Node(package='nftsmc_dashboard', executable='foxglove',
                              arguments=['--port', argument('foxglove_port')],  # it checks
                              output='screen', emulate_tty=True))
    if record:
        recorder = {'output': argument('bag'),
                    **recorder_parameters({**for_example(int(example)), 'mode': mode})}
        processes.append(Node(package='nftsmc_recorder', executable='recorder_node',
                              name='nftsmc_recorder', parameters=[recorder], output='screen',
                              emulate_tty=True))
    if composed:
        # the three nodes in one process (no name remapping: it would rename all three;
        # each reads its own section of the params file)
        processes.append(Node(package='nftsmc_bringup', executable='composed',
                              parameters=[params_file, overrides, plant]
                              + ([tracking] if tracking else []), output='screen',
                              emulate_tty=True))
    else:
        managed = {name: LifecycleNode(package=f'nftsmc_{name}', executable=f'{name}_node',
                                       name=name, namespace='',
                                       parameters=[params_file, overrides, {'autostart': False}]
                                       + ([plant] if name == 'plant' else [])
                                       + ([tracking] if name == 'controller' and tracking
                                          else []),
                                       output='screen', emulate_tty=True)
                   for name in LOOP_NODES}
        processes += list(managed.values()) + _bring_up(
            managed, argument('activate') == 'true')
    return processes


def _bring_up(managed, activate):
    """The lifecycle manager's part: each transition of LIFECYCLE_SEQUENCE once the node of
    the one before reached its goal state; the first at once (LifecycleNode waits for the
    node's change_state service)."""
    sequence = [step for step in LIFECYCLE_SEQUENCE if activate or step[1] != 'activate']

    def change(name, transition):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(managed[name]),
                                           transition_id=TRANSITION_IDS[transition]))
    actions = [change(*sequence[0][:2])]
    # a failed configure or activate (the node logs its reason) ends the launch, non-zero:
    # left waiting, it would hold a loop that never starts
    for name, node in managed.items():
        for transition, start, back in (('configure', 'configuring', 'unconfigured'),
                                        ('activate', 'activating', 'inactive')):
            actions.append(RegisterEventHandler(OnStateTransition(
                target_lifecycle_node=node, start_state=start, goal_state=back,
                entities=[OpaqueFunction(function=_failed, args=[name, transition])],
                handle_once=True)))
    for (before, _, goal), (name, transition, _) in zip(sequence, sequence[1:]):
        actions.append(RegisterEventHandler(OnStateTransition(
            target_lifecycle_node=managed[before], goal_state=goal,
            entities=[change(name, transition)],
            handle_once=True)))       # bring-up only: later transitions are the user's
    return actions


def _failed(context, name, transition):
    # an exception in an action ends ros2 launch with exit code 1, its text on the last line
    raise RuntimeError(f'{name}: {transition} failed (its reason is in its log line above): '
                       'the loop cannot start')


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('example', default_value='1', choices=['1', '2'],
                              description='paper example whose parameter file is loaded'),
        DeclareLaunchArgument('mode', default_value='realtime',
                              choices=['realtime', 'lockstep'], description='timing mode'),
        DeclareLaunchArgument('rate', default_value='',
                              description="sample rate in Hz ('' = the main job's in realtime, "
                              "the example file's in lockstep)"),
        DeclareLaunchArgument('record', default_value='true', choices=['true', 'false'],
                              description='record the run to a rosbag2 bag'),
        DeclareLaunchArgument('composed', default_value='false', choices=['true', 'false'],
                              description='plant, observer and controller in one process'),
        DeclareLaunchArgument('activate', default_value='true', choices=['true', 'false'],
                              description='activate the loop nodes once configured (else '
                              'they wait inactive)'),
        DeclareLaunchArgument('foxglove', default_value='false', choices=['true', 'false'],
                              description='serve the loop to the Foxglove app '
                              '(ws://127.0.0.1:PORT, docs/foxglove.md)'),
        DeclareLaunchArgument('foxglove_port', default_value='8765',
                              description='TCP port of the Foxglove bridge'),
        DeclareLaunchArgument('bag', default_value='',
                              description="bag folder ('' = rosbag2_<date>-<time> here)"),
        *(DeclareLaunchArgument(spec.name, default_value='',
                                description=f"{spec.description} ('' = the example file's)")
          for spec in specs_for('controller') if spec.name in REFERENCE_PARAMS),
        OpaqueFunction(function=_processes),
    ])
