"""The Foxglove bridge's logic (nftsmc_dashboard.foxglove_bridge) on stand-ins of its node,
graph and server: what a client's get, set and subscribe turn into, called from a thread as
the SDK calls them, with the backend on an asyncio loop of its own.  The real node, server
and client are in tests/foxglove_bridge/test_client.py."""
import asyncio
import threading
from types import SimpleNamespace

import foxglove
import pytest
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from nftsmc_dashboard import model
from nftsmc_dashboard.foxglove_bridge import FoxgloveBridge, TopicChannels


class FakeNode:
    """The DashboardNode backend the bridge uses: a controller whose eta must lie in
    [0.5, 1.0] (refused beyond, with a reason of its own), and an observer."""

    def __init__(self):
        self.values = {'controller': {'kappa': 1.0, 'eta': 0.6, 'law': 'nftsmc'},
                       'observer': {'k': 2.0, 'p0': 3}}
        types = {'kappa': 3, 'eta': 3, 'law': 4, 'k': 3, 'p0': 2}
        self.catalogue = {node: {name: model.parameter_info(name, types[name], value)
                                 for name, value in values.items()}
                          for node, values in self.values.items()}
        self.full_names = {'/controller': 'controller', '/observer': 'observer',
                           '/plant': 'plant'}
        self.sets = []
        self.sampler = None

    def get_namespace(self):
        return '/'

    async def get(self, node, names):
        return {name: self.values[node][name] for name in names if name in self.values[node]}

    async def set(self, request):
        self.sets.append((request.node, dict(request.values)))
        eta = request.values.get('eta')
        if eta is not None and not 0.5 <= eta <= 1.0:
            return model.result_message(request.id, request.node, list(request.values), False,
                                        f'eta out of range [0.5, 1.0]: {eta}')
        self.values[request.node].update(request.values)
        return model.result_message(request.id, request.node, list(request.values), True)


class FakeServer:
    def __init__(self):
        self.statuses, self.published = [], []

    def publish_status(self, message, level, id=None):
        self.statuses.append((message, level))

    def publish_parameter_values(self, parameters):
        self.published.append({p.name: p.get_value() for p in parameters})


@pytest.fixture
def bridge():
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    node = FakeNode()
    bridge = FoxgloveBridge(node, loop, foxglove.Context())
    bridge.server = FakeServer()
    yield bridge
    loop.call_soon_threadsafe(loop.stop)
    thread.join(5.0)
    loop.close()


def values_of(parameters):
    return {p.name: (p.get_value(), p.type) for p in parameters}


CLIENT = SimpleNamespace(id=1)


def test_get_of_named_parameters_answers_those_the_nodes_declare_as_doubles_typed(bridge):
    got = values_of(bridge.on_get_parameters(CLIENT, ['/controller.kappa', '/observer.p0',
                                                      '/controller.nothing', 'garbage']))
    assert got == {'/controller.kappa': (1.0, foxglove.ParameterType.Float64),
                   '/observer.p0': (3, None)}


def test_an_empty_get_answers_every_parameter_of_every_node(bridge):
    got = values_of(bridge.on_get_parameters(CLIENT, []))
    assert set(got) == {'/controller.kappa', '/controller.eta', '/controller.law',
                        '/observer.k', '/observer.p0'}


def test_an_accepted_set_reaches_the_node_typed_and_answers_its_new_value(bridge):
    answer = bridge.on_set_parameters(CLIENT, [foxglove.Parameter('/controller.kappa',
                                                                  value=2)])
    assert bridge.node.sets == [('controller', {'kappa': 2.0})]
    assert isinstance(bridge.node.sets[0][1]['kappa'], float)      # JSON's 2 is 2.0
    assert values_of(answer) == {'/controller.kappa': (2.0, foxglove.ParameterType.Float64)}
    assert bridge.server.statuses == []


def test_a_refused_set_answers_the_nodes_value_and_a_status_with_its_reason(bridge):
    answer = bridge.on_set_parameters(CLIENT, [foxglove.Parameter('/controller.eta',
                                                                  value=1.2)])
    assert values_of(answer) == {'/controller.eta': (0.6, foxglove.ParameterType.Float64)}
    assert bridge.node.values['controller']['eta'] == 0.6
    [(message, level)] = bridge.server.statuses
    assert message == 'parameter not set: /controller: eta out of range [0.5, 1.0]: 1.2'
    assert level == foxglove.StatusLevel.Error


