"""``ros2 run nftsmc_dashboard foxglove`` (and ``nftsmc foxglove``): the live loop in the
Foxglove app, over the Foxglove WebSocket protocol (Foxglove's own ``foxglove-sdk``).

    foxglove [--host 127.0.0.1] [--port 8765] [--niceness 10] [--all-topics]
             [--ros-args ...]

Part of what foxglove_bridge serves on a stock install, in the same form, for the pip
path too (docs/foxglove.md):

* every topic of the graph whose type has a definition here (but ``command``, the bare u
  the controller publishes only while something reads it: ``--all-topics``), as a channel
  under its ROS name (message encoding ``cdr``, schema ``ros2msg`` with its dependencies),
  advertised when it appears; the raw CDR bytes pass through, stamped with their receive
  time.  A topic is read only while a client subscribes to it (best effort, or reliable
  and transient-local where every writer latches: a new client gets each node's last
  ``config``), taken in a batch :data:`TAKE_RATE` times a second as the dashboard takes
  its samples;
* the loop nodes' parameters, named ``/controller.kappa``: get, set (through the node's
  own parameter service: a refused value leaves the node as it was, the client gets the
  node's value back and a status message with the node's reason) and subscribe (a change
  made anywhere reaches subscribed clients, from ``/parameter_events``);
* each loop node's ``change_state`` service (lifecycle_msgs/srv/ChangeState, CDR), for
  activate and deactivate only.

The SDK calls the listener on its own thread; the ROS side is the dashboard's node
(nftsmc_dashboard.bridge.DashboardNode, ``page=False``) on an executor
thread, and this module's asyncio loop in the main thread does the rest.  A bad port or
host prints one line ``foxglove: error: ...`` and exits 2.
"""
import asyncio
import importlib
import os
import signal
import sys

import foxglove
import rclpy
from foxglove.websocket import Capability, ServerListener
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions

from nftsmc_ros import interface, qos
from nftsmc_ros.node_main import Spinner

from . import foxglove_model as fm
from . import model
from .bridge import SAMPLE_QOS, DashboardNode, take_serialized
from .main import serve_main, server_parser

__all__ = ['main', 'build_parser', 'FoxgloveBridge', 'TopicChannels', 'TAKE_RATE', 'LAYOUT']

TAKE_RATE = 50.0          # batches a second from each subscribed topic to the clients
WATCH_PERIOD = 0.5        # s between looks at the graph for new topics
CALL_TIMEOUT = 2.0        # s the SDK's thread waits for an answer to a client's request
NODE_TIMEOUT = 1.5        # s for each node's service to answer (the nodes asked at once)
CHANGE_STATE = 'lifecycle_msgs/srv/ChangeState'
#: The transitions a client may ask of a loop node: the switch, as the dashboard has it (a
#: shutdown or cleanup from any page a browser holds open would end or empty the loop).
ALLOWED = model.TRANSITIONS
TRANSITION_LABELS = {Transition.TRANSITION_ACTIVATE: 'activate',
                     Transition.TRANSITION_DEACTIVATE: 'deactivate'}
#: The Foxglove layout of the loop (Foxglove's Import layout): states, u, d against its
#: estimate, the parameters and the diagnostics panels.
LAYOUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'layouts', 'nftsmc.json')


