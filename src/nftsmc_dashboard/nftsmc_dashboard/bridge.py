"""The dashboard's ROS side: a node that reads the loop topics, sets parameters and sends
setpoints, nothing else.

Its callbacks run on an executor in a background thread (nftsmc_ros.node_main.Spinner); the
web server runs in the asyncio loop of the main thread and uses the node as its backend
(nftsmc_dashboard.server).  The hot path is the loop topics, 4000 messages a second at
1 kHz: they are not dispatched one callback each (a wake-up of this process per message,
competing with the loop for the cores) but taken in a batch at each push, 25 times a
second, from subscriptions of a second node that no executor spins; raw, one struct decode
each (nftsmc_ros.interface.decode), joined by stamp and decimated on model time
(model.SampleJoiner).  Best effort: no writer of the loop re-sends anything for it.
Parameters go through each node's standard services (rclpy.parameter_client), so a change
made here is on ``/parameter_events`` and in the bag like any other; changes made
elsewhere come from ``/parameter_events``.  Lifecycle transitions go through each node's
``~/change_state`` service, as ``nftsmc lifecycle`` sends them; the states shown are those
the nodes announce on ``lifecycle``.  A setpoint goes on the controller's ``reference``
topic, as ``nftsmc setpoint`` sends one.
"""
import asyncio
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import (HistoryPolicy, QoSProfile, ReliabilityPolicy, DurabilityPolicy,
                       qos_profile_parameter_events)

from nftsmc_ros import diagnostics, documents, interface, qos

from . import model

__all__ = ['DashboardNode', 'SAMPLE_QOS']

