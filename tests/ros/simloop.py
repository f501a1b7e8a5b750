"""The loop on a clock the test drives: the real plant, observer and controller nodes in this
process, on one executor the test steps, with faults at given samples.

Time is an input here, as ros2_controllers passes ``update(time, period)`` to a controller
under test.  Every node reads its ROS clock, and the harness owns that clock (an rclpy
TimeSource attached to each node's clock, ROS time active).  :meth:`SimLoop.step` moves it
one period on: the plant's timer fires, and every message that follows from it is handed
over before the step returns.  Messages still cross DDS between the nodes (this process, a
domain of its own), but each subscription's callback is behind a :class:`Gate`: the harness
waits until DDS has brought every subscription everything published to it, then calls the
callbacks one message at a time in the order the messages were published.  So a run depends
on nothing the host does: the same schedule gives the same trace, bit for bit, on a fast
machine and a slow one, and assertions count samples.

A fault schedule is plain calls between steps: :meth:`destroy` and :meth:`start` a node (a
killed process and its replacement), :meth:`cut` and :meth:`restore` what a node receives
(lost: a silenced link or sender; or held and delivered late, as a reliable link re-sends
after an outage), :meth:`stall` the whole host, :meth:`inject` foreign or corrupt messages,
:meth:`set_parameters` through the nodes' parameter services, and ``drop_rate`` with
``drop_seed`` for seeded loss inside the nodes.

The wall clock appears once: :data:`GUARD`, the time after which a step that cannot finish
(a deadlock in the code under test) fails instead of hanging the suite.
"""
import bisect
import collections
import itertools
import os
import time

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.time_source import TimeSource
from rosgraph_msgs.msg import Clock as ClockMessage

from nftsmc_analysis.alignment import trace_from_records
from nftsmc_controller.controller_node import ControllerNode
from nftsmc_core.params import for_example, specs_for, validate
from nftsmc_observer.observer_node import ObserverNode
from nftsmc_plant.plant_node import PlantNode
from nftsmc_ros import diagnostics, documents, interface, qos

from integration.harness import new_domain

__all__ = ['SimLoop', 'Stuck', 'GUARD', 'START_NS']

NODES = {'observer': ObserverNode, 'controller': ControllerNode, 'plant': PlantNode}
LOOP_TOPICS = (*interface.FIELDS, interface.COMMAND, interface.REFERENCE,
               interface.PLANT_STATUS, interface.CONFIG, interface.LIFECYCLE)
LATCHED = (interface.PLANT_STATUS, interface.CONFIG,
           interface.LIFECYCLE)    # transient-local: a late reader gets each writer's last
GUARD = 30.0                 # s of wall time a step may take before it is a deadlock
START_NS = 1_000_000_000     # the simulated clock's reading when the harness starts


class Stuck(AssertionError):
    """A step could not finish: a message never came, or the plant's timer never fired."""


def _topic(name):
    return name.lstrip('/')


def _fields(topic, msg):
    """(stamp, frame_id, values) of a stamped loop message, or (None, None, data), whether
    it is a message object or serialized bytes (the nodes publish and take those)."""
    if isinstance(msg, bytes):
        try:
            return (None, None, interface.decode_command(msg)) if topic == interface.COMMAND else \
                interface.decode(msg)
        except ValueError:        # garbage a test injected
            return None, None, msg
    if hasattr(msg, 'header'):
        return interface.stamp_ns(msg), msg.header.frame_id, interface.unpack(msg)
    return None, None, msg.data


def _identity(topic, msg):
    """What tells one loop message from another: its stamp, frame and values, or its data
    (as text: a NaN equals itself there)."""
    return repr(_fields(topic, msg))