def test_a_value_of_the_wrong_type_never_reaches_the_node(bridge):
    answer = bridge.on_set_parameters(CLIENT, [foxglove.Parameter('/controller.kappa',
                                                                  value='abc')])
    assert bridge.node.sets == []
    assert values_of(answer) == {'/controller.kappa': (1.0, foxglove.ParameterType.Float64)}
    [(message, _)] = bridge.server.statuses
    assert "must be a number, got 'abc'" in message


def test_a_parameter_no_loop_node_declares_is_refused_by_name(bridge):
    answer = bridge.on_set_parameters(CLIENT, [foxglove.Parameter('/controller.nothing',
                                                                  value=1.0),
                                               foxglove.Parameter('/recorder.x', value=1.0)])
    assert answer == [] and bridge.node.sets == []
    assert [m for m, _ in bridge.server.statuses] == [
        "parameter not set: /controller.nothing: controller declares no parameter 'nothing'",
        'parameter not set: /recorder.x: no loop node answers for it']


def test_one_set_of_two_nodes_sets_each_through_its_own_node(bridge):
    answer = bridge.on_set_parameters(CLIENT, [
        foxglove.Parameter('/controller.kappa', value=1.5),
        foxglove.Parameter('/observer.k', value=3.0)])
    assert sorted(bridge.node.sets) == [('controller', {'kappa': 1.5}), ('observer', {'k': 3.0})]
    assert {name: value for name, (value, _) in values_of(answer).items()} == {
        '/controller.kappa': 1.5, '/observer.k': 3.0}


def test_changes_made_elsewhere_go_to_subscribed_clients_under_their_full_names(bridge):
    bridge.publish_changes([model.changed_message('controller', {'kappa': 3, 'unknown': 1}),
                            {'type': 'samples', 'rows': []}])
    assert bridge.server.published == [{'/controller.kappa': 3.0}]
    bridge.publish_changes([model.parameters_message(
        'observer', bridge.node.catalogue['observer'].values())])
    assert bridge.server.published[-1] == {'/observer.k': 2.0, '/observer.p0': 3}


# --- topics ---------------------------------------------------------------------------------
class FakeGraph:
    def __init__(self, topics):
        self.topics = topics         # name -> (types, [durability of each writer])

    def get_topic_names_and_types(self):
        return [(name, types) for name, (types, _) in self.topics.items()]

    def get_publishers_info_by_topic(self, topic):
        return [SimpleNamespace(qos_profile=SimpleNamespace(durability=d))
                for d in self.topics[topic][1]]


class FakeHandle:
    def __init__(self, messages):
        self.messages = messages

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def take_message(self, msg_type, raw):
        return self.messages.pop(0) if self.messages else None


class FakeSampler:
    def __init__(self):
        self.made, self.destroyed = [], []

    def create_subscription(self, msg_class, topic, callback, profile, raw=False):
        subscription = SimpleNamespace(topic=topic, msg_type=msg_class, profile=profile,
                                       raw=raw, handle=FakeHandle([]))
        self.made.append(subscription)
        return subscription

    def destroy_subscription(self, subscription):
        self.destroyed.append(subscription)


VOLATILE, LATCHED = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL


