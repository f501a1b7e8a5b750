"""``nftsmc setpoint``: a setpoint for x1 on the controller's ``reference`` topic, as
``ros2 topic pub --once /reference std_msgs/msg/Float64 "{data: VALUE}"`` sends one.

    nftsmc setpoint VALUE [--node controller] [--timeout S]

The controller tracks it with ``reference: topic`` (docs/theory.md §9), through its
fourth-order filter, from the next sample.  One line per outcome.  Exit status: 0 sent and
taken by the controller's reader, 1 no controller took it, 2 bad input.
"""
import math
import sys

from ..api import CliError

NAME = 'setpoint'
TIMEOUT = 10.0
HELP = "send x1 a setpoint on the controller's reference topic (reference: topic)"


def add_arguments(cmd):
    cmd.add_argument('value', type=float, help='the setpoint for x1')
    cmd.add_argument('--node', default='controller',
                     help='the controller, e.g. controller or /ns/controller (its namespace '
                          'holds the topic)')
    cmd.add_argument('--timeout', type=float, default=TIMEOUT,
                     help=f'seconds to wait for the controller (default {TIMEOUT:g})')


def main(args):
    if not math.isfinite(args.value):
        raise CliError(f'the setpoint must be a finite number, got {args.value}')
    from ..api.setpoint import SetpointTool          # rclpy: only for this verb
    tool = SetpointTool(args.node, args.timeout)
    try:
        line = tool.send(args.value)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    finally:
        tool.close()
    print(line)
    return 0
