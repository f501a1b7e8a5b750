"""The Foxglove bridge against a real client and the real node processes: the foxglove
executable in a realtime loop's domain, and ``@foxglove/ws-protocol``'s FoxgloveClient under
Node.js (tests/foxglove_bridge/client/probe.mjs, installed from its lockfile by
scripts/test.sh) decoding with ``@foxglove/rosmsg2-serialization`` from the schemas the
bridge advertises, as the Foxglove app does.  This process reads back through the nodes'
own services.  Every wait is on a condition with a deadline; nothing judges speed."""
import math
import time

import pytest
from geometry_msgs.msg import Vector3Stamped

from benchmarks.foxglove import Probe
from nftsmc_bringup.api.lifecycle import LifecycleTool
from nftsmc_bringup.api.processes import stop_processes
from nftsmc_ros import interface, qos

from integration.harness import Loop, wait_for

pytestmark = pytest.mark.integration

WAIT = 20.0            # s: the longest any condition may take on a loaded host
LOOP_TOPICS = {        # what the Foxglove app must find, under the types' ROS 2 names
    '/state': 'geometry_msgs/msg/Vector3Stamped',
    '/disturbance': 'geometry_msgs/msg/Vector3Stamped',
    '/estimate': 'geometry_msgs/msg/TwistStamped',
    '/controller_state': 'geometry_msgs/msg/TwistStamped',
    '/plant_status': 'std_msgs/msg/String',
    '/config': 'std_msgs/msg/String',
    '/lifecycle': 'std_msgs/msg/String',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}


@pytest.fixture(scope='module')
def setup(tmp_path_factory):
    """One realtime loop, the bridge (started first, as `nftsmc run --foxglove` does) and
    one connected client, for the tests of this module."""
    loop = Loop(tmp_path_factory.mktemp('foxglove'))
    bridge = probe = None
    try:
        bridge = loop.nodes.start('foxglove', args=['--port', '0'])
        url = loop.nodes.wait_for_line('foxglove', r'foxglove: (ws://\S+)', WAIT).group(1)
        assert url.startswith('ws://127.0.0.1:')              # loopback unless asked
        probe = Probe(url)
        probe.wait(lambda e: e['event'] == 'serverInfo', what='the server info')
        loop.start_loop()
        yield loop, probe
    finally:
        if probe is not None:
            probe.close()
        if bridge is not None:
            stop_processes([bridge], 5.0)
        loop.close()


def advertised(probe, topic):
    return probe.wait(lambda e: e['event'] == 'advertise' and e['topic'] == topic,
                      WAIT, f'the channel {topic}')


def answer(probe, request_id):
    return probe.wait(lambda e: e['event'] == 'parameterValues' and e.get('id') == request_id,
                      WAIT, f'the answer {request_id}')



def test_the_server_speaks_the_sdk_protocol_with_parameters_and_services(setup):
    _, probe = setup
    info = probe.wait(lambda e: e['event'] == 'serverInfo')
    assert {'parameters', 'parametersSubscribe', 'services'} <= set(info['capabilities'])
    assert info['supportedEncodings'] == ['cdr']
    assert probe.wait(lambda e: e['event'] == 'open')['protocol'] == 'foxglove.sdk.v1'


def test_every_loop_topic_is_a_channel_as_foxglove_bridge_makes_it(setup):
    _, probe = setup
    for topic, type_name in LOOP_TOPICS.items():
        channel = advertised(probe, topic)
        assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == \
            ('cdr', 'ros2msg', type_name), topic
        assert channel['schemaProblem'] is None, topic      # @foxglove/rosmsg parsed it


