"""The loop nodes' lifecycle: managed nodes (rclpy.lifecycle), autostarted by default.

A loop node declares its schema parameters when it is created, with its parameter
services and its ``lifecycle`` publisher; nothing of the loop yet.  Its ``configure``
validates them as a whole and makes its publishers, subscriptions and timers
(:meth:`ManagedNode.configure_loop`); a bad set fails the transition with the reason, and the
node stays unconfigured, answering ``~/get_state``.  ``activate`` lets it take part in the
loop, ``deactivate`` takes it out (what each node then does: docs/nodes.md), ``cleanup``
and ``shutdown`` destroy what ``configure`` made.  With ``autostart`` (read-only, true by
default) the node configures and activates itself at the end of its constructor, so
``ros2 run`` and ``nftsmc run`` behave as plain nodes; a failing configure then ends the
process with its reason, as a bad parameter did before.

Each state reached is published, latched, on ``lifecycle`` (std_msgs/String JSON:
:func:`~nftsmc_ros.documents.lifecycle_document`) with the node's ROS time: the plant waits
for an active observer and controller there, the controller follows its observer's, a
recording places each transition at the first sample stamped after it.  rcl's own
``~/transition_event`` is published too, but volatile: a node that starts later would not
learn the state from it.
"""
import traceback

from rclpy.client import Client
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.timer import Timer

from . import interface, qos
from .node_main import nanoseconds_reader
from .parameters import LiveParameters, SafeParameterService

__all__ = ['ManagedNode']

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE

_SECTIONS = """

Parameters
----------
state : rclpy.lifecycle.LifecycleState
    The state before the transition.

Returns
-------
rclpy.lifecycle.TransitionCallbackReturn
    SUCCESS, or FAILURE with the reason logged.
"""


def _transition_callback(summary):
    """A transition callback's docstring: ``summary`` and the sections they all share."""
    def document(method):
        method.__doc__ = summary + _SECTIONS
        return method
    return document


