"""A node's parameters through its parameter services, as ``ros2 param set`` reaches them:
SafeParameterService answers every set request, with a reason for each refusal, where
rclpy's own service lets a malformed one end the node."""
import time

import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from nftsmc_ros.parameters import LiveParameters, SafeParameterService

from integration.harness import new_domain

GUARD = 30.0         # s of wall time an answer may take on a loaded host
NO_SUCH_TYPE = 200   # a ParameterValue type code rcl_interfaces does not define


class Ros:
    """A context of its own with a node of the plant's parameters and a tester node."""

    def __init__(self, context):
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.tester = rclpy.create_node('parameter_tester', context=context)
        self.executor.add_node(self.tester)

    def plant_like(self, name='plant_parameters', safe=True):
        node = Node(name, context=self.context, start_parameter_services=not safe)
        node.params = LiveParameters(node, 'plant')
        if safe:
            node.parameter_service = SafeParameterService(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, condition, what):
        deadline = time.monotonic() + GUARD
        while not condition():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, node, kind, parameters):
        """The response of ``node``'s set_parameters[_atomically] service to ``parameters``
        (rcl_interfaces Parameter messages)."""
        suffix = 'set_parameters' if kind is SetParameters else 'set_parameters_atomically'
        client = self.tester.create_client(kind, f'/{node.get_name()}/{suffix}')
        self.spin_until(client.service_is_ready, f'/{node.get_name()}/{suffix}')
        future = client.call_async(kind.Request(parameters=parameters))
        self.spin_until(future.done, 'the answer')
        self.tester.destroy_client(client)
        return future.result()


@pytest.fixture
def ros(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')      # this process only
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=new_domain())
    ros = Ros(context)
    yield ros
    ros.executor.shutdown()
    rclpy.try_shutdown(context=context)


def double(name, value):
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=value))


def malformed(name):
    return ParameterMsg(name=name, value=ParameterValue(type=NO_SUCH_TYPE))


def test_the_parameter_client_sets_a_valid_value_and_hears_why_others_are_refused(ros):
    node = ros.plant_like()
    client = AsyncParameterClient(ros.tester, node.get_name())
    ros.spin_until(client.services_are_ready, 'the parameter services')
    future = client.set_parameters([Parameter('u_limit', value=50.0),
                                    Parameter('u_limit', value=-1.0),
                                    Parameter('u_limit', value='large'),
                                    Parameter('no_such', value=1.0),
                                    Parameter('rate_hz', value=10.0)])
    ros.spin_until(future.done, 'the answer')
    accepted, negative, text, undeclared, read_only = future.result().results
    assert accepted.successful and node.params.values['u_limit'] == 50.0
    for refused in (negative, text, undeclared, read_only):
        assert not refused.successful and refused.reason
    assert "'no_such'" in undeclared.reason
    assert node.params.values['rate_hz'] == 1000.0


def test_a_malformed_value_is_refused_with_its_reason_and_the_rest_is_still_set(ros):
    node = ros.plant_like()
    results = ros.call(node, SetParameters, [malformed('u_limit'), double('u_limit', 40.0)]
                       ).results
    assert not results[0].successful and 'malformed value' in results[0].reason
    assert results[1].successful and node.params.values['u_limit'] == 40.0


def test_an_atomic_request_with_one_malformed_value_changes_nothing(ros):
    node = ros.plant_like()
    result = ros.call(node, SetParametersAtomically,
                      [double('u_limit', 40.0), malformed('substeps')]).result
    assert not result.successful and "'substeps'" in result.reason
    assert node.params.values['u_limit'] == 100.0
    result = ros.call(node, SetParametersAtomically,
                      [double('u_limit', 40.0), double('no_such', 1.0)]).result
    assert not result.successful and result.reason == "undeclared parameter(s): 'no_such'"
    assert ros.call(node, SetParametersAtomically, [double('u_limit', 40.0)]).result.successful
    assert node.params.values['u_limit'] == 40.0


def test_rclpys_own_service_lets_a_malformed_value_escape_into_the_executor(ros):
    # why SafeParameterService exists: if this starts failing, rclpy answers such a request
    # itself and the adapter can go
    node = ros.plant_like('stock_parameters', safe=False)
    client = ros.tester.create_client(SetParameters, f'/{node.get_name()}/set_parameters')
    ros.spin_until(client.service_is_ready, 'the stock service')
    client.call_async(SetParameters.Request(parameters=[malformed('u_limit')]))
    with pytest.raises(ValueError, match=f'{NO_SUCH_TYPE} is not a valid Parameter.Type'):
        ros.spin_until(lambda: False, 'the exception')
