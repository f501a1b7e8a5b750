"""What the ``nftsmc`` verbs, the benchmarks and the tests share; imports no verb.

    scenario    the parameters of a run: examples, parameter files, overrides; ROS params files
    arguments   the command-line arguments of a scenario, and the parser that reports in one line
    processes   the node executables of the colcon install as child processes
    loop        the one way to start the loop: recorder, observer, controller, then the plant
    monitor     an rclpy node in this process that keeps the loop's stamped messages
    parameters  live tuning through a node's parameter services (rclpy.parameter_client)
"""


class CliError(Exception):
    """A user error: reported in one line, exit status 2."""


__all__ = ['CliError']
