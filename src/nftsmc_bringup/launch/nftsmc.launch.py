"""Plant, observer, controller and the recorder as nodes, for ``ros2 launch`` on a stock Jazzy.

    ros2 launch nftsmc_bringup nftsmc.launch.py                 # Example 1, realtime
    ros2 launch nftsmc_bringup nftsmc.launch.py example:=2 mode:=lockstep
    ros2 launch nftsmc_bringup nftsmc.launch.py record:=false   # no bag
    ros2 launch nftsmc_bringup nftsmc.launch.py bag:=runs/kappa2
    ros2 launch nftsmc_bringup nftsmc.launch.py composed:=true  # one process, one executor

In lockstep the plant drives /clock and the loop nodes use sim time.  The recorder
writes a rosbag2 bag (default rosbag2_<date>-<time> in the current directory), and
the plant waits for it as a third subscriber.  Discovery stays on this host unless
ROS_AUTOMATIC_DISCOVERY_RANGE is set by the user.  (The pip path has no ros2launch;
its equivalent is ``nftsmc run``.)
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import (EnvironmentVariable, LaunchConfiguration,
                                  PathJoinSubstitution, PythonExpression)
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    example = LaunchConfiguration('example')
    mode = LaunchConfiguration('mode')
    # one substitution per path element: Jazzy's PathJoinSubstitution (launch 3.4) takes
    # text or a Substitution there, not a list to concatenate
    params_file = PathJoinSubstitution([FindPackageShare('nftsmc_bringup'), 'config',
                                        PythonExpression(["'example", example, ".yaml'"])])
    record = LaunchConfiguration('record')
    overrides = {'mode': mode}    # the loop nodes time every sample by its stamp: no sim time
    subscribers = {'wait_for_subscribers': PythonExpression(["3 if '", record,
                                                             "' == 'true' else 2"])}
    composed = LaunchConfiguration('composed')
    nodes = [Node(package=f'nftsmc_{name}', executable=f'{name}_node', name=name,
                  parameters=[params_file, overrides] + ([subscribers] if name == 'plant'
                                                         else []),
                  output='screen', emulate_tty=True, condition=UnlessCondition(composed))
             for name in ('observer', 'controller', 'plant')]
    # composed mode: the three nodes in one process (no name remapping: it would rename all
    # three; each reads its own section of the params file)
    nodes.append(Node(package='nftsmc_bringup', executable='composed',
                      parameters=[params_file, overrides, subscribers], output='screen',
                      emulate_tty=True, condition=IfCondition(composed)))
    recorder = Node(package='nftsmc_recorder', executable='recorder_node',
                    name='nftsmc_recorder', parameters=[{'output': LaunchConfiguration('bag')}],
                    output='screen', emulate_tty=True, condition=IfCondition(record))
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
        recorder,
        *nodes,
    ])
