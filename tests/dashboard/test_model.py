"""The dashboard's ROS-free part: joining and decimating samples, the rolling window, the
check of every request, the Origin list and the message shapes."""
import json
import math

import pytest

from nftsmc_dashboard import model

# the topic contract of nftsmc_ros.interface.FIELDS (kept here: no rclpy in these tests)
FIELDS = {
    'state': ('x1', 'x2', 'x3'),
    'disturbance': ('d', 'u_held', 't_model'),
    'estimate': ('d_hat_f', 'd_hat_f_dot', 'd_hat', 's_o', 'z', None),
    'controller_state': ('u', 'udot', 's', 'sigma', 'w', 'flags'),
    'reference_state': ('r', 'r_dot', 'r_ddot', 'r_dddot', 'r_ddddot', 'r_level'),
}
MS = 1_000_000


def test_the_contract_here_is_the_interfaces():
    from nftsmc_ros import interface     # the one test here that loads rclpy's messages
    assert {topic: names for topic, (_, names) in interface.FIELDS.items()} == FIELDS


def feed(joiner, stamp, k, topics=('state', 'disturbance', 'estimate', 'controller_state'),
         t0=0.0):
    """Sample k stamped ``stamp`` ns: every value is k plus a fraction naming its field."""
    t = t0 + k / 1000
    values = {'state': (k + .1, k + .2, k + .3), 'disturbance': (k + .4, 0.0, t),
              'estimate': (k + .5, 0, 0, 0, 0, 0), 'controller_state': (k + .6, 0, k + .7, k + .8, 0, 0)}
    for topic in topics:
        joiner.add(topic, stamp, values[topic])


def test_a_complete_sample_is_one_row_in_signal_order():
    joiner = model.SampleJoiner(FIELDS, max_rate=1000)
    feed(joiner, 5 * MS, 5)
    assert joiner.take() == [[0.005, 5.1, 5.2, 5.3, 5.6, 5.4, 5.5, 5.7, 5.8, None]]
    assert joiner.take() == []      # (no r: the controller tracks no reference)


def test_while_the_controller_tracks_a_row_waits_for_its_r():
    joiner = model.SampleJoiner(FIELDS, max_rate=1000, expire=0.5)
    feed(joiner, 1 * MS, 1)
    joiner.add('reference_state', 1 * MS, (0.25, 0, 0, 0, 0, 0.5))
    assert joiner.take()[0][-1] == 0.25
    feed(joiner, 2 * MS, 2)                 # its r has not come yet: the row waits
    assert joiner.take() == []
    joiner.add('reference_state', 2 * MS, (0.26, 0, 0, 0, 0, 0.5))
    assert [row[-1] for row in joiner.take()] == [0.26]
    # tracking ends (reference: none): after ``expire`` without an r, rows need none
    for k in range(3, 700):
        feed(joiner, k * MS, k)
    rows = joiner.take()
    assert rows and rows[-1][1] == 699.1 and rows[-1][-1] is None


def test_a_setpoint_request_is_a_finite_number():
    request = model.parse_request('{"type": "setpoint", "id": 4, "value": 1}', {})
    assert request == model.SetpointRequest(4, 1.0) and isinstance(request.value, float)
    for text, reason in (('{"type": "setpoint", "id": 5, "value": "x"}', 'number'),
                         ('{"type": "setpoint", "id": 6, "value": 1e999}', 'finite'),
                         ('{"type": "setpoint", "id": 7, "value": 1, "node": "plant"}',
                          'unknown field')):
        with pytest.raises(model.RequestError, match=reason):
            model.parse_request(text, {})


def test_one_state_in_each_time_bucket_is_kept_and_the_others_messages_dropped():
    joiner = model.SampleJoiner(FIELDS, max_rate=250)    # 4 ms buckets at a 1 kHz loop
    for k in range(1000):
        feed(joiner, k * MS, k)
    rows = joiner.take()
    assert len(rows) == 250
    assert [row[0] for row in rows[:3]] == [0.0, 0.004, 0.008]
    assert not joiner.pending and not joiner.early


def test_the_first_sample_of_a_new_run_is_kept_though_its_stamp_shares_a_bucket():
    # realtime: a new run's stamps continue the old run's clock, its model time starts at 0
    joiner = model.SampleJoiner(FIELDS, max_rate=250)    # 4 ms buckets at a 1 kHz loop
    for k in range(10):
        feed(joiner, k * MS, k)
    for k in range(3):
        feed(joiner, (10 + k) * MS, k)                   # stamp 10 ms: the bucket of 8 ms
    rows = joiner.take()
    assert [row[0] for row in rows] == [0.0, 0.004, 0.008, 0.0]
    assert rows[-1][1:4] == [0.1, 0.2, 0.3]
    assert not joiner.pending and not joiner.early


