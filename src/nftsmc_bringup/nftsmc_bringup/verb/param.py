"""``nftsmc param``: live tuning of a running node through the standard parameter services.

    nftsmc param list NODE
    nftsmc param get NODE NAME [NAME ...]
    nftsmc param describe NODE NAME [NAME ...]
    nftsmc param set NODE NAME=VALUE [NAME=VALUE ...]   (several: one atomic request)
    nftsmc param dump NODE [--out FILE]                  (a ROS 2 params file)

VALUE is read as YAML; an integer given for a double parameter is sent as a double
(``kappa=2``).  Exit status: 0 all accepted, 1 a request was rejected or the node did
not answer, 2 bad input.
"""
import sys

import yaml

from ..api import CliError
from ..api.scenario import parse_override

NAME = 'param'
TIMEOUT = 10.0   # s of discovery and answer; a loaded 2-core machine needs a few
HELP = 'list, get, set, describe or dump node parameters'


def add_arguments(cmd):
    verbs = cmd.add_subparsers(dest='action', required=True)
    for action, help_text in (('list', 'parameter names'), ('get', 'values'),
                              ('describe', 'descriptors'), ('set', 'set (atomically)'),
                              ('dump', 'all values as a ROS 2 params file')):
        sub = verbs.add_parser(action, help=help_text)
        sub.add_argument('node', help='node name, e.g. controller or /ns/controller')
        if action in ('get', 'describe'):
            sub.add_argument('names', nargs='+', metavar='NAME')
        elif action == 'set':
            sub.add_argument('assignments', nargs='+', metavar='NAME=VALUE')
        elif action == 'dump':
            sub.add_argument('--out', metavar='FILE', help='write to FILE instead of stdout')
        sub.add_argument('--timeout', type=float, default=TIMEOUT,
                         help=f'seconds to wait for the node (default {TIMEOUT:g})')


def main(args):
    from ..api.parameters import ParameterTool, set_atomically   # rclpy: only for this verb
    if args.action == 'set':
        assignments = dict(parse_override(text) for text in args.assignments)
        successful, line = set_atomically(args.node, assignments, args.timeout)
        if not successful:
            print(f'nftsmc: {line}', file=sys.stderr)
            return 1
        print(line)
        return 0
    try:
        tool = ParameterTool(args.node, args.timeout)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    try:
        return _act(tool, args)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    finally:
        tool.close()


def _act(tool, args):
    if args.action == 'list':
        print('\n'.join(tool.names()))
    elif args.action == 'get':
        for name, value in tool.get(args.names).items():
            print(f'{name}: {value!r}' if value is not None else f'{name}: (not declared)')
    elif args.action == 'describe':
        for d in tool.describe(args.names):
            ranges = [f'[{r.from_value:g}, {r.to_value:g}]' for r in
                      list(d.floating_point_range) + list(d.integer_range)]
            print(f'{d.name}: {d.description}; {d.additional_constraints}'
                  + (f'; range {ranges[0]}' if ranges else '') + ('; read-only' if d.read_only
                                                                  else ''))
    elif args.action == 'dump':
        values = tool.get(tool.names())
        document = {tool.remote.lstrip('/'): {'ros__parameters': {
            k: v for k, v in values.items() if v is not None}}}
        text = yaml.safe_dump(document, sort_keys=True)
        if args.out:
            try:
                with open(args.out, 'w') as stream:
                    stream.write(text)
            except OSError as exc:
                raise CliError(f'cannot write {args.out}: {exc.strerror}') from None
        else:
            print(text, end='')
    return 0
