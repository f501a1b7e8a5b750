"""Parameter fuzz against the running loop on a driven clock: thousands of random set requests
(wrong types, out of range, unknown names, malformed messages, bursts) through the nodes'
parameter services between samples.  No crash, a reason for every rejection, nothing invalid
accepted, never a non-finite command, and the loop answers every sample again once the
scenario's gains are set back."""
import math

import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.parameter import parameter_value_to_python

from nftsmc_core import params as schema

REQUESTS = 2000
# requests in flight at once: at most the depth (10) of a ROS service's request queue;
# more in flight than that and the middleware itself drops requests, unanswered
BURST = 8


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


def test_thousands_of_random_parameter_requests(make_loop):
    loop = make_loop()
    loop.step(100)
    rng = np.random.default_rng(20261214)
    targets = ['controller', 'observer']
    clients = {(t, atomic): loop.tester.create_client(
        SetParametersAtomically if atomic else SetParameters,
        f'/{t}/set_parameters{"_atomically" if atomic else ""}')
        for t in targets for atomic in (False, True)}
    for client in clients.values():
        loop.spin_until(client.service_is_ready, 'the parameter services')
    names = {t: [s.name for s in schema.specs_for(t)] + ['use_sim_time'] for t in targets}
    replies = rejected = accepted = 0
    invalid_accepted = []
    sent = 0
    while sent < REQUESTS:          # a burst between each two samples
        batch = []
        for _ in range(min(BURST, REQUESTS - sent)):
            target = targets[int(rng.integers(0, 2))]
            atomic = bool(rng.random() < 0.5)
            request = (SetParametersAtomically if atomic else SetParameters).Request(
                parameters=random_request(rng, names[target]))
            batch.append((target, atomic, request,
                          clients[(target, atomic)].call_async(request)))
            sent += 1
        loop.spin_until(lambda: all(f.done() for *_, f in batch), 'the replies')
        for target, atomic, request, future in batch:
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
                    # use_sim_time too is refused while running: the node keeps its clock
                    invalid_accepted += [(target, p.name, p.value) for p in changed
                                         if not accepted_value_is_valid(target, p)]
        loop.step(1)
    assert replies == REQUESTS and rejected > REQUESTS // 2 and accepted > 0
    assert invalid_accepted == []
    # both nodes are alive with a valid parameter set, and the loop ran on: one plant
    # sample per step; never a non-finite command (an accepted random input_limit or
    # estimate_timeout may well leave samples unanswered)
    for name in targets:
        schema.validate(dict(loop.nodes[name].params.values), node=name)
    assert loop.samples == 100 + math.ceil(REQUESTS / BURST)
    applied = [values[1] for _, _, values in loop.records['disturbance']]
    assert all(math.isfinite(u) for u in applied)
    commands = [values[0] for _, _, values in loop.records['controller_state']]
    assert all(math.isfinite(u) for u in commands)
    # the scenario's gains set back through the same services: the loop answers again
    for name in targets:
        writable = {spec.name: loop.values[spec.name] for spec in schema.specs_for(name)
                    if not spec.read_only}
        assert loop.set_parameters(name, atomically=True, **writable).successful
    loop.step(100)
    assert np.all(np.isfinite(loop.trace()['u'][-50:]))
