"""Live tuning of a running node through its standard parameter services.

:class:`ParameterTool` speaks the same services as ``ros2 param``
(rclpy.parameter_client), so either tool can tune a node the other started.
"""
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from nftsmc_ros.node_main import limit_discovery

__all__ = ['RemoteTool', 'ParameterTool', 'set_atomically']


class RemoteTool:
    """A short-lived node of its own that calls one remote node's services; ``timeout`` s
    for discovery and for each answer (the base of ParameterTool and LifecycleTool).

    Parameters
    ----------
    remote : str
        The node's name (``controller`` or ``/ns/controller``).
    timeout : float
        Seconds of discovery and of each answer.
    context : rclpy.context.Context, optional
        The context to make the node in; None (the default): one of its own, for the call.
    prefix : str, optional
        The start of this node's name.
    """

    def __init__(self, remote, timeout, context=None, prefix='nftsmc_tool'):
        self._own_context = context is None
        if self._own_context:
            limit_discovery()
            rclpy.init()
        self.remote = remote if remote.startswith('/') else '/' + remote
        name = f'{prefix}_' + ''.join(c if c.isalnum() else '_' for c in self.remote)
        self.node = rclpy.create_node(name.rstrip('_'), context=context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.node.context)
        self.executor.add_node(self.node)
        self.timeout = timeout

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        if self._own_context:
            rclpy.try_shutdown()

    def _call(self, future):
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done() or future.result() is None:
            raise ConnectionError(f'node {self.remote} did not answer within {self.timeout:g} s')
        return future.result()


class ParameterTool(RemoteTool):
    """The remote node's parameter services (rclpy.parameter_client)."""

    def __init__(self, remote, timeout, context=None):
        super().__init__(remote, timeout, context, prefix='nftsmc_param')
        self.client = AsyncParameterClient(self.node, self.remote)
        if not self.client.wait_for_services(timeout_sec=timeout):
            self.close()
            raise ConnectionError(f'node {self.remote} did not answer within {timeout:g} s')

    def names(self):
        return sorted(self._call(self.client.list_parameters()).result.names)

    def get(self, names):
        """{name: python value} (None for an undeclared name)."""
        values = self._call(self.client.get_parameters(list(names))).values
        return {name: _plain(parameter_value_to_python(value))
                for name, value in zip(names, values)}

    def describe(self, names):
        return self._call(self.client.describe_parameters(list(names))).descriptors

    def set(self, assignments):
        """Set {name: value} in one atomic request; returns (successful, reason)."""
        types = dict(zip(assignments, self._call(
            self.client.get_parameter_types(list(assignments))).types))
        parameters = [Parameter(name, value=_as_declared(value, types.get(name)))
                      for name, value in assignments.items()]
        result = self._call(self.client.set_parameters_atomically(parameters)).result
        return result.successful, result.reason


def set_atomically(node, values, timeout, context=None):
    """Set {name: value} on ``node`` in one atomic request; returns (successful, line).

    The line says what was set (``/node: set a, b``) or why not: the node did not answer,
    or rejected the request and its reason.  ``context``: an rclpy context to use
    (default: one of its own, for the call).
    """
    try:
        tool = ParameterTool(node, timeout, context=context)
    except ConnectionError as exc:
        return False, str(exc)
    names = ', '.join(values)
    try:
        successful, reason = tool.set(values)
    except ConnectionError as exc:
        return False, str(exc)
    finally:
        tool.close()
    if not successful:
        return False, f'{tool.remote} rejected {names}: {reason or "no reason given"}'
    return True, f'{tool.remote}: set {names}'


def _plain(value):
    # arrays arrive as array.array or numpy; YAML and users want lists
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return [_plain(v) for v in value]


def _as_declared(value, declared_type):
    """Send an integer as a double to a double parameter, like a user means it."""
    if declared_type == ParameterType.PARAMETER_DOUBLE and isinstance(value, int) \
            and not isinstance(value, bool):
        return float(value)
    if declared_type == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                for v in value]
    return value