def test_a_row_waits_for_its_last_topic_and_keeps_the_order_of_states():
    joiner = model.SampleJoiner(FIELDS, max_rate=1000, expire=0.5)
    feed(joiner, 1 * MS, 1, topics=('state', 'disturbance', 'estimate'))
    feed(joiner, 2 * MS, 2, topics=('state', 'disturbance'))
    assert joiner.take() == []                  # 1 is not done, 2 waits behind it
    joiner.add('controller_state', 1 * MS, (1.6, 0, 1.7, 1.8, 0, 0))
    assert [row[0] for row in joiner.take()] == [0.001]
    feed(joiner, 2 * MS, 2, topics=('estimate', 'controller_state'))
    assert [row[0] for row in joiner.take()] == [0.002]


def test_a_row_before_a_complete_one_is_done_with_the_gaps_of_what_was_lost():
    joiner = model.SampleJoiner(FIELDS, max_rate=1000, expire=0.5)
    feed(joiner, 1 * MS, 1, topics=('state', 'disturbance', 'controller_state'))  # estimate lost
    feed(joiner, 2 * MS, 2)
    rows = joiner.take()
    assert [row[0] for row in rows] == [0.001, 0.002] and rows[0][6] is None


def test_an_incomplete_row_goes_after_expire_with_gaps_and_its_time_from_the_plant():
    # a silent controller: the plant's state still reaches the plot
    joiner = model.SampleJoiner(FIELDS, max_rate=1000, expire=0.1)
    feed(joiner, 10 * MS, 10)
    feed(joiner, 11 * MS, 11, topics=('state',))
    feed(joiner, 200 * MS, 200, topics=('state', 'disturbance'))
    rows = joiner.take()
    assert rows[1] == [0.011, 11.1, 11.2, 11.3, None, None, None, None, None, None]
    assert len(rows) == 2                       # 200 is recent: it waits


def test_a_state_of_the_old_run_without_its_time_is_placed_on_the_old_runs_clock():
    # its disturbance lost, taken after the new run's first disturbance came
    joiner = model.SampleJoiner(FIELDS, max_rate=1000)
    feed(joiner, 100 * MS, 100)
    feed(joiner, 101 * MS, 101, topics=('state', 'estimate', 'controller_state'))
    feed(joiner, 102 * MS, 0)                            # the new run, its stamps continue
    rows = joiner.take()
    assert [row[0] for row in rows] == [0.1, 0.101, 0.0]


def test_non_finite_values_become_gaps():
    joiner = model.SampleJoiner(FIELDS, max_rate=1000)
    joiner.add('state', MS, (math.nan, 1.0, math.inf))
    feed(joiner, MS, 1, topics=('disturbance', 'estimate', 'controller_state'))
    row = joiner.take()[0]
    assert row[1] is None and row[3] is None and row[2] == 1.0


def test_messages_of_states_never_seen_are_dropped():
    joiner = model.SampleJoiner(FIELDS)
    joiner.add('estimate', 7 * MS, (1, 2, 3, 4, 5, 6))
    assert not joiner.pending


def test_a_lockstep_restart_flushes_the_old_runs_rows_and_starts_again():
    joiner = model.SampleJoiner(FIELDS, max_rate=1000)
    feed(joiner, 900 * MS, 900)
    feed(joiner, 901 * MS, 901, topics=('state', 'disturbance'))   # its command never comes
    feed(joiner, 0, 0)                                             # sample 0 again
    rows = joiner.take()
    assert [row[0] for row in rows] == [0.9, 0.901, 0.0]


def test_the_history_keeps_the_window_and_splits_at_a_new_run():
    history = model.History(window=1.0)
    rows = [[k / 10, k] for k in range(30)]
    assert history.extend(rows) == [(False, rows)]
    assert [row[0] for row in history.snapshot()][0] == pytest.approx(1.9)
    again = [[0.0, 'a'], [0.1, 'b']]
    batches = history.extend([[3.0, 'z']] + again)
    assert batches == [(False, [[3.0, 'z']]), (True, again)]
    assert history.snapshot() == again


@pytest.mark.parametrize('bad', [0, -1, math.nan])
def test_window_and_rate_must_be_positive(bad):
    with pytest.raises(ValueError):
        model.History(bad)
    with pytest.raises(ValueError):
        model.SampleJoiner(FIELDS, max_rate=bad)


