"""EstimatePairing: the controller's choice of estimate for each state, in samples (ROS-free:
no processes, no clock)."""
from collections import namedtuple

from nftsmc_controller.pairing import (COMPLETED, HELD, RECEIVED, WITHOUT, Answer,
                                       EstimatePairing)
from nftsmc_ros.sampling import SampleClock

MS = 1_000_000
# what an estimate message carries (nftsmc_ros.interface.Estimate's fields)
Estimate = namedtuple('Estimate', 'd_hat_f d_hat_f_dot d_hat s_o z')
E = Estimate(0.1, 0.0, 0.1, 0.0, 1.0)


def pairing(mode='realtime', timeout=10.0, hold=50.0, completable=True):
    clock = SampleClock(mode, 1000.0)
    counted = []
    p = EstimatePairing(clock, counted.append)
    p.counted = counted               # what it handed to count(), in order
    p.configure({'estimate_timeout': timeout, 'estimate_hold': hold,
                 'input_limit': float('inf'), 'use_observer': True})
    p.observer_configured(completable)
    return p


def answered(p, answer):
    """What the node does with an answer: advance the clock; (stamp, estimate, source)."""
    p.clock.advance(answer.stamp_ns)
    return answer.stamp_ns, answer.estimate, answer.source


def source(answer):
    return None if answer is None else answer.source


def test_the_first_sample_waits_for_its_estimate_then_the_next_is_completed_here():
    p = pairing('lockstep')
    assert p.state(0, 'x0') is None                        # nothing to complete from
    first = p.estimate(0, E)
    assert first == Answer(0, 'x0', E, RECEIVED)
    answered(p, first)
    assert answered(p, p.state(1 * MS, 'x1')) == (1 * MS, E, COMPLETED)  # from sample 0's


def test_without_the_observers_parameters_or_a_finite_estimate_it_waits():
    p = pairing('lockstep', completable=False)
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    assert p.state(1 * MS, 'x1') is None                   # its parameters are unknown
    p.observer_configured(True)
    assert p.source() == COMPLETED
    q = pairing('lockstep')
    q.estimate(0, E._replace(z=float('nan')))
    answered(q, q.state(0, 'x0'))
    assert q.state(1 * MS, 'x1') is None                   # z not finite: wait for its own


def test_a_state_the_observer_took_and_this_controller_did_not_is_waited_for():
    p = pairing()
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    answered(p, p.state(1 * MS, 'x1'))                     # completed
    for k in (1, 2):                                       # the observer took sample 2 ...
        assert p.estimate(k * MS, E) is None
    assert p.state(3 * MS, 'x3') is None                   # ... this one not: wait for 3
    assert source(p.estimate(3 * MS, E)) == RECEIVED


def test_a_newer_state_replaces_the_waiting_one_and_the_replaced_one_is_counted():
    p = pairing(completable=False)
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    assert p.state(1 * MS, 'x1') is None
    assert p.state(2 * MS, 'x2') is None and p.dropped == 1 and p.counted == ['dropped']
    assert p.state(1 * MS, 'x1') is None and p.pending[0] == 2 * MS   # overtaken already
    answer = p.estimate(2 * MS, E)
    assert answer.source == RECEIVED and answer.stamp_ns == 2 * MS and answer.x == 'x2'


def test_a_silent_observer_is_held_for_estimate_hold_periods_then_none_then_back():
    p = pairing(timeout=10.0, hold=20.0, completable=False)
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    sources = {}
    for k in range(1, 40):
        answer = p.state(k * MS, f'x{k}')
        if answer is not None:
            sources[k] = answer.source
            answered(p, answer)
    # waits while the newest estimate is at most 10 periods old; then it is held while
    # at most 10 + 20 periods old, then none
    assert set(sources) == set(range(11, 40))
    assert all(sources[k] == HELD for k in range(11, 31))
    assert all(sources[k] == WITHOUT for k in range(31, 40)) and p.fallback == WITHOUT
    assert answered(p, p.state(40 * MS, 'x40'))[1] is None    # d̂ = 0
    assert p.estimate(41 * MS, E) is None                  # for no state yet
    assert source(p.state(41 * MS, 'x41')) == RECEIVED and p.fallback is None


def test_an_observer_that_lags_estimate_timeout_states_in_a_row_is_not_waited_for():
    p = pairing(timeout=3.0, completable=False)
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    for k in range(1, 4):                     # each overtaken before its estimate came
        assert p.state(k * MS, f'x{k}') is None
        p.estimate((k - 1) * MS if k > 1 else 0, E)
    assert p.in_a_row == 2
    assert source(p.state(4 * MS, 'x4')) == HELD    # the third in a row: sample 2's held


def test_an_observer_that_is_not_active_puts_the_state_on_the_fallback_at_once():
    p = pairing(timeout=10.0, hold=20.0, completable=False)
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    p.observer_lifecycle(False)
    assert source(p.state(1 * MS, 'x1')) == HELD           # not estimate_timeout later
    p.observer_lifecycle(True)
    assert p.state(2 * MS, 'x2') is None                   # waited for again


def test_lockstep_always_waits_and_a_restart_drops_the_old_runs_waiting_state():
    p = pairing('lockstep', timeout=1.0, completable=False)
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    assert all(p.state(1 * MS, 'x1') is None for _ in range(5))   # no timing in lockstep
    p.clock.reset()
    p.reset(keep=9 * MS)
    assert p.pending is None and p.estimates == {}
    assert p.state(9 * MS, 'y0') is None
    assert answered(p, p.estimate(9 * MS, E))[::2] == (9 * MS, RECEIVED)


def test_an_estimate_completed_here_that_differs_from_the_observers_is_counted():
    p = pairing()
    p.estimate(0, E)
    answered(p, p.state(0, 'x0'))
    answered(p, p.state(1 * MS, 'x1'))
    p.completed_here(1 * MS, E.d_hat_f, E.d_hat_f_dot)
    p.estimate(1 * MS, E)
    assert p.mismatched == 0
    p.completed_here(2 * MS, E.d_hat_f + 1e-6, E.d_hat_f_dot)
    p.estimate(2 * MS, E)
    assert p.mismatched == 1 and p.counted == ['mismatched']


def test_without_the_observer_every_state_is_answered_at_once_with_none():
    p = pairing()
    p.configure({'estimate_timeout': 10.0, 'estimate_hold': 50.0,
                 'input_limit': float('inf'), 'use_observer': False})
    answer = p.state(0, 'x0')
    assert answer == Answer(0, 'x0', None, WITHOUT) and p.fallback is None