def message_class(type_name):
    """The rclpy message class of ``geometry_msgs/msg/Vector3Stamped``; ImportError or
    AttributeError if this Python has none."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class _Bridged:
    """One topic as a channel; ``subscription`` while a client subscribes."""

    def __init__(self, topic, msg_class, profile, channel):
        self.topic, self.msg_class, self.profile, self.channel = \
            topic, msg_class, profile, channel
        self.clients = set()
        self.subscription = None


class TopicChannels:
    """The graph's topics as channels of ``context``, read through ``sampler`` (a node no
    executor spins) while a client subscribes; none whose last name is in ``skip``.  Called
    in one thread only."""

    def __init__(self, graph, sampler, context, skip=()):
        self.graph, self.sampler, self.context = graph, sampler, context
        self.skip = set(skip)
        self.by_id = {}           # channel id -> _Bridged
        self._seen = set()        # topics advertised, skipped or without a definition

    def watch(self):
        """Advertise every topic that has a writer and a known type and is new."""
        for topic, types in self.graph.get_topic_names_and_types():
            if topic in self._seen or len(types) != 1:
                continue
            if topic.rsplit('/', 1)[-1] in self.skip:
                self._seen.add(topic)
                continue
            writers = self.graph.get_publishers_info_by_topic(topic)
            if not writers:
                continue             # only readers so far: its writer's QoS decides
            self._seen.add(topic)
            try:
                definition = fm.message_definition(types[0])
                msg_class = message_class(types[0])
            except (KeyError, ImportError, AttributeError, ValueError):
                continue             # no definition or class here: not bridged
            latched = all(w.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for w in writers)
            channel = foxglove.Channel(
                topic, message_encoding=fm.MESSAGE_ENCODING, context=self.context,
                schema=foxglove.Schema(name=types[0], encoding=fm.SCHEMA_ENCODING,
                                       data=definition.encode()))
            self.by_id[channel.id()] = _Bridged(
                topic, msg_class, qos.CONFIG_READER_QOS if latched else SAMPLE_QOS, channel)

    def subscribe(self, client_id, channel_id):
        bridged = self.by_id.get(channel_id)
        if bridged is None:
            return
        new_client = client_id not in bridged.clients
        bridged.clients.add(client_id)
        latched = bridged.profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        if bridged.subscription is not None and latched and new_client:
            # a new reader, so the writers send their last messages again: the new client
            # gets each node's latest (the clients there before get them once more)
            self.sampler.destroy_subscription(bridged.subscription)
            bridged.subscription = None
        if bridged.subscription is None:
            bridged.subscription = self.sampler.create_subscription(
                bridged.msg_class, bridged.topic, lambda data: None, bridged.profile,
                raw=True)

    def unsubscribe(self, client_id, channel_id):
        bridged = self.by_id.get(channel_id)
        if bridged is None:
            return
        bridged.clients.discard(client_id)
        if not bridged.clients and bridged.subscription is not None:
            self.sampler.destroy_subscription(bridged.subscription)
            bridged.subscription = None

    def take(self):
        """Every message the subscribed topics hold, to their channels; how many."""
        count = 0
        for bridged in self.by_id.values():
            if bridged.subscription is None:
                continue
            for data, info in take_serialized(bridged.subscription):
                bridged.channel.log(data, log_time=info['received_timestamp'])
                count += 1
        return count


class FoxgloveBridge(ServerListener):
    """The listener of the SDK's server and what it asks of ROS.

    ``node`` is a :class:`~nftsmc_dashboard.bridge.DashboardNode` (spun elsewhere) and
    ``loop`` the asyncio loop its backend methods run in; the SDK calls the ``on_*``
    methods on its own thread, which wait for ``loop`` up to :data:`CALL_TIMEOUT`.
    """

    def __init__(self, node, loop, context, skip=()):
        self.node, self.loop = node, loop
        self.topics = TopicChannels(node, node.sampler, context, skip)
        self.server = None        # the SDK's server, once started
        self.full = {short: full for full, short in node.full_names.items()}

    # --- channels -------------------------------------------------------------------------
    def on_subscribe(self, client, channel):
        self.loop.call_soon_threadsafe(self.topics.subscribe, client.id, channel.id)

    def on_unsubscribe(self, client, channel):
        self.loop.call_soon_threadsafe(self.topics.unsubscribe, client.id, channel.id)

    def push(self):
        """What the subscribed topics hold, and the parameters changed, to the clients."""
        self.topics.take()
        self.publish_changes(self.node.drain())

    # --- parameters -----------------------------------------------------------------------
    def on_get_parameters(self, client, param_names, request_id=None):
        return self._wait(self.get_parameters(param_names), [])

    def on_set_parameters(self, client, parameters, request_id=None):
        requested = [(p.name, p.get_value()) for p in parameters]
        return self._wait(self.set_parameters(requested),
                          [], on_timeout='the nodes did not answer in time')

    def _wait(self, coroutine, default, on_timeout=None):
        future = asyncio.run_coroutine_threadsafe(coroutine, self.loop)
        try:
            return future.result(CALL_TIMEOUT)
        except TimeoutError:
            future.cancel()
            if on_timeout:
                self._status(on_timeout)
        except Exception as exc:          # a bug must not reach the SDK's thread
            self._status(f'the bridge failed on this request: {exc!r}')
        return default

    def _status(self, message):
        """An error status to the clients (the SDK has none for one client alone)."""
        if self.server is not None:
            self.server.publish_status(message, foxglove.StatusLevel.Error)

    def _parameter(self, node, name, value):
        """The SDK's Parameter of ``node``'s ``name``: a double stays a double on the wire."""
        kind = self.node.catalogue.get(node, {}).get(name, {}).get('type')
        hint = {'double': foxglove.ParameterType.Float64,
                'double_array': foxglove.ParameterType.Float64Array}.get(kind)
        if hint is not None:
            value = float(value) if kind == 'double' else [float(v) for v in value]
        return foxglove.Parameter(fm.parameter_name(self.full[node], name), value=value,
                                  type=hint)

    def _short(self, full_name):
        """(short node name, parameter) of ``/controller.kappa``; None if no loop node's."""
        try:
            node, name = fm.split_parameter_name(full_name)
        except ValueError:
            return None
        short = self.node.full_names.get(node)
        return (short, name) if short in self.node.catalogue else None

    async def get_parameters(self, names):
        """The Parameters of ``names`` (every loop node's, if empty) as the nodes hold them."""
        wanted = {}
        if not names:
            wanted = {node: list(known) for node, known in self.node.catalogue.items()}
        for full_name in names:
            found = self._short(full_name)
            if found is not None:
                wanted.setdefault(found[0], []).append(found[1])
        # all nodes at once, each within NODE_TIMEOUT: one that does not answer (gone, not
        # yet noticed) leaves out its own parameters only
        answers = await asyncio.gather(*(self.node.get(node, node_names)
                                         for node, node_names in wanted.items()),
                                       return_exceptions=True)
        parameters = []
        for node, values in zip(wanted, answers):
            if isinstance(values, (asyncio.TimeoutError, ConnectionError)):
                continue
            if isinstance(values, BaseException):
                raise values
            parameters += [self._parameter(node, name, value) for name, value in values.items()]
        return parameters

    async def set_parameters(self, requested):
        """Set [(full name, value)] through each node's services; the values the nodes then
        hold (those it accepted, else what it has, asked of it); a status message for each
        refusal, with the reason."""
        by_node, refused, names, accepted = {}, [], [], []
        for full_name, value in requested:
            found = self._short(full_name)
            if found is None:
                refused.append(f'{full_name}: no loop node answers for it')
                continue
            node, name = found
            names.append(full_name)
            info = self.node.catalogue[node].get(name)
            if info is None:
                refused.append(f'{full_name}: {node} declares no parameter {name!r}')
            elif info['read_only']:
                refused.append(f'{full_name}: read-only (a change needs a restart)')
            else:
                try:
                    by_node.setdefault(node, {})[name] = model.typed_value(
                        full_name, info['type'], value)
                except ValueError as exc:
                    refused.append(str(exc))
        for node, values in by_node.items():
            result = await self.node.set(model.Request(0, node, values, False))
            if result['ok']:
                accepted += [(node, name, value) for name, value in values.items()]
            else:
                refused.append(f'{self.full[node]}: {result["reason"]}')
        for reason in refused:
            self._status(f'parameter not set: {reason}')
        done = {fm.parameter_name(self.full[node], name) for node, name, _ in accepted}
        asked = [name for name in names if name not in done]
        return [self._parameter(*entry) for entry in accepted] + (
            await self.get_parameters(asked) if asked else [])

    def publish_changes(self, messages):
        """Tell subscribed clients the values a drain of the node reports changed."""
        parameters = []
        for message in messages:
            node = message.get('node')
            if message['type'] == 'changed' and node in self.node.catalogue:
                parameters += [self._parameter(node, name, value)
                               for name, value in message['values'].items()
                               if name in self.node.catalogue[node]]
            elif message['type'] == 'parameters' and message['available']:
                parameters += [self._parameter(node, info['name'], info['value'])
                               for info in message['parameters']]
        if parameters and self.server is not None:
            self.server.publish_parameter_values(parameters)

    # --- services ---------------------------------------------------------------------------
    def services(self):
        """Each loop node's ``change_state`` as the SDK's Service."""
        request, response = fm.service_definitions(
            CHANGE_STATE, ChangeState.Request.get_fields_and_field_types(),
            ChangeState.Response.get_fields_and_field_types())

        def half(name, text):
            return foxglove.MessageSchema(encoding=fm.MESSAGE_ENCODING, schema=foxglove.Schema(
                name=name, encoding=fm.SCHEMA_ENCODING, data=text.encode()))

        schema = foxglove.ServiceSchema(
            CHANGE_STATE, request=half(f'{CHANGE_STATE}_Request', request),
            response=half(f'{CHANGE_STATE}_Response', response))
        return [foxglove.Service(f'{full}/change_state', schema=schema,
                                 handler=lambda call, node=node: self.change_state(node, call))
                for node, full in self.full.items()]

    def change_state(self, node, call):
        """Ask ``node`` for the transition a client's CDR ChangeState request names, if one
        of :data:`ALLOWED` (by label or id), through the node's own service
        (DashboardNode.change_state); the CDR response.  An exception is the SDK's failure
        answer, with its text."""
        try:
            request = deserialize_message(bytes(call.payload), ChangeState.Request)
        except Exception:        # rclpy raises a bare RuntimeError on bad CDR
            raise ValueError(f'not a CDR {CHANGE_STATE} request') from None
        label = request.transition.label or TRANSITION_LABELS.get(request.transition.id, '')
        if label not in ALLOWED:
            raise ValueError(f'{label or request.transition.id!r} is not served here: only '
                             f'{" and ".join(ALLOWED)} (the lifecycle switch)')
        future = asyncio.run_coroutine_threadsafe(self.node.change_state(node, label),
                                                  self.loop)
        try:
            success = future.result(CALL_TIMEOUT)
        except TimeoutError:
            future.cancel()
            raise RuntimeError(f'{self.full[node]} did not answer') from None
        except ConnectionError as exc:
            raise RuntimeError(str(exc)) from None
        return serialize_message(ChangeState.Response(success=success))