class Gate:
    """One subscription's link: DDS hands it the messages, the harness hands them on."""

    def __init__(self, loop, node, subscription):
        self.loop, self.node, self.subscription = loop, node, subscription
        self.topic = _topic(subscription.topic_name)
        self.latched = self.topic in LATCHED
        # the first publication this subscription will be given (volatile: none before it)
        self.base = len(loop.sequence[self.topic])
        self.received = 0
        # latched: the last message of each writer now, and every one published from now
        self.owed = set(loop.latest[self.topic].values()) if self.latched else set()
        self.base_number = loop.last_number
        self.got = set()
        self.inbox = collections.deque()      # (sequence number, message)
        self.held = []                        # messages of a held link, in order
        self.callback = subscription.callback
        subscription.callback = self.arrive

    def arrive(self, msg):
        if self.latched:      # writers' streams interleave: placed by number, in order
            seq = self.loop.latched_number(self.topic, msg.data, self)
            self.got.add(seq)
        else:
            index = self.base + self.received
            seq = self.loop.sequence[self.topic][index]
            if _identity(self.topic, msg) != self.loop.identity[self.topic][index]:
                raise AssertionError(f'{self.topic}: DDS delivered message {index} out of '
                                     'order or lost one: the harness cannot order this run')
        self.received += 1
        mode = self.loop.link_state(self.node, self.topic)
        if mode == 'hold':
            self.held.append((seq, msg))
        elif mode == 'open':
            bisect.insort(self.inbox, (seq, msg), key=lambda item: item[0])
        # 'drop': lost

    def due(self):
        """Latched: the numbers this subscription is owed (those of live writers)."""
        live = set(self.loop.latest[self.topic].values())
        return {n for n in self.owed if n in live} | {
            n for n, _, _ in self.loop._latched[self.topic] if n > self.base_number}

    def complete(self):
        if self.latched:
            return self.due() <= self.got
        return self.base + self.received >= len(self.loop.sequence[self.topic])


