"""Parameter fuzz against running nodes: thousands of random set requests (wrong types,
out of range, unknown names, malformed messages, bursts).  No crash, a reason for every
rejection, nothing invalid accepted, and the loop keeps its rate."""
import math
import time

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.parameter import parameter_value_to_python

from nftsmc_core import params as schema
from nftsmc_ros import interface as io

from .harness import RATE_HZ, samples_in, wait_for

pytestmark = pytest.mark.integration

REQUESTS = 2000
# requests in flight at once: at most the depth (10) of a ROS service's request queue;
# more in flight than that and the middleware itself drops requests, unanswered
BURST = 8
PAUSE = 0.05          # s between bursts (about 100 requests/s)


def random_value(rng):
    """A ParameterValue of a random type (sometimes an invalid type code) and content."""
    kind = int(rng.integers(0, 11))
    value = ParameterValue()
    numbers = [0.0, -1.0, 1e300, -1e300, math.nan, math.inf, -math.inf, 0.5, 2.0, 3.0, 1e-9]
    if kind == 0:
        value.type, value.double_value = ParameterType.PARAMETER_DOUBLE, float(
            rng.choice(numbers) if rng.random() < 0.5 else rng.normal(0, 10))
    elif kind == 1:
        value.type, value.integer_value = ParameterType.PARAMETER_INTEGER, int(
            rng.choice([0, 1, -1, 3, 5, 7, 2 ** 62, -2 ** 62, 100000]))
    elif kind == 2:
        value.type, value.bool_value = ParameterType.PARAMETER_BOOL, bool(rng.random() < 0.5)
    elif kind == 3:
        value.type, value.string_value = ParameterType.PARAMETER_STRING, str(rng.choice(
            ['nftsmc', 'ftsmc', 'pid', '', 'zero', 'hold', 'delayed', 'x' * 1000, 'é\u0000']))
    elif kind == 4:
        value.type = ParameterType.PARAMETER_DOUBLE_ARRAY
        value.double_array_value = [float(v) for v in rng.normal(-2, 2, int(rng.integers(0, 5)))]
    elif kind == 5:
        value.type = ParameterType.PARAMETER_NOT_SET
    elif kind == 6:
        value.type = int(rng.integers(10, 250))                # no such type
    elif kind == 7:
        value.type = ParameterType.PARAMETER_INTEGER_ARRAY
        value.integer_array_value = [int(v) for v in rng.integers(-5, 5, 3)]
    elif kind == 8:
        value.type = ParameterType.PARAMETER_STRING_ARRAY
        value.string_array_value = ['a', 'b']
    elif kind == 9:
        value.type = ParameterType.PARAMETER_BYTE_ARRAY
        value.byte_array_value = [b'\x01', b'\x02']
    else:
        value.type = ParameterType.PARAMETER_BOOL_ARRAY
        value.bool_array_value = [True]
    return value


def random_request(rng, names):
    count = int(rng.integers(1, 4))
    chosen = [str(rng.choice(names)) if rng.random() < 0.85 else
              str(rng.choice(['no_such', '', 'kappa ', 'x' * 300, 'lambda.x', '/kappa']))
              for _ in range(count)]
    return [ParameterMsg(name=name, value=random_value(rng)) for name in chosen]


def accepted_value_is_valid(node, message):
    try:
        value = parameter_value_to_python(message.value)
    except Exception:
        return False
    if message.name not in {s.name for s in schema.specs_for(node)}:
        return False
    try:
        value = schema.coerce(message.name, tuple(value) if isinstance(value, list) else value)
    except (KeyError, ValueError):
        return False
    return _spec(message.name).check(value) is None


def _spec(name):
    return next(s for s in schema.SCHEMA if s.name == name)


def test_thousands_of_random_parameter_requests(loop):
    loop.start_loop('-p', 'duration:=30.0')
    plant = loop.processes[-1]
    wait_for(lambda: loop.monitor.count(io.STATE) >= samples_in(1.0), 60, '1 s of loop')
    node = rclpy.create_node('fuzzer', context=loop.context)
    from nftsmc_bringup.monitor import Spinner
    spinner = Spinner(node)
    rng = np.random.default_rng(20261214)
    targets = ['controller', 'observer']
    clients = {(t, atomic): node.create_client(
        SetParametersAtomically if atomic else SetParameters,
        f'/{t}/set_parameters{"_atomically" if atomic else ""}')
        for t in targets for atomic in (False, True)}
    for client in clients.values():
        assert client.wait_for_service(timeout_sec=30)
    names = {t: [s.name for s in schema.specs_for(t)] + ['use_sim_time'] for t in targets}
    replies = rejected = accepted = 0
    invalid_accepted = []
    count_before = loop.monitor.count(io.DIAGNOSTICS)
    try:
        sent = 0
        while sent < REQUESTS:
            batch = []
            for _ in range(min(BURST, REQUESTS - sent)):
                target = targets[int(rng.integers(0, 2))]
                atomic = bool(rng.random() < 0.5)
                request = (SetParametersAtomically if atomic else SetParameters).Request(
                    parameters=random_request(rng, names[target]))
                batch.append((target, atomic, request,
                              clients[(target, atomic)].call_async(request)))
                sent += 1
            for target, atomic, request, future in batch:
                wait_for(future.done, 30, f'a reply of {target}')
                response = future.result()
                results = [response.result] if atomic else list(response.results)
                assert len(results) == (1 if atomic else len(request.parameters))
                replies += 1
                for i, result in enumerate(results):
                    if not result.successful:
                        rejected += 1
                        assert result.reason.strip(), (target, request.parameters)
                    else:
                        accepted += 1
                        changed = request.parameters if atomic else [request.parameters[i]]
                        invalid_accepted += [(target, p.name, p.value) for p in changed
                                             if p.name != 'use_sim_time'
                                             and not accepted_value_is_valid(target, p)]
            assert plant.poll() is None or plant.returncode == 0
            time.sleep(PAUSE)
        count_after = loop.monitor.count(io.DIAGNOSTICS)
        during = loop.monitor.records()
    finally:
        spinner.stop()
        node.destroy_node()
    assert replies == REQUESTS and rejected > REQUESTS // 2 and accepted > 0
    assert invalid_accepted == []
    for process in loop.processes:
        assert process.poll() is None or process.returncode == 0, 'a node died'
    # the loop kept its rate while being fuzzed: the plant's samples kept coming every
    # period, and the controller kept answering most of them (the requests are served by
    # the same executor as the samples: measured here about 80 % answered, against 99 %
    # unfuzzed; the accepted random gains change the law too)
    stamps = sorted(s for s, _, _ in during['state'])
    fuzzed = [s for s in stamps if s >= stamps[0] + 1_000_000_000]
    periods = np.diff(fuzzed) / 1e6
    period_ms = 1000.0 / RATE_HZ
    assert periods.size > samples_in(1.0) and abs(periods.mean() / period_ms - 1.0) < 0.1, \
        periods.mean()
    assert count_after - count_before > 0.7 * periods.size