# best effort, volatile: matches the loop's writers in every mode (reliable or not,
# transient-local in lockstep) and asks none of them to re-send a sample it missed
# (the depth holds the messages between two takes, with room for a late one)
SAMPLE_QOS = QoSProfile(depth=250, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
CALL_TIMEOUT = 5.0        # s for a parameter service to answer
WATCH_PERIOD = 0.5        # s between looks at which nodes answer
NOT_SETTABLE = ('use_sim_time',)   # the nodes refuse it while they run


class DashboardNode(Node):
    """Reads ``state``, ``disturbance``, ``estimate``, ``controller_state``,
    ``reference_state``, ``plant_status``, ``lifecycle`` and the loop nodes'
    ``/diagnostics``; calls the parameter and change_state services of :data:`model.NODES`;
    publishes the page's setpoints on ``reference``.

    The backend methods (:attr:`catalogue`, :meth:`initial_messages`, :meth:`drain`,
    :meth:`set`, :meth:`get`, :meth:`transition`, :meth:`change_state`, :meth:`setpoint`,
    :meth:`watch`) are
    called in the asyncio ``loop``'s thread; a node's service has ``call_timeout`` s to
    answer.  ``page=False`` leaves out what only the page uses (the sample readers and the
    setpoint writer): a backend of parameters and lifecycle, as the Foxglove bridge uses it.
    """

    def __init__(self, loop, window=10.0, max_rate=250.0, push_rate=25.0, context=None,
                 page=True, name='nftsmc_dashboard', call_timeout=CALL_TIMEOUT):
        super().__init__(name, context=context, start_parameter_services=False)
        self.loop = loop
        self.window, self.max_rate, self.push_rate = window, max_rate, push_rate
        self._joiner = model.SampleJoiner({topic: names for topic, (_, names)
                                           in interface.FIELDS.items()}, max_rate)
        self._history = model.History(window)
        self._events = deque()       # messages from the ROS thread, for every page
        self._reload = set()         # nodes that (re)declared parameters: describe again
        self.catalogue = {}          # node -> {name: parameter_info}, of those that answer
        self._status = None
        # taken in :meth:`drain`: a node of its own that no executor spins (state first, so
        # each batch has the states before the messages that answer them)
        self.sampler = Node(f'{name}_samples', context=context,
                            start_parameter_services=False)
        self._samples = [(topic, self.sampler.create_subscription(
            kind, topic, lambda data: None, SAMPLE_QOS, raw=True))
            for topic, (kind, _) in interface.FIELDS.items()] if page else []
        self.create_subscription(interface.String, interface.PLANT_STATUS, self._on_status,
                                 qos.CONFIG_QOS)
        self._health = {}            # node -> its last diagnostics message
        self.create_subscription(DiagnosticArray, diagnostics.TOPIC, self._on_diagnostics, 10)
        self._lifecycle = {}         # node -> its last lifecycle message
        self.create_subscription(interface.String, interface.LIFECYCLE, self._on_lifecycle,
                                 qos.CONFIG_READER_QOS)
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_event,
                                 qos_profile_parameter_events)
        namespace = self.get_namespace().rstrip('/')
        self.full_names = {f'{namespace}/{node}': node for node in model.NODES}
        self.parameter_clients = {node: AsyncParameterClient(self, node) for node in model.NODES}
        self.change_state_clients = {node: self.create_client(ChangeState, f'{node}/change_state')
                                     for node in model.NODES}
        # setpoints for x1, as `ros2 topic pub` sends them (the ROS default QoS)
        self.setpoints = self.create_publisher(interface.Float64, interface.REFERENCE, 10) \
            if page else None
        self.call_timeout = call_timeout

    def destroy_node(self):
        self.sampler.destroy_node()
        super().destroy_node()

    # --- ROS thread -----------------------------------------------------------------------
    def _on_status(self, msg):
        status = documents.read_plant_status(msg.data, default=None)
        if status is None:
            return
        self._events.append({'type': 'status', 'status': status})

    def _on_diagnostics(self, array):
        for status in array.status:
            node, _, task = status.name.rpartition(': ')
            node = node.rsplit('/', 1)[-1]
            if task == 'loop' and node in model.NODES:
                self._events.append(model.diagnostics_message(
                    node, diagnostics.read_diagnostic(status)))

    def _on_lifecycle(self, msg):
        document = documents.read_lifecycle(msg.data, default={})
        if document.get('node') in model.NODES:
            self._events.append(model.lifecycle_message(document['node'], document['state']))

    def _on_event(self, event):
        node = self.full_names.get(event.node)
        if node is None:
            return
        if event.new_parameters or event.deleted_parameters:
            self._reload.add(node)    # a node (re)started: its descriptors may differ
        values = {p.name: parameter_value_to_python(p.value)
                  for p in (*event.new_parameters, *event.changed_parameters)}
        if values:
            self._events.append(model.changed_message(node, values))

    # --- the asyncio thread: the web server's backend -----------------------------------
    def initial_messages(self):
        messages = [model.hello_message(self.window, self.max_rate, self.push_rate)]
        messages += [model.parameters_message(node, self.catalogue[node].values())
                     if node in self.catalogue else model.parameters_message(node, (), False)
                     for node in model.NODES]
        if self._status is not None:
            messages.append({'type': 'status', 'status': self._status})
        messages += list(self._health.values()) + list(self._lifecycle.values())
        messages.append(model.samples_message(self._history.snapshot(), new_run=True))
        return messages

    def drain(self):
        messages = []
        while self._events:
            message = self._events.popleft()
            if message['type'] == 'changed' and message['node'] in self.catalogue:
                known = self.catalogue[message['node']]
                for name, value in message['values'].items():
                    if name in known:
                        known[name]['value'] = value
            elif message['type'] == 'status':
                self._status = message['status']
            elif message['type'] == 'diagnostics':
                self._health[message['node']] = message
            elif message['type'] == 'lifecycle':
                self._lifecycle[message['node']] = message
            messages.append(message)
        self._take_samples()
        rows = self._joiner.take()
        messages += [model.samples_message(batch, new_run)
                     for new_run, batch in self._history.extend(rows)]
        return messages

    def _take_samples(self):
        """Every loop message DDS holds for the sampler node, into the joiner."""
        joiner = self._joiner
        for topic, subscription in self._samples:
            for data, _ in take_serialized(subscription):
                try:
                    stamp, _, values = interface.decode(data)
                except ValueError:
                    continue          # not a loop message: nothing to plot
                joiner.add(topic, stamp, values)

    async def set(self, request):
        """Set the checked ``request`` through the node's services; the result message (the
        node's reason if it refused)."""
        client = self.parameter_clients[request.node]
        parameters = [Parameter(name, value=value) for name, value in request.values.items()]
        names = list(request.values)
        try:
            if request.atomic:
                result = (await self._call(
                    client.set_parameters_atomically(parameters))).result
                successful, reason = result.successful, result.reason
            else:
                results = (await self._call(client.set_parameters(parameters))).results
                successful = all(r.successful for r in results)
                reason = '; '.join(r.reason for r in results if not r.successful)
        except (asyncio.TimeoutError, ConnectionError) as exc:
            return model.result_message(request.id, request.node, names, False,
                                        f'{request.node} did not answer ({exc or "timeout"})')
        return model.result_message(request.id, request.node, names, successful,
                                    reason if not successful else '')

    async def get(self, node, names):
        """{name: value} that ``node`` holds now, of those of ``names`` it declares (asked
        of the node itself, not of :attr:`catalogue`)."""
        values = (await self._call(self.parameter_clients[node].get_parameters(
            list(names)))).values
        return {name: parameter_value_to_python(value) for name, value in zip(names, values)
                if value.type != 0}          # NOT_SET: not declared

    async def change_state(self, node, label):
        """Ask ``node`` for the lifecycle transition ``label`` through its change_state
        service: whether it made it.  ConnectionError, with the reason, if it has no such
        service or did not answer."""
        client = self.change_state_clients[node]
        if not client.service_is_ready():
            raise ConnectionError(f'{node} has no lifecycle services')
        call = ChangeState.Request(transition=Transition(label=label))
        try:
            return (await self._call(client.call_async(call))).success
        except (asyncio.TimeoutError, ConnectionError) as exc:
            raise ConnectionError(f'{node} did not answer ({exc or "timeout"})') from None

    async def transition(self, request):
        """Ask the node for the checked lifecycle ``request`` (:meth:`change_state`); the
        result message (why not, if it refused)."""
        try:
            successful = await self.change_state(request.node, request.transition)
        except ConnectionError as exc:
            return model.result_message(request.id, request.node, (), False, str(exc))
        state = self._lifecycle.get(request.node, {}).get('state', 'unknown')
        return model.result_message(request.id, request.node, (), successful, '' if successful
                                    else f'{request.transition} refused (it is {state})')

    async def setpoint(self, request):
        """Publish the checked setpoint ``request`` on ``reference``; the result message
        (refused while the controller's reader is not matched: nothing would take it)."""
        controller = f'{self.get_namespace().rstrip("/")}/controller'
        if not qos.read_by(self, self.setpoints, controller):
            return model.result_message(request.id, 'controller', (), False,
                                        f'{controller} does not read '
                                        f'{self.setpoints.topic_name}')
        self.setpoints.publish(interface.Float64(data=request.value))
        return model.result_message(request.id, 'controller', (), True, '')

    async def watch(self):
        """Forever: describe a node when it comes (or re-declares its parameters), say when
        it goes."""
        while True:
            for node, client in self.parameter_clients.items():
                ready = client.services_are_ready()
                if ready and (node not in self.catalogue or node in self._reload):
                    self._reload.discard(node)
                    try:
                        self.catalogue[node] = await self._describe(node)
                    except (asyncio.TimeoutError, ConnectionError):
                        continue         # it went again meanwhile: next time
                    self._events.append(model.parameters_message(
                        node, self.catalogue[node].values()))
                elif not ready and node in self.catalogue:
                    del self.catalogue[node]
                    self._events.append(model.parameters_message(node, (), False))
            await asyncio.sleep(WATCH_PERIOD)

    async def _describe(self, node):
        client = self.parameter_clients[node]
        names = list((await self._call(client.list_parameters())).result.names)
        descriptors = (await self._call(client.describe_parameters(names))).descriptors
        values = (await self._call(client.get_parameters(names))).values
        catalogue = {}
        for name, descriptor, value in zip(names, descriptors, values):
            ranges = descriptor.floating_point_range or descriptor.integer_range
            bounds = (ranges[0].from_value, ranges[0].to_value) if ranges else None
            catalogue[name] = model.parameter_info(
                name, descriptor.type, parameter_value_to_python(value),
                descriptor.description, descriptor.read_only or name in NOT_SETTABLE,
                bounds, None, descriptor.additional_constraints)
        return catalogue

    def _call(self, future, timeout=None):
        """An awaitable of an rclpy future (done in the executor's thread)."""
        result = self.loop.create_future()

        def settle(done):
            if result.done():
                return
            if done.exception() is not None:
                result.set_exception(ConnectionError(str(done.exception())))
            elif done.result() is None:
                result.set_exception(ConnectionError('no answer'))
            else:
                result.set_result(done.result())
        future.add_done_callback(lambda done: self.loop.call_soon_threadsafe(settle, done))
        return asyncio.wait_for(result, self.call_timeout if timeout is None else timeout)


def take_serialized(subscription):
    """Every serialized message DDS holds for a raw ``subscription``, oldest first, each as
    (bytes, its rmw message info: ``received_timestamp`` etc.).

    rclpy has no public call that takes a message without dispatching a callback: its
    executors take through ``subscription.handle.take_message(msg_type, raw)`` under the
    handle's lock, and so does this, the one place the dashboard goes below rclpy's public
    API (the dashboard tests show every sample arriving through it).  Taking in a batch at
    each push costs a fraction of a callback per message.
    """
    handle = subscription.handle
    with handle:
        while True:
            taken = handle.take_message(subscription.msg_type, True)
            if taken is None:
                return
            yield taken