def test_state_decodes_with_the_advertised_schema_to_what_ros_readers_get(setup):
    loop, probe = setup
    seen = {}                 # stamp -> (x1, x2, x3) as an rclpy reader of /state gets it
    reader = loop.monitor.create_subscription(
        Vector3Stamped, '/state', lambda m: seen.setdefault(
            interface.stamp_ns(m), (m.vector.x, m.vector.y, m.vector.z)),
        qos.loop_qos('realtime'))
    try:
        probe.send('subscribe', topics=['/state', '/config'], show=50)
        messages = []

        def state_messages():
            messages[:] = [e for e in probe.seen if e['event'] == 'message'
                           and e['topic'] == '/state']
            return len(messages) == 50
        probe.wait(lambda e: state_messages(), WAIT, '50 decoded states')
        both = 0
        for event in messages:
            message = event['message']
            assert message['header']['frame_id'] == interface.FRAME_ID
            stamp = message['header']['stamp']
            values = tuple(message['vector'][k] for k in 'xyz')
            assert all(math.isfinite(v) for v in values)
            key = stamp['sec'] * 1_000_000_000 + stamp['nanosec']
            if key in seen:
                both += 1
                assert values == seen[key]          # the raw bytes, passed as they were
        assert both > 0, 'no state that both the client and a ROS reader got'
        # latched: each node's last config, though the client came after it was sent
        config = probe.wait(lambda e: e['event'] == 'message' and e['topic'] == '/config',
                            WAIT, 'a config message')
        assert 'parameters' in config['message']['data']
    finally:
        loop.monitor.destroy_subscription(reader)


def test_kappa_is_got_and_set_through_the_node_under_foxglove_bridges_name(setup):
    loop, probe = setup
    wait_for(lambda: loop.get_parameters('controller', ['kappa'])['kappa'] is not None, WAIT,
             'the controller')
    before = loop.get_parameters('controller', ['kappa'])['kappa']
    # (the bridge may not have described the node yet: ask again until it answers)
    deadline = time.monotonic() + WAIT
    while True:
        probe.send('get', names=['/controller.kappa'], id='get-1')
        got = answer(probe, 'get-1')['parameters']
        if got or time.monotonic() > deadline:
            break
        probe.take(lambda e: e.get('id') == 'get-1')
    assert got == [{'name': '/controller.kappa', 'type': 'float64', 'value': before}]
    new = 1.25 if before != 1.25 else 1.5
    probe.send('set', parameters=[{'name': '/controller.kappa', 'value': new,
                                   'type': 'float64'}], id='set-1')
    assert answer(probe, 'set-1')['parameters'] == [
        {'name': '/controller.kappa', 'type': 'float64', 'value': new}]
    assert loop.get_parameters('controller', ['kappa'])['kappa'] == new


def test_a_refused_eta_leaves_the_node_as_it_was_and_says_the_nodes_reason(setup):
    loop, probe = setup
    wait_for(lambda: loop.get_parameters('controller', ['eta'])['eta'] is not None, WAIT,
             'the controller')
    before = loop.get_parameters('controller', ['eta'])['eta']
    probe.send('set', parameters=[{'name': '/controller.eta', 'value': 1.2,
                                   'type': 'float64'}], id='set-eta')
    got = answer(probe, 'set-eta')['parameters']
    assert got == [{'name': '/controller.eta', 'type': 'float64', 'value': before}]
    status = probe.wait(lambda e: e['event'] == 'status' and e['message'].startswith(
        'parameter not set: /controller: '), WAIT, "the node's reason")
    assert 'eta' in status['message'] and '1.2' in status['message']    # the node's words
    assert status['level'] == 2                                         # an error
    assert loop.get_parameters('controller', ['eta'])['eta'] == before


def test_a_change_made_elsewhere_reaches_a_subscribed_client(setup):
    loop, probe = setup
    probe.send('subscribeParameters', names=['/observer.beta'])
    probe.send('get', names=['/observer.beta'], id='subscribed')   # answered after the
    answer(probe, 'subscribed')                                    # subscription: in order
    before = loop.get_parameters('observer', ['beta'])['beta']
    new = 1.5 if before != 1.5 else 1.25
    assert loop.set_parameters('observer', {'beta': new})[0]
    update = probe.wait(lambda e: e['event'] == 'parameterValues' and e.get('id') is None
                        and {'name': '/observer.beta', 'type': 'float64', 'value': new}
                        in e['parameters'], WAIT, 'the update of /observer.beta')
    assert update