class ManagedNode(LifecycleNode):
    """A loop node as a managed node; subclasses implement the ``*_loop`` hooks.

    Parameters
    ----------
    kind : {'plant', 'observer', 'controller'}
        The node's name and the schema's node kind.
    **node_options : dict
        Further keyword arguments of ``rclpy.node.Node``; the parameter services are
        :class:`~nftsmc_ros.parameters.SafeParameterService`.

    Attributes
    ----------
    kind : str
        The schema's node kind, whatever the node is renamed.
    params : LiveParameters
        The schema parameters, declared at creation, validated by ``configure``.
    active : bool
        The node is active: it takes part in the loop.
    refusal : str or None
        Why the last ``configure`` failed, or None.
    run_done : rclpy.task.Future
        Completed with the exit status when the node's run ends (node_main): the plant's
        after ``duration``, any node's at ``shutdown``.

    Raises
    ------
    ValueError
        With ``autostart``, if ``configure`` fails: its reason.
    """

    def __init__(self, kind, **node_options):
        super().__init__(kind, start_parameter_services=False, **node_options)
        self.kind = kind
        self.now_ns = nanoseconds_reader(self.get_clock())    # the node's ROS time, in ns
        self.parameter_service = SafeParameterService(self)
        self.run_done = Future()
        self.active = False
        self.refusal = None
        self._made = ()           # what configure made, destroyed by cleanup and shutdown
        self._links = {}          # topic -> ReaderCount of the outputs in ``links``
        self.params = LiveParameters(self, kind)
        self._lifecycle = self.create_publisher(interface.String, interface.LIFECYCLE,
                                                qos.CONFIG_QOS)
        self._announce('unconfigured', None)
        self._autostarting = bool(self.params.values['autostart'])
        if self._autostarting:
            if self.trigger_configure() != SUCCESS:
                raise ValueError(self.refusal)     # the process says it, in one line
            if self.trigger_activate() != SUCCESS:
                raise ValueError('activate failed (the log says why)')
            self._autostarting = False
        else:       # a manager's (launch's) node, or a params file dumped from one
            name = self.get_name()
            self.get_logger().info(
                f'autostart is false: unconfigured, waiting for configure (nftsmc lifecycle '
                f'{name} configure, or ros2 lifecycle set {self.get_fully_qualified_name()} '
                'configure)')

    # --- hooks ----------------------------------------------------------------------
    def configure_loop(self):
        """Hook of ``configure``: the parameters are valid (``params.values``); make the
        model, publishers, subscriptions and timers.

        Raises
        ------
        ValueError
            If the node cannot run with them (the transition fails with the reason).
        """

    def activate_loop(self):
        """Hook of ``activate``, after ``active`` is set."""

    def deactivate_loop(self):
        """Hook of ``deactivate``, after ``active`` is cleared."""

    # --- transitions ----------------------------------------------------------------
    @_transition_callback('Validate the parameters, then :meth:`configure_loop`; a failure '
                          'destroys what it made and leaves the node unconfigured, with the '
                          'reason (``refusal``, the log and ``lifecycle``).')
    def on_configure(self, state):
        before = self._entities()
        try:
            self.params.load()
            self.configure_loop()
        except Exception as exc:      # rclpy would turn it into ERROR and say nothing
            self._destroy(self._entities() - before)
            self._links = {}
            self.params.unload()
            self.refusal = str(exc) if isinstance(exc, ValueError) else \
                f'{type(exc).__name__}: {exc} (a defect: the log has the traceback)'
            if not isinstance(exc, ValueError):
                self.get_logger().error(traceback.format_exc())
            if not self._autostarting:
                self.get_logger().error(f'configure failed: {self.refusal}')
            self._announce('unconfigured', None, refused=('configure', self.refusal))
            return FAILURE
        self.refusal = None
        self._made = self._entities() - before
        return self._reached('inactive', 'configure', super().on_configure(state))

    @_transition_callback('Take part in the loop from now on (:meth:`activate_loop`).')
    def on_activate(self, state):
        self.active = True
        self.activate_loop()
        return self._reached('active', 'activate', super().on_activate(state))

    @_transition_callback('Leave the loop (:meth:`deactivate_loop`).')
    def on_deactivate(self, state):
        self.active = False
        self.deactivate_loop()
        return self._reached('inactive', 'deactivate', super().on_deactivate(state))

    @_transition_callback('Destroy what ``configure`` made; the parameters stay declared.')
    def on_cleanup(self, state):
        self._release()
        return self._reached('unconfigured', 'cleanup', super().on_cleanup(state))

    @_transition_callback("Leave the loop, destroy what ``configure`` made, and end the "
                          "node's run (``run_done``).")
    def on_shutdown(self, state):
        if self.active:
            self.active = False
            self.deactivate_loop()
        self._release()
        result = self._reached('finalized', 'shutdown', super().on_shutdown(state))
        if not self.run_done.done():
            self.run_done.set_result(0)      # a finalized node's process has nothing to do
        return result

    # --- helpers ----------------------------------------------------------------------
    def _reached(self, state, transition, result):
        if result == SUCCESS:
            self._announce(state, transition)
            self.get_logger().info(f'{transition}: {state}')
        return result

    def _announce(self, state, transition, refused=None):
        self.lifecycle_state = state
        self._lifecycle.publish(interface.lifecycle_message(
            self.kind, state, transition, self.get_clock().now().nanoseconds,
            name=self.get_fully_qualified_name(), refused=refused, links=self.links()))

    def when_active(self, callback):
        """``callback`` as a loop input (a subscription's or a timer's): run only while the
        node is active, the lifecycle's gate of every loop input in one place.

        Parameters
        ----------
        callback : callable
            The callback.

        Returns
        -------
        callable
            The gated callback.
        """
        def gated(*args):
            return callback(*args) if self.active else None
        return gated

    def wait_acked(self, publishers, limit):
        """Wait, ``limit`` s of steady time in all, until every reliable reader of each of
        ``publishers`` acknowledged what it was sent (a writer that goes first takes the
        rest along).

        Parameters
        ----------
        publishers : sequence of rclpy.publisher.Publisher
            The writers, in the order waited for.
        limit : float
            Seconds in all.

        Returns
        -------
        bool
            True if all were acknowledged in time.
        """
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        deadline = steady.now().nanoseconds + limit * 1e9
        for publisher in publishers:
            left = (deadline - steady.now().nanoseconds) / 1e9
            if left <= 0 or not publisher.wait_for_all_acked(Duration(seconds=left)):
                return False
        return True

    def counted_publisher(self, msg_type, topic, profile):
        """A loop output whose writer's matched readers the ``lifecycle`` document carries
        (``links``), announced again as they change: the plant starts a run once they are
        all matched.

        Parameters
        ----------
        msg_type : type
            The message class.
        topic : str
            The topic.
        profile : rclpy.qos.QoSProfile
            The publisher's profile.

        Returns
        -------
        nftsmc_ros.qos.ReaderCount
            The publisher and its count.
        """
        readers = qos.ReaderCount(self, msg_type, topic, profile,
                                        on_change=self._announce_links)
        self._links[topic] = readers
        return readers

    def links(self):
        """The ``links`` of the ``lifecycle`` document.

        Returns
        -------
        dict or None
            {topic: readers matched} of the counted publishers; None without any.
        """
        return {topic: r.count for topic, r in self._links.items()} or None

    def _announce_links(self, _count):
        self._announce(self.lifecycle_state, None)

    def _entities(self):
        return {*self.publishers, *self.subscriptions, *self.timers, *self.clients}

    def _release(self):
        self._destroy(self._made)
        self._made = ()
        self._links = {}
        self.params.unload()

    def _destroy(self, entities):
        destroyers = ((Publisher, self.destroy_publisher),
                      (Subscription, self.destroy_subscription),
                      (Timer, self.destroy_timer), (Client, self.destroy_client))
        for entity in entities:
            for kind, destroy in destroyers:
                if isinstance(entity, kind):
                    destroy(entity)
                    break
