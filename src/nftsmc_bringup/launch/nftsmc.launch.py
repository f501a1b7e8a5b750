"""Plant, observer, controller and the recorder as nodes, for ``ros2 launch`` on a stock Jazzy.

    ros2 launch nftsmc_bringup nftsmc.launch.py                 # Example 1, realtime
    ros2 launch nftsmc_bringup nftsmc.launch.py example:=2 mode:=lockstep
    ros2 launch nftsmc_bringup nftsmc.launch.py record:=false   # no bag
    ros2 launch nftsmc_bringup nftsmc.launch.py bag:=runs/kappa2
    ros2 launch nftsmc_bringup nftsmc.launch.py composed:=true  # one process, one executor

The processes, their order and the parameters beside the example's file are the ones
``nftsmc run`` starts (nftsmc_bringup.api.loop): the recorder first, then observer,
controller and plant; the plant waits for the recorder as a third subscriber, and in
lockstep the recorder runs at the loop's priority.  In lockstep the plant publishes /clock
(the loop nodes time every sample by its stamp, without sim time).  The recorder writes a
rosbag2 bag (default rosbag2_<date>-<time> in the current directory).  Discovery stays on
this host unless ROS_AUTOMATIC_DISCOVERY_RANGE is set by the user.  (The pip path has no
ros2launch; its equivalent is ``nftsmc run``.)
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import EnvironmentVariable, LaunchConfiguration
from launch_ros.actions import Node

from nftsmc_bringup.api.loop import LOOP_NODES, plant_parameters, recorder_parameters
from nftsmc_core.params import for_example


def _processes(context):
    """The Node actions of the chosen example, mode, recording and composition."""
    def argument(name):
        return LaunchConfiguration(name).perform(context)
    example, mode = argument('example'), argument('mode')
    record, composed = argument('record') == 'true', argument('composed') == 'true'
    params_file = os.path.join(get_package_share_directory('nftsmc_bringup'), 'config',
                               f'example{example}.yaml')
    overrides = {'mode': mode}
    plant = plant_parameters(record)
    processes = []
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
                              parameters=[params_file, overrides, plant], output='screen',
                              emulate_tty=True))
    else:
        processes += [Node(package=f'nftsmc_{name}', executable=f'{name}_node', name=name,
                           parameters=[params_file, overrides]
                           + ([plant] if name == 'plant' else []),
                           output='screen', emulate_tty=True)
                      for name in LOOP_NODES]
    return processes


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('example', default_value='1', choices=['1', '2'],
                              description='paper example whose parameter file is loaded'),
        DeclareLaunchArgument('mode', default_value='realtime',
                              choices=['realtime', 'lockstep'], description='timing mode'),
        DeclareLaunchArgument('record', default_value='true', choices=['true', 'false'],
                              description='record the run to a rosbag2 bag'),
        DeclareLaunchArgument('composed', default_value='false', choices=['true', 'false'],
                              description='plant, observer and controller in one process'),
        DeclareLaunchArgument('bag', default_value='',
                              description="bag folder ('' = rosbag2_<date>-<time> here)"),
        SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE', EnvironmentVariable(
            'ROS_AUTOMATIC_DISCOVERY_RANGE', default_value='LOCALHOST')),
        OpaqueFunction(function=_processes),
    ])