def build_parser():
    parser = server_parser('foxglove', 'Serve the live NFTSMC loop to the Foxglove app over '
                           'the Foxglove WebSocket protocol (docs/foxglove.md).', 8765)
    parser.add_argument('--all-topics', action='store_true',
                        help=f'bridge `{interface.COMMAND}` too (default: not; the '
                        'controller publishes it only while something reads it, and '
                        '`controller_state` carries the same u)')
    return parser


def main(argv=None):
    return serve_main(build_parser(), _serve, argv)


async def _serve(args, argv):
    loop = asyncio.get_running_loop()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = DashboardNode(loop, page=False, name='nftsmc_foxglove', call_timeout=NODE_TIMEOUT)
    spinner = Spinner(node)
    context = foxglove.Context()
    bridge = FoxgloveBridge(node, loop, context,
                            skip=() if args.all_topics else (interface.COMMAND,))
    try:
        try:
            bridge.server = foxglove.start_server(
                name='nftsmc', host=args.host, port=args.port, context=context,
                capabilities=[Capability.Parameters, Capability.Services],
                supported_encodings=[fm.MESSAGE_ENCODING], server_listener=bridge,
                services=bridge.services())
        except RuntimeError as exc:
            reason = str(exc).removeprefix('FoxgloveError: ')
            print(f'foxglove: error: cannot listen on {args.host}:{args.port}: {reason}',
                  file=sys.stderr)
            return 2
        if not model.is_loopback(args.host):
            print(f'foxglove: listening on {args.host}, not loopback: any host that reaches '
                  'this one can read the loop and set its gains', file=sys.stderr, flush=True)
        host = f'[{args.host}]' if ':' in args.host else args.host
        print(f'foxglove: ws://{host}:{bridge.server.port}\n'
              f'foxglove: its layout, for Import layout in the app: {LAYOUT}', flush=True)
        stop = asyncio.Event()
        for number in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(number, stop.set)
        logger = node.get_logger()
        tasks = [asyncio.ensure_future(node.watch()),
                 asyncio.ensure_future(_every(WATCH_PERIOD, bridge.topics.watch, logger)),
                 asyncio.ensure_future(_every(1 / TAKE_RATE, bridge.push, logger))]
        await stop.wait()
        for task in tasks:
            task.cancel()
        return 0
    finally:
        if bridge.server is not None:
            bridge.server.stop()
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()


async def _every(period, work, logger):
    """``work()`` every ``period`` s, on the loop's clock (a late turn does not add up).
    An error is logged, once for each kind, and the next turn comes as due: one bad
    message or graph query must not end what the bridge serves."""
    loop = asyncio.get_running_loop()
    due = loop.time()
    told = set()
    while True:
        try:
            work()
        except Exception as exc:
            if repr(exc) not in told:
                told.add(repr(exc))
                logger.error(f'{getattr(work, "__name__", work)} failed: {exc!r}')
        due = max(due + period, loop.time())
        await asyncio.sleep(due - loop.time())


if __name__ == '__main__':
    sys.exit(main())
