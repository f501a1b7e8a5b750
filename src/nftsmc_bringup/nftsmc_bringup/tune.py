"""``nftsmc param``: live tuning of a running node through the standard parameter services.

    nftsmc param list NODE
    nftsmc param get NODE NAME [NAME ...]
    nftsmc param describe NODE NAME [NAME ...]
    nftsmc param set NODE NAME=VALUE [NAME=VALUE ...]   (several: one atomic request)
    nftsmc param dump NODE [--out FILE]                  (a ROS 2 params file)

It speaks the same services as ``ros2 param`` (rclpy.parameter_client), so either
tool can tune a node the other started.  VALUE is read as YAML; an integer given
for a double parameter is sent as a double (``kappa=2``).  Exit status: 0 all
accepted, 1 a request was rejected or the node did not answer, 2 bad input.
"""
import sys

import yaml

from .errors import CliError

__all__ = ['add_parser', 'ParameterTool']

TIMEOUT = 10.0   # a loaded 2-core machine needs a few seconds for discovery


def add_parser(commands):
    cmd = commands.add_parser('param', help='list, get, set, describe or dump node parameters')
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
    cmd.set_defaults(run=_param)


class ParameterTool:
    """A short-lived node that calls one remote node's parameter services."""

    def __init__(self, remote, timeout=TIMEOUT, context=None):
        import rclpy
        from rclpy.parameter_client import AsyncParameterClient
        self._rclpy = rclpy
        self._own_context = context is None
        if self._own_context:
            from nftsmc_ros.node_main import limit_discovery
            limit_discovery()
            rclpy.init()
        from rclpy.executors import SingleThreadedExecutor
        self.remote = remote if remote.startswith('/') else '/' + remote
        name = 'nftsmc_param_' + ''.join(c if c.isalnum() else '_' for c in self.remote)
        self.node = rclpy.create_node(name.rstrip('_'), context=context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.node.context)
        self.executor.add_node(self.node)
        self.timeout = timeout
        self.client = AsyncParameterClient(self.node, self.remote)
        if not self.client.wait_for_services(timeout_sec=timeout):
            self.close()
            raise ConnectionError(f'node {self.remote} did not answer within {timeout:g} s')

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        if self._own_context:
            self._rclpy.try_shutdown()

    def _call(self, future):
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done() or future.result() is None:
            raise ConnectionError(f'node {self.remote} did not answer within {self.timeout:g} s')
        return future.result()

    def names(self):
        return sorted(self._call(self.client.list_parameters()).result.names)

    def get(self, names):
        """{name: python value} (None for an undeclared name)."""
        from rclpy.parameter import parameter_value_to_python
        values = self._call(self.client.get_parameters(list(names))).values
        return {name: _plain(parameter_value_to_python(value))
                for name, value in zip(names, values)}

    def describe(self, names):
        return self._call(self.client.describe_parameters(list(names))).descriptors

    def set(self, assignments):
        """Set {name: value} in one atomic request; returns (successful, reason)."""
        from rclpy.parameter import Parameter
        types = dict(zip(assignments, self._call(
            self.client.get_parameter_types(list(assignments))).types))
        parameters = [Parameter(name, value=_as_declared(value, types.get(name)))
                      for name, value in assignments.items()]
        result = self._call(self.client.set_parameters_atomically(parameters)).result
        return result.successful, result.reason


def _plain(value):
    # arrays arrive as array.array or numpy; YAML and users want lists
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return [_plain(v) for v in value]


def _as_declared(value, declared_type):
    """Send an integer as a double to a double parameter, like a user means it."""
    from rcl_interfaces.msg import ParameterType
    if declared_type == ParameterType.PARAMETER_DOUBLE and isinstance(value, int) \
            and not isinstance(value, bool):
        return float(value)
    if declared_type == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                for v in value]
    return value


def _param(args):
    from .cli import parse_override
    assignments = dict(parse_override(text) for text in getattr(args, 'assignments', ()))
    try:
        tool = ParameterTool(args.node, args.timeout)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    try:
        return _act(tool, args, assignments)
    except ConnectionError as exc:
        print(f'nftsmc: {exc}', file=sys.stderr)
        return 1
    finally:
        tool.close()


def _act(tool, args, assignments):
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
    elif args.action == 'set':
        successful, reason = tool.set(assignments)
        names = ', '.join(assignments)
        if not successful:
            print(f'nftsmc: {tool.remote} rejected {names}: {reason or "no reason given"}',
                  file=sys.stderr)
            return 1
        print(f'{tool.remote}: set {names}')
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