def test_the_controllers_lifecycle_switches_through_its_service(setup):
    loop, probe = setup
    probe.wait(lambda e: e['event'] == 'advertiseService'
               and e['name'] == '/controller/change_state', WAIT, 'the service')
    lifecycle = LifecycleTool('/controller', 10.0, context=loop.context)
    try:
        wait_for(lambda: lifecycle.state() == 'active', WAIT, 'the controller active')
        for call_id, (transition, state) in enumerate((('deactivate', 'inactive'),
                                                       ('activate', 'active')), 1):
            probe.send('call', service='/controller/change_state', callId=call_id,
                       request={'transition': {'id': 0, 'label': transition}})
            response = probe.wait(lambda e: e['event'] == 'serviceCallResponse'
                                  and e['callId'] == call_id, WAIT, f'the {transition}')
            assert response['response'] == {'success': True}
            assert lifecycle.state() == state
        # the switch only: a shutdown is the SDK's failure answer, and the node stays
        probe.send('call', service='/controller/change_state', callId=3,
                   request={'transition': {'id': 0, 'label': 'shutdown'}})
        failure = probe.wait(lambda e: e['event'] == 'serviceCallFailure' and e['callId'] == 3,
                             WAIT, 'the refused shutdown')
        assert 'only activate and deactivate' in failure['message']
        assert lifecycle.state() == 'active'
    finally:
        lifecycle.close()


def test_bad_input_gets_an_error_status_and_neither_bridge_nor_loop_stops(setup):
    loop, probe = setup
    probe.wait(lambda e: e['event'] == 'advertiseService', WAIT, 'the services')
    errors = lambda: [e['message'] for e in probe.seen if e['event'] == 'status'  # noqa: E731
                      and e['level'] == 2]
    for op, fields in (('rawText', {'text': '{not json'}),
                       ('rawText', {'text': '{"op": "subscribe", "subscriptions": '
                                            '[{"id": 99, "channelId": 123456}]}'}),
                       ('rawBinary', {'hex': '02ffffff00deadbeef'})):
        count = len(errors())
        probe.send(op, **fields)
        probe.wait(lambda e: len(errors()) > count, WAIT, f'the error status of {op}')
    assert any('123456' in message for message in errors())          # names the channel
    probe.send('callRaw', service='/controller/change_state', callId=99, hex='00010000ff')
    failure = probe.wait(lambda e: e['event'] == 'serviceCallFailure' and e['callId'] == 99,
                         WAIT, 'the failed call')
    assert 'not a CDR lifecycle_msgs/srv/ChangeState request' in failure['message']
    # a wrong type is a status of its own, and the node never sees it
    probe.send('set', parameters=[{'name': '/controller.kappa', 'value': 'fast'}],
               id='set-bad')
    answer(probe, 'set-bad')
    assert any("/controller.kappa must be a number, got 'fast'" in e['message']
               for e in probe.seen if e['event'] == 'status')
    # still serving: a get answers, the loop runs on
    probe.send('get', names=['/controller.kappa'], id='after')
    assert answer(probe, 'after')['parameters']
    assert not loop.nodes.ended()


def test_a_topic_that_appears_later_is_advertised_when_it_appears(setup):
    loop, probe = setup
    publisher = loop.monitor.create_publisher(Vector3Stamped, '/second_loop/state', 10)
    try:
        channel = advertised(probe, '/second_loop/state')
        assert channel['schemaName'] == 'geometry_msgs/msg/Vector3Stamped'
    finally:
        loop.monitor.destroy_publisher(publisher)
