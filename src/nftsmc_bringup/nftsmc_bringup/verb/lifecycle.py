"""``nftsmc lifecycle``: look at and drive a managed loop node, as ``ros2 lifecycle`` does.

    nftsmc lifecycle NODE get
    nftsmc lifecycle NODE configure|activate|deactivate|cleanup|shutdown

One line per outcome.  Exit status: 0 done, 1 the node did not answer, 2 a refused
transition (or bad input).
"""
import sys

NAME = 'lifecycle'
TIMEOUT = 10.0   # s of discovery and answer; a loaded 2-core machine needs a few
HELP = 'get or change the lifecycle state of a loop node (managed nodes: docs/nodes.md)'
TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')


def add_arguments(cmd):
    cmd.add_argument('node', help='node name, e.g. controller or /ns/controller')
    cmd.add_argument('action', choices=('get', *TRANSITIONS))
    cmd.add_argument('--timeout', type=float, default=TIMEOUT,
                     help=f'seconds to wait for the node (default {TIMEOUT:g})')


def main(args):
    from ..api.lifecycle import LifecycleTool       # rclpy: only for this verb
    try:
        tool = LifecycleTool(args.node, args.timeout)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    try:
        if args.action == 'get':
            print(f'{tool.remote}: {tool.state()}')
            return 0
        successful, line = tool.change(args.action)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    finally:
        tool.close()
    if not successful:
        print(f'nftsmc: {line}', file=sys.stderr)
        return 2
    print(line)
    return 0
