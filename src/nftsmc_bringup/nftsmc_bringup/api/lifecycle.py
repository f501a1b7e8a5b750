"""Driving a managed node through its standard lifecycle services (``~/get_state``,
``~/change_state``, ``~/get_available_transitions``), as ``ros2 lifecycle`` does, so either
tool can drive a node the other started.
"""
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState

from nftsmc_ros import documents, interface, qos

from .parameters import RemoteTool

__all__ = ['LifecycleTool']


class LifecycleTool(RemoteTool):
    """The remote node's lifecycle services; ``timeout`` s for discovery and for each answer.

    Raises
    ------
    ConnectionError
        If the node's services do not appear within ``timeout``.
    """

    def __init__(self, remote, timeout, context=None):
        super().__init__(remote, timeout, context, prefix='nftsmc_lifecycle')
        self.refusals = {}     # the node's last failed transition's reason (lifecycle topic)
        namespace = self.remote.rsplit('/', 1)[0]
        self.node.create_subscription(interface.String, f'{namespace}/{interface.LIFECYCLE}',
                                      self._on_lifecycle, qos.CONFIG_READER_QOS)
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

    def _on_lifecycle(self, msg):
        document = documents.read_lifecycle(msg.data, default={})
        if document.get('name') == self.remote:
            self.refusals[document.get('refused_transition')] = document.get('refused')

    def _ask(self, service, request):
        return self._call(self.clients[service].call_async(request))

    def state(self):
        """The node's state label ('unconfigured', 'inactive', 'active', 'finalized')."""
        return self._ask('get_state', GetState.Request()).current_state.label

    def available(self):
        """The labels of the transitions the node's state allows."""
        return [t.transition.label for t in self._ask(
            'get_available_transitions', GetAvailableTransitions.Request()).available_transitions]

    def change(self, transition):
        """Ask for ``transition``; (successful, line): what changed, or why not."""
        before = self.state()
        allowed = self.available()
        if transition not in allowed:
            return False, (f'{self.remote} refused {transition}: it is {before} (from there: '
                           f'{", ".join(allowed) or "none"})')
        request = ChangeState.Request(transition=Transition(label=transition))
        successful = self._ask('change_state', request).success
        after = self.state()
        if successful:
            return True, f'{self.remote}: {transition}: {before} -> {after}'
        self.executor.spin_once(timeout_sec=0.2)     # its latched reason, if not yet here
        reason = self.refusals.get(transition)
        return False, (f'{self.remote} refused {transition}: '
                       f'{reason or "see its log"}; it is {after}')
