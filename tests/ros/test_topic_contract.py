"""The topic contract (nftsmc_ros.topics.TOPICS, the source of docs/nodes.md's tables) held to
the nodes as they are built: every publisher and subscription a loop node makes, in each of
its configurations, is one TOPICS names for it, and every writer and reader TOPICS names is
made in one of them."""
import pytest

from nftsmc_ros import interface
from nftsmc_ros.diagnostics import TOPIC as DIAGNOSTICS
from nftsmc_ros.topics import LOOP_NODES, TOPICS

# the configurations that change what a node makes (conditional entries of TOPICS)
CONFIGURATIONS = [dict(mode='realtime'), dict(mode='realtime', command_source='bare'),
                  dict(mode='realtime', command_source='bare', timing_stats=True),
                  dict(mode='lockstep')]
# rclpy's and rcl's own, not the contract's
INFRASTRUCTURE = ('/parameter_events', '/rosout')


def absolute(name):
    return name if name.startswith('/') else '/' + name


def contract():
    """{(node, role, topic)} of TOPICS, role 'writes' or 'reads'."""
    entries = set()
    for topic in TOPICS:
        for role, nodes in (('writes', topic.writers), ('reads', topic.readers)):
            for node, _ in nodes:
                name = topic.name.replace('<node>', f'/{node}')
                entries.add((node, role, absolute(name)))
    return entries


def made(loop):
    """{(node, role, topic)} of what the loop's nodes made, as the graph shows them (rcl's
    lifecycle makes ``transition_event`` itself, not through rclpy)."""
    entries = set()
    for kind, node in loop.nodes.items():
        name, namespace = node.get_name(), node.get_namespace()
        for role, endpoints in (
                ('writes', node.get_publisher_names_and_types_by_node(name, namespace)),
                ('reads', node.get_subscriber_names_and_types_by_node(name, namespace))):
            entries |= {(kind, role, topic) for topic, _ in endpoints
                        if topic not in INFRASTRUCTURE}
    return entries


def test_the_contract_names_the_loop_topics():
    names = {absolute(t.name) for t in TOPICS}
    assert {absolute(getattr(interface, n)) for n in ('STATE', 'ESTIMATE', 'CONTROLLER_STATE',
                                                      'COMMAND', 'DISTURBANCE')} <= names
    assert absolute(DIAGNOSTICS) in names


@pytest.mark.parametrize('changes', CONFIGURATIONS, ids=lambda c: '-'.join(map(str, c.values())))
def test_every_endpoint_a_node_makes_is_in_the_contract(make_loop, changes):
    loop = make_loop(**changes)
    assert set(loop.nodes) == set(LOOP_NODES)
    assert made(loop) - contract() == set()


def test_every_endpoint_of_the_contract_is_made_in_some_configuration(make_loop):
    seen = set()
    for changes in CONFIGURATIONS:
        seen |= made(make_loop(**changes))
    assert contract() - seen == set()