def test_topics_with_a_writer_and_a_known_type_become_channels_read_only_while_subscribed(
        tmp_path):
    """(but a skipped one: ``command``, in any namespace)"""
    graph = FakeGraph({'/state': (['geometry_msgs/msg/Vector3Stamped'], [VOLATILE]),
                       '/config': (['std_msgs/msg/String'], [LATCHED, LATCHED]),
                       '/no_writer': (['std_msgs/msg/String'], []),
                       '/unknown': (['no_such_msgs/msg/Thing'], [VOLATILE]),
                       '/two_types': (['std_msgs/msg/String', 'std_msgs/msg/Float64'],
                                      [VOLATILE]),
                       '/rig1/command': (['std_msgs/msg/Float64'], [VOLATILE])})
    sampler, context = FakeSampler(), foxglove.Context()
    topics = TopicChannels(graph, sampler, context, skip=('command',))
    topics.watch()
    by_topic = {b.topic: (i, b) for i, b in topics.by_id.items()}
    assert set(by_topic) == {'/state', '/config'}
    state_id, state = by_topic['/state']
    assert state.channel.message_encoding == 'cdr'
    schema = state.channel.schema()
    assert (schema.name, schema.encoding) == ('geometry_msgs/msg/Vector3Stamped', 'ros2msg')
    assert b'MSG: std_msgs/Header' in schema.data
    # best effort where a writer does not latch; reliable, transient-local where all do
    assert state.profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert by_topic['/config'][1].profile.durability == LATCHED
    assert by_topic['/config'][1].profile.reliability == ReliabilityPolicy.RELIABLE
    assert sampler.made == []                         # nobody subscribed: no reader
    # a topic that gets its writer later is advertised then; the known ones stay as they are
    graph.topics['/no_writer'] = (['std_msgs/msg/String'], [VOLATILE])
    topics.watch()
    assert {b.topic for b in topics.by_id.values()} == {'/state', '/config', '/no_writer'}
    assert by_topic['/state'][0] in topics.by_id

    topics.subscribe(1, state_id)
    topics.subscribe(2, state_id)
    (reader,) = sampler.made
    assert (reader.topic, reader.raw) == ('/state', True)
    # what the reader holds goes to the channel, stamped with its receive time
    path = tmp_path / 'seen.mcap'
    writer = foxglove.open_mcap(path, context=context)
    reader.handle.messages[:] = [(b'\x00\x01\x00\x00one', {'received_timestamp': 10}),
                                 (b'\x00\x01\x00\x00two', {'received_timestamp': 20})]
    assert topics.take() == 2
    writer.close()
    with open(path, 'rb') as stream:
        seen = [(channel.topic, message.log_time, message.data) for _, channel, message
                in make_reader(stream).iter_messages()]
    assert seen == [('/state', 10, b'\x00\x01\x00\x00one'), ('/state', 20, b'\x00\x01\x00\x00two')]
    topics.unsubscribe(1, state_id)
    assert sampler.destroyed == []                    # client 2 still reads it
    topics.unsubscribe(2, state_id)
    assert sampler.destroyed == [reader]
    assert topics.take() == 0


def test_a_second_client_of_a_latched_topic_gets_a_new_reader_so_it_gets_the_last_messages():
    graph = FakeGraph({'/config': (['std_msgs/msg/String'], [LATCHED]),
                       '/state': (['geometry_msgs/msg/Vector3Stamped'], [VOLATILE])})
    sampler = FakeSampler()
    topics = TopicChannels(graph, sampler, foxglove.Context())
    topics.watch()
    ids = {b.topic: i for i, b in topics.by_id.items()}
    topics.subscribe(1, ids['/config'])
    topics.subscribe(2, ids['/config'])
    first, second = sampler.made
    assert sampler.destroyed == [first] and topics.by_id[ids['/config']].subscription is second
    topics.subscribe(2, ids['/config'])                  # the same client again: no new reader
    topics.subscribe(1, ids['/state'])
    topics.subscribe(2, ids['/state'])                   # not latched: one reader for both
    assert len(sampler.made) == 3 and sampler.destroyed == [first]


def change_state_call(transition_id=0, label=''):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from rclpy.serialization import serialize_message
    request = ChangeState.Request(transition=Transition(id=transition_id, label=label))
    return SimpleNamespace(payload=serialize_message(request))


@pytest.mark.parametrize('transition_id, label', [(0, 'shutdown'), (0, 'cleanup'), (2, ''),
                                                  (7, ''), (0, 'destroy')])
def test_only_the_lifecycle_switch_is_forwarded(bridge, transition_id, label):
    with pytest.raises(ValueError, match='only activate and deactivate'):
        bridge.change_state('controller', change_state_call(transition_id, label))


def test_a_change_state_of_bad_bytes_is_a_failure_naming_the_type(bridge):
    with pytest.raises(ValueError, match='not a CDR lifecycle_msgs/srv/ChangeState request'):
        bridge.change_state('controller', SimpleNamespace(payload=b'\x00\x01\x00\x00\xff'))


def test_a_bug_in_a_request_becomes_a_status_not_an_exception_in_the_sdks_thread(bridge):
    async def broken(names):
        raise KeyError('boom')
    bridge.get_parameters = broken
    assert bridge.on_get_parameters(CLIENT, ['/controller.kappa']) == []
    [(message, level)] = bridge.server.statuses
    assert 'boom' in message and level == foxglove.StatusLevel.Error


def test_a_node_that_does_not_answer_leaves_out_its_own_parameters_only(bridge):
    answered = FakeNode.get

    async def observer_gone(node, names):
        if node == 'observer':
            raise asyncio.TimeoutError()
        return await answered(bridge.node, node, names)
    bridge.node.get = observer_gone
    got = values_of(bridge.on_get_parameters(CLIENT, []))
    assert set(got) == {'/controller.kappa', '/controller.eta', '/controller.law'}