class SimLoop:
    """The three nodes with the schema parameters ``values`` (Example 1 by default) on a
    simulated clock at ``values['rate_hz']``; samples count from the plant's first."""

    def __init__(self, example=1, nodes=('observer', 'controller', 'plant'), ros_args=(),
                 **changes):
        changes.setdefault('drop_seed', 1)      # a drop_rate set later loses the same samples
        self.values = validate({**for_example(example), **changes})
        self.example = example
        # each node starts with the scenario's values of its parameters, as from a params
        # file; with ``ros_args`` (e.g. a --params-file) only with ``changes`` on top of them
        self.overrides = {name: {spec.name: self.values[spec.name] for spec in specs_for(name)
                                 if not ros_args or spec.name in changes}
                          for name in NODES}
        self.period_ns = round(1e9 / self.values['rate_hz'])
        self.now_ns = START_NS
        self.context = rclpy.Context()
        # discovery off (read once, by init): the nodes of this process find each other,
        # nothing outside it does, so no other test or session on the machine can
        # cross-talk, whatever its domain
        before = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
        try:
            rclpy.init(context=self.context, domain_id=new_domain(),
                       args=['--ros-args', *ros_args] if ros_args else None)
        finally:
            if before is None:
                del os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
            else:
                os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = before
        self.executor = SingleThreadedExecutor(context=self.context)
        self.time_source = TimeSource()
        self.time_source.ros_time_is_active = True
        self._set_clock()
        self.sequence = {topic: [] for topic in LOOP_TOPICS}   # global numbers, per topic
        self.identity = {topic: [] for topic in LOOP_TOPICS}   # _identity of each, in order
        self.latest = {topic: {} for topic in LATCHED}    # writer -> number of its last
        # what the loop's nodes published: (stamp, sim ns, values or data); not the tests'
        self.records = {topic: [] for topic in LOOP_TOPICS}
        self.diagnostics = {}               # node -> its /diagnostics statuses, in order
        self._latched = {topic: [] for topic in LATCHED}   # (number, data, writer) of each
        self.last_number = -1
        self._numbers = itertools.count()
        self.nodes, self.gates, self.links = {}, [], {}
        self.ticks = 0                      # plant timer callbacks run
        self.tester = rclpy.create_node('sim_loop_tester', context=self.context)
        self._clock_of(self.tester)
        self.executor.add_node(self.tester)
        # a reader of the truth, as the recorder: in realtime the plant publishes
        # ``disturbance`` only while one is matched (the records come from its publish)
        self.truth_reader = self.tester.create_subscription(
            interface.Vector3Stamped, interface.DISTURBANCE, lambda msg: None,
            qos.loop_qos(self.values['mode']), raw=True)
        self._injectors = {}
        self._clients = {}
        for name in nodes:
            self.start(name)

    # --- the clock ------------------------------------------------------------
    def _set_clock(self):
        msg = ClockMessage()
        msg.clock.sec, msg.clock.nanosec = divmod(self.now_ns, 1_000_000_000)
        self.time_source.clock_callback(msg)

    def _clock_of(self, node):
        self.time_source.attach_clock(node.get_clock())

    @property
    def samples(self):
        """State samples the plants have published so far (each with its disturbance)."""
        return len(self.records[interface.DISTURBANCE])

    def step(self, count=1):
        """Move the clock ``count`` periods on, one at a time; each one lets the plant's timer
        fire (if the plant runs) and every message that follows be delivered."""
        for _ in range(count):
            self.now_ns += self.period_ns
            self._set_clock()
            if 'plant' in self.nodes:
                ticks = self.ticks
                self.spin_until(lambda: self.ticks > ticks, 'the plant timer to fire')
            self.settle()

    def stall(self, periods):
        """The whole host stops for ``periods`` periods: the clock jumps, nothing runs."""
        self.now_ns += (periods - 1) * self.period_ns
        self.step()

    # --- delivery ---------------------------------------------------------------
    def spin_until(self, condition, what):
        deadline = time.monotonic() + GUARD
        while not condition():
            if time.monotonic() > deadline:
                raise Stuck(f'timed out after {GUARD:g} s of wall time waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def settle(self):
        """Deliver everything in flight, one message at a time in publication order (one
        message's subscribers in the order their subscriptions were made)."""
        while True:
            self.spin_until(lambda: all(g.complete() for g in self.gates),
                             'DDS to deliver what was published')
            pending = [g for g in self.gates if g.inbox]
            if not pending:
                return
            gate = min(pending, key=lambda g: g.inbox[0][0])
            _, msg = gate.inbox.popleft()
            gate.callback(msg)

    def latched_number(self, topic, data, gate):
        """The number of the latched message ``data`` that ``gate`` is owed and lacks (or was
        owed when it was made: a writer's message replaced since may still come)."""
        owed = gate.due() | gate.owed
        for seq, published, _ in self._latched[topic]:
            if seq in owed and seq not in gate.got and published == data:
                return seq
        raise AssertionError(f'{topic}: a message nobody published here: {data!r}')

    def _wait_matched(self):
        def matched():
            for pub in [p for n in self.nodes.values() for p in n.publishers] + \
                    list(self._injectors.values()):
                topic = _topic(pub.topic_name)
                if topic in LOOP_TOPICS and pub.get_subscription_count() != \
                        sum(g.topic == topic for g in self.gates) + \
                        (topic == interface.DISTURBANCE):
                    return False
            return all(g.subscription.get_publisher_count() >= self._writers(g.topic)
                       for g in self.gates)
        self.spin_until(matched, 'publishers and subscriptions to match')

    def _writers(self, topic):
        return sum(_topic(p.topic_name) == topic for n in self.nodes.values()
                   for p in n.publishers) + (topic in self._injectors)

    # --- nodes ------------------------------------------------------------------
    def start(self, name, **changes):
        """Create node ``name`` (again: a restarted process) with its start parameters and
        ``changes``; returns once its topics are matched."""
        if name in self.nodes:
            raise ValueError(f'{name} runs already')
        self.overrides[name].update(changes)
        if name == 'plant':       # the run starts once the loop's other nodes listen
            self.overrides[name]['wait_for_subscribers'] = sum(
                n in self.nodes for n in ('observer', 'controller'))
        overrides = [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
                     for k, v in self.overrides[name].items()]
        node = self._observed(NODES[name], name)(context=self.context,
                                                 parameter_overrides=overrides)
        self._clock_of(node)
        self.nodes[name] = node
        self.executor.add_node(node)
        self._wait_matched()
        self.settle()            # e.g. the latched plant_status a new node is given
        return node

    def _observed(self, node_class, name):
        """``node_class`` whose loop publishers are recorded, whose loop subscriptions are
        gated and whose timers are counted as they are made (the plant publishes its first
        status in its constructor)."""
        loop = self

        class Observed(node_class):
            def create_publisher(self, msg_type, topic, *args, **kwargs):
                pub = super().create_publisher(msg_type, topic, *args, **kwargs)
                if _topic(topic) in LOOP_TOPICS:
                    loop._record(pub, _topic(topic), name)
                elif topic == diagnostics.TOPIC:
                    loop._record_diagnostics(pub, name)
                return pub

            def create_subscription(self, msg_type, topic, *args, **kwargs):
                sub = super().create_subscription(msg_type, topic, *args, **kwargs)
                if _topic(topic) in LOOP_TOPICS:
                    loop.gates.append(Gate(loop, name, sub))
                return sub

            def destroy_subscription(self, subscription):
                # a managed node's cleanup: nothing more comes to it
                loop.gates = [g for g in loop.gates if g.subscription is not subscription]
                return super().destroy_subscription(subscription)

            def destroy_publisher(self, publisher):
                topic = _topic(publisher.topic_name)
                if topic in LATCHED:                 # its latched message went with it
                    loop.latest[topic].pop(name, None)
                return super().destroy_publisher(publisher)

            def create_timer(self, period, callback, *args, **kwargs):
                # on the simulated clock from the start: a timer made on the system clock
                # keeps its deadline when the clock is switched
                loop._clock_of(self)

                def counted():
                    loop.ticks += 1
                    callback()
                return super().create_timer(period, counted if name == 'plant' else callback,
                                            *args, **kwargs)

        Observed.__name__ = node_class.__name__
        return Observed

    def _record_diagnostics(self, pub, writer):
        """Keep each DiagnosticStatus ``writer`` publishes, as {name: value}, with the
        simulated time it was published at (``at``)."""
        publish = pub.publish

        def recorded(msg):
            for status in msg.status:
                self.diagnostics.setdefault(writer, []).append(
                    {'at': self.now_ns, **diagnostics.read_diagnostic(status)})
            publish(msg)
        pub.publish = recorded

    def _record(self, pub, topic, writer, injected=False):
        publish = pub.publish

        def recorded(msg):
            number = self.last_number = next(self._numbers)
            self.sequence[topic].append(number)
            self.identity[topic].append(_identity(topic, msg))
            if topic in LATCHED:
                self._latched[topic].append((number, msg.data, writer))
                self.latest[topic][writer] = number       # latched, depth 1
            if not injected:
                stamp, _, values = _fields(topic, msg)
                self.records[topic].append((stamp, self.now_ns, values))
            publish(msg)
        pub.publish = recorded

    def destroy(self, name):
        """Node ``name`` ends as a killed process does: nothing of it is left."""
        node = self.nodes.pop(name)
        self.gates = [g for g in self.gates if g.node != name]
        for latest in self.latest.values():
            latest.pop(name, None)                # its latched messages went with it
        self.executor.remove_node(node)
        node.destroy_node()
        self._wait_matched()

    # --- links --------------------------------------------------------------------
    def cut(self, node, topics=LOOP_TOPICS, hold=False):
        """What ``node`` would receive on ``topics`` is lost from now on, or with ``hold``
        kept and delivered at :meth:`restore` (a reliable link re-sending after an outage)."""
        for topic in topics:
            self.links[(node, topic)] = 'hold' if hold else 'drop'

    def restore(self, node, topics=LOOP_TOPICS):
        for topic in topics:
            self.links.pop((node, topic), None)
        for gate in self.gates:
            if gate.node == node and gate.topic in topics:
                gate.inbox.extend(gate.held)
                gate.held.clear()
        self.settle()

    def link_state(self, node, topic):
        return self.links.get((node, topic), 'open')

    def inject(self, topic, msg):
        """Publish ``msg`` on ``topic`` from a foreign node of the test, and deliver it."""
        if topic not in self._injectors:
            kind = {interface.COMMAND: interface.Float64, interface.REFERENCE: interface.Float64,
                    interface.PLANT_STATUS: interface.String,
                    interface.CONFIG: interface.String}.get(
                topic, interface.FIELDS.get(topic, (None,))[0])
            profile = (qos.CONFIG_QOS if topic in LATCHED
                       else qos.loop_qos('realtime', True))
            pub = self.tester.create_publisher(kind, topic, profile)
            self._record(pub, topic, 'tester', injected=True)
            self._injectors[topic] = pub
            self._wait_matched()
        self._injectors[topic].publish(msg)
        self.settle()

    # --- parameters ---------------------------------------------------------------
    def _client(self, name):
        if name not in self._clients:
            client = AsyncParameterClient(self.tester, name)
            self.spin_until(client.services_are_ready, f'the parameter services of {name}')
            self._clients[name] = client
        return self._clients[name]

    def set_parameters(self, name, atomically=False, **values):
        """Set ``values`` on node ``name`` through its parameter services (as ``ros2 param
        set`` does), between two samples; the SetParametersResult of each, or of all."""
        client = self._client(name)
        parameters = [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
                      for k, v in values.items()]
        future = (client.set_parameters_atomically if atomically else
                  client.set_parameters)(parameters)
        self.spin_until(future.done, f'the parameter service of {name} to answer')
        response = future.result()
        self.settle()
        return response.result if atomically else response.results

    # --- lifecycle ---------------------------------------------------------------------
    def change_state(self, name, transition):
        """Ask node ``name`` for a lifecycle ``transition`` ('deactivate', ...) through its
        ``~/change_state`` service, as a lifecycle manager does, between two samples; True if
        it succeeded."""
        key = (name, 'change_state')
        if key not in self._clients:
            client = self.tester.create_client(ChangeState, f'/{name}/change_state')
            self.spin_until(client.service_is_ready, f'the change_state service of {name}')
            self._clients[key] = client
        future = self._clients[key].call_async(
            ChangeState.Request(transition=Transition(label=transition)))
        self.spin_until(future.done, f'the change_state service of {name} to answer')
        self.settle()
        return future.result().success

    def get_state(self, name):
        """The lifecycle state label of node ``name``, from its ``~/get_state`` service."""
        key = (name, 'get_state')
        if key not in self._clients:
            client = self.tester.create_client(GetState, f'/{name}/get_state')
            self.spin_until(client.service_is_ready, f'the get_state service of {name}')
            self._clients[key] = client
        future = self._clients[key].call_async(GetState.Request())
        self.spin_until(future.done, f'the get_state service of {name} to answer')
        return future.result().current_state.label

    # --- results ----------------------------------------------------------------------
    def trace(self, since=None):
        """The run as a Trace (t from the plant's run start), from what the nodes published;
        ``since``: only samples stamped at or after that ns."""
        records = {topic: [r for r in self.records[topic] if since is None or r[0] >= since]
                   for topic in interface.FIELDS}
        return trace_from_records(records, self.values)

    def statuses(self):
        """Every plant_status document published, in order."""
        return [documents.read_plant_status(data) for _, _, data in self.records[interface.PLANT_STATUS]]

    def configs(self, node):
        """Every config ``node`` published (documents.Config), in order."""
        return [c for c in (documents.read_config(data) for _, _,
                            data in self.records[interface.CONFIG])
                if c.node == node]

    def close(self):
        for name in list(self.nodes):
            node = self.nodes.pop(name)
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        self.tester.destroy_node()
        rclpy.try_shutdown(context=self.context)
