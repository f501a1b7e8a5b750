"""Plant, observer and controller as three nodes, for ``ros2 launch`` on a stock Jazzy.

    ros2 launch nftsmc_bringup nftsmc.launch.py                 # Example 1, realtime
    ros2 launch nftsmc_bringup nftsmc.launch.py example:=2 mode:=lockstep

In lockstep the plant drives /clock and every node uses sim time.  Discovery
stays on this host unless ROS_AUTOMATIC_DISCOVERY_RANGE is set by the user.
(The pip path has no ros2launch; its equivalent is ``nftsmc run``.)
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import (EnvironmentVariable, LaunchConfiguration,
                                  PathJoinSubstitution, PythonExpression)
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    example = LaunchConfiguration('example')
    mode = LaunchConfiguration('mode')
    params_file = PathJoinSubstitution(
        [FindPackageShare('nftsmc_bringup'), 'config', ['example', example, '.yaml']])
    overrides = {'mode': mode,
                 'use_sim_time': PythonExpression(["'", mode, "' == 'lockstep'"])}
    nodes = [Node(package=f'nftsmc_{name}', executable=f'{name}_node', name=name,
                  parameters=[params_file, overrides], output='screen', emulate_tty=True)
             for name in ('observer', 'controller', 'plant')]
    return LaunchDescription([
        DeclareLaunchArgument('example', default_value='1', choices=['1', '2'],
                              description='paper example whose parameter file is loaded'),
        DeclareLaunchArgument('mode', default_value='realtime',
                              choices=['realtime', 'lockstep'], description='timing mode'),
        SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE', EnvironmentVariable(
            'ROS_AUTOMATIC_DISCOVERY_RANGE', default_value='LOCALHOST')),
        *nodes,
    ])
