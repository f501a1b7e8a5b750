"""Driving a managed node through its standard lifecycle services (``~/get_state``,
``~/change_state``, ``~/get_available_transitions``), as ``ros2 lifecycle`` does, so either
tool can drive a node the other started.
"""
import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rclpy.executors import SingleThreadedExecutor

from nftsmc_ros import interface
from nftsmc_ros.node_main import limit_discovery

__all__ = ['LifecycleTool']


class LifecycleTool:
    """A short-lived node that calls one remote node's lifecycle services; ``timeout`` s for
    discovery and for each answer.

    Raises
    ------
    ConnectionError
        If the node's services do not appear within ``timeout``.
    """

    def __init__(self, remote, timeout, context=None):
        self._own_context = context is None
        if self._own_context:
            limit_discovery()
            rclpy.init()
        self.remote = remote if remote.startswith('/') else '/' + remote
        name = 'nftsmc_lifecycle_' + ''.join(c if c.isalnum() else '_' for c in self.remote)
        self.node = rclpy.create_node(name.rstrip('_'), context=context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.node.context)
        self.executor.add_node(self.node)
        self.timeout = timeout
        self.refusals = {}     # the node's last failed transition's reason (lifecycle topic)
        namespace = self.remote.rsplit('/', 1)[0]
        self.node.create_subscription(interface.String, f'{namespace}/{interface.LIFECYCLE}',
                                      self._on_lifecycle, interface.CONFIG_READER_QOS)
        self.clients = {service: self.node.create_client(kind, f'{self.remote}/{service}')
                        for service, kind in (('get_state', GetState),
                                              ('change_state', ChangeState),
                                              ('get_available_transitions',
                                               GetAvailableTransitions))}
        for client in self.clients.values():
            if not client.wait_for_service(timeout_sec=timeout):
                self.close()
                raise ConnectionError(f'node {self.remote} has no lifecycle services '
                                      f'(answered within {timeout:g} s)')

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        if self._own_context:
            rclpy.try_shutdown()

    def _on_lifecycle(self, msg):
        try:
            document = interface.read_lifecycle(msg.data)
        except ValueError:
            return
        if document.get('name') == self.remote:
            self.refusals[document.get('refused_transition')] = document.get('refused')

    def _call(self, service, request):
        future = self.clients[service].call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done() or future.result() is None:
            raise ConnectionError(f'node {self.remote} did not answer within {self.timeout:g} s')
        return future.result()

    def state(self):
        """The node's state label ('unconfigured', 'inactive', 'active', 'finalized')."""
        return self._call('get_state', GetState.Request()).current_state.label

    def available(self):
        """The labels of the transitions the node's state allows."""
        return [t.transition.label for t in self._call(
            'get_available_transitions', GetAvailableTransitions.Request()).available_transitions]

    def change(self, transition):
        """Ask for ``transition``; (successful, line): what changed, or why not."""
        before = self.state()
        allowed = self.available()
        if transition not in allowed:
            return False, (f'{self.remote} refused {transition}: it is {before} (from there: '
                           f'{", ".join(allowed) or "none"})')
        request = ChangeState.Request(transition=Transition(label=transition))
        successful = self._call('change_state', request).success
        after = self.state()
        if successful:
            return True, f'{self.remote}: {transition}: {before} -> {after}'
        self.executor.spin_once(timeout_sec=0.2)     # its latched reason, if not yet here
        reason = self.refusals.get(transition)
        return False, (f'{self.remote} refused {transition}: '
                       f'{reason or "see its log"}; it is {after}')