# --- parameters -----------------------------------------------------------------------
def catalogue():
    info = model.parameter_info
    return {
        'controller': {
            'kappa': info('kappa', 3, 1.0, 'reaching-law power gain [κ, Eqs. 21, 27]',
                          float_range=(0.0, math.inf), additional_constraints='range: > 0'),
            'p0': info('p0', 2, 3, integer_range=(1, 2 ** 62)),
            'use_observer': info('use_observer', 1, True),
            'law': info('law', 4, 'nftsmc',
                        additional_constraints='range: nftsmc, ftsmc, pole_placement, smc'),
            'pp_poles': info('pp_poles', 8, [-2.0, -2.0, -2.0]),
            'mode': info('mode', 4, 'realtime', read_only=True),
        },
    }


def test_parameter_info_carries_the_descriptor_for_the_form():
    kappa = catalogue()['controller']['kappa']
    assert kappa == {'name': 'kappa', 'type': 'double', 'value': 1.0,
                     'description': 'reaching-law power gain [κ, Eqs. 21, 27]',
                     'read_only': False, 'min': 0.0, 'max': None, 'choices': [],
                     'constraints': 'range: > 0'}
    assert catalogue()['controller']['law']['choices'] == ['nftsmc', 'ftsmc', 'pole_placement',
                                                           'smc']
    json.dumps(catalogue(), allow_nan=False)        # no infinite bound reaches the page


@pytest.mark.parametrize('text, choices', [
    ('range: zero, hold', ('zero', 'hold')), ('range: non-empty string', ()),
    ('range: (0.5, 1)', ()), ('', ()), ('range: true, false', ('true', 'false'))])
def test_choices_come_from_the_constraints_the_nodes_write(text, choices):
    assert model.choices_of('string', text) == choices


def request(**fields):
    return json.dumps({'type': 'set', 'id': 7, 'node': 'controller', **fields})


@pytest.mark.parametrize('values, typed', [
    ({'kappa': 2}, {'kappa': 2.0}), ({'kappa': 2.5}, {'kappa': 2.5}),
    ({'p0': 4.0}, {'p0': 4}), ({'use_observer': False}, {'use_observer': False}),
    ({'law': 'smc'}, {'law': 'smc'}), ({'pp_poles': [-1, -2, -3.5]}, {'pp_poles': [-1.0, -2.0, -3.5]}),
    ({'kappa': 1e9}, {'kappa': 1e9}),         # a range is the node's to judge
])
def test_a_good_request_is_typed_as_the_node_declared(values, typed):
    checked = model.parse_request(request(values=values, atomic=True), catalogue())
    assert checked == model.Request(7, 'controller', typed, True)
    assert all(type(checked.values[k]) is type(typed[k]) for k in typed)


@pytest.mark.parametrize('text, reason', [
    (b'{}', 'JSON text'),
    ('{"type": "set"', 'not JSON'),
    ('[1, 2]', 'JSON object'),
    ('{"type": "set", "node": "controller", "values": {"kappa": 1}}', 'integer id'),
    ('{"type": "set", "id": true, "node": "controller", "values": {"kappa": 1}}', 'integer id'),
    ('{"type": "set", "id": -1, "node": "controller", "values": {"kappa": 1}}', 'integer id'),
    ('{"type": "call", "id": 1, "node": "controller", "values": {}}', 'a request is'),
    ('{"type": "set", "id": 1, "node": "controller", "values": {"kappa": 1}, "cmd": "x"}', 'unknown field'),
    (request(node='recorder', values={'kappa': 1}), 'node must be one of'),
    (request(node='observer', values={'k': 1}), 'does not answer'),
    (request(values={'kappa': 1}, atomic='yes'), 'atomic'),
    (request(values={}), 'non-empty'),
    (request(values=[['kappa', 1]]), 'non-empty'),
    (request(values={f'p{i}': 1 for i in range(65)}), 'at most'),
    (request(values={'nope': 1}), 'declares no parameter'),
    (request(values={'mode': 'lockstep'}), 'read-only'),
    (request(values={'kappa': '2'}), 'must be a number'),
    (request(values={'kappa': True}), 'must be a number'),
    (request(values={'kappa': None}), 'must be a number'),
    ('{"type": "set", "id": 1, "node": "controller", "values": {"kappa": NaN}}', 'not a number'),
    ('{"type": "set", "id": 1, "node": "controller", "values": {"kappa": Infinity}}', 'not a number'),
    ('{"type": "set", "id": 1, "node": "controller", "values": {"kappa": -Infinity}}', 'not a number'),
    ('{"type": "set", "id": 1, "node": "controller", "values": {"kappa": 1e400}}', 'finite'),
    (request(values={'p0': 2.5}), 'integer'),
    (request(values={'p0': 2 ** 63}), '64-bit'),
    (request(values={'use_observer': 1}), 'true or false'),
    (request(values={'law': 3}), 'string'),
    (request(values={'law': 'x' * 300}), 'longer'),
    (request(values={'pp_poles': 1.0}), 'list of numbers'),
    (request(values={'pp_poles': []}), '1 to'),
    (request(values={'pp_poles': [1.0, 'a']}), 'must be a number'),
    ('{"type": "set", "id": 1, "node": "controller", "values": {"pp_poles": [1, -1e999]}}',
     'finite'),
    ('{"type": "set", "id": 1, "pad": "' + 'x' * 20000 + '"}', 'longer than'),
])
def test_every_bad_request_is_refused_with_a_reason_before_ros(text, reason):
    with pytest.raises(model.RequestError, match=reason):
        model.parse_request(text, catalogue())


@pytest.mark.parametrize('document, reason', [
    ({'node': 'controller', 'transition': 'cleanup'}, 'activate, deactivate'),
    ({'node': 'recorder', 'transition': 'activate'}, 'node must be one of'),
    ({'node': 'controller', 'transition': 'activate', 'values': {}}, 'unknown field'),
])
def test_a_lifecycle_request_is_checked_before_ros(document, reason):
    text = json.dumps({'type': 'transition', 'id': 4, **document})
    with pytest.raises(model.RequestError, match=reason):
        model.parse_request(text, catalogue())


def test_a_lifecycle_request_of_a_loop_node_is_taken_as_it_is():
    # the node's state decides whether it may: the dashboard does not guess
    for node in model.NODES:
        for transition in model.TRANSITIONS:
            text = json.dumps({'type': 'transition', 'id': 9, 'node': node,
                               'transition': transition})
            assert model.parse_request(text, {}) == model.TransitionRequest(9, node, transition)


def test_a_refusal_names_the_request_it_answers():
    with pytest.raises(model.RequestError) as caught:
        model.parse_request(request(values={'kappa': 'x'}), catalogue())
    assert (caught.value.request_id, caught.value.node) == (7, 'controller')


# --- origins and messages -----------------------------------------------------------------
def test_the_origins_are_the_pages_own_and_the_loopback_names_of_it():
    assert model.allowed_origins('127.0.0.1', 8080) == {
        'http://127.0.0.1:8080', 'http://localhost:8080', 'http://[::1]:8080'}
    assert model.allowed_origins('::1', 9) == {
        'http://[::1]:9', 'http://localhost:9', 'http://127.0.0.1:9'}
    assert model.allowed_origins('192.0.2.7', 80, ['http://rig:80/']) == {
        'http://192.0.2.7:80', 'http://rig:80'}
    assert 'http://localhost:8081' not in model.allowed_origins('localhost', 8080)


def test_messages_are_json_without_nan():
    assert json.loads(model.dumps(model.samples_message([[0.0, None]], True))) == {
        'type': 'samples', 'new_run': True, 'rows': [[0.0, None]]}
    with pytest.raises(ValueError):
        model.dumps(model.samples_message([[math.nan]]))
    assert model.result_message(3, 'controller', ('eta',), False, 'eta = 1.2 is outside') == {
        'type': 'result', 'id': 3, 'node': 'controller', 'names': ['eta'], 'ok': False,
        'reason': 'eta = 1.2 is outside'}
    assert model.changed_message('plant', {'x0': (1.0, 2.0, 3.0), 'k': math.inf}) == {
        'type': 'changed', 'node': 'plant', 'values': {'x0': [1.0, 2.0, 3.0], 'k': None}}
    assert model.parameters_message('observer', [{'name': 'k'}], available=False)[
        'parameters'] == []
    assert model.hello_message(10.0, 250.0, 25.0)['signals'] == list(model.SIGNALS)
    assert model.diagnostics_message('plant', {'level': 'WARN', 'message': 'late',
                                               'late': 12, 'period_max_ms': math.nan}) == {
        'type': 'diagnostics', 'node': 'plant', 'level': 'WARN', 'message': 'late',
        'figures': {'late': 12, 'period_max_ms': None}}


def test_messages_taken_before_their_state_wait_for_it():
    # taken in batches topic by topic: the command of a state of the next batch comes first
    joiner = model.SampleJoiner(FIELDS, max_rate=1000)
    feed(joiner, 1 * MS, 1, topics=('state',))
    feed(joiner, 2 * MS, 2, topics=('disturbance', 'estimate', 'controller_state'))
    feed(joiner, 1 * MS, 1, topics=('disturbance', 'estimate', 'controller_state'))
    feed(joiner, 2 * MS, 2, topics=('state',))
    assert [row[0] for row in joiner.take()] == [0.001, 0.002]
    assert not joiner.early
