"""SampleClock and EstimatePairing: the stamp logic of the observer and controller nodes and
the controller's choice of estimate, in samples (no processes, no clock)."""
import pytest

from nftsmc_ros.interface import Estimate
from nftsmc_ros.sampling import (COMPLETED, HELD, NEW, RECEIVED, REPEAT, RESTART, STALE,
                                 WITHOUT, EstimatePairing, SampleClock)


def test_lockstep_time_and_interval_are_the_offline_ones():
    clock = SampleClock('lockstep', 1000.0)
    for k in range(5):
        t, dt = clock.advance(k * 1_000_000)
        assert t == k * (1.0 / 1000.0) and dt == 1.0 / 1000.0


def test_realtime_interval_is_measured_and_capped():
    clock = SampleClock('realtime', 1000.0, max_interval=3.0)
    assert clock.advance(5_000_000_000) == (0.0, 0.001)
    assert clock.advance(5_001_300_000) == pytest.approx((0.0013, 0.0013))
    t, dt = clock.advance(5_051_300_000)                 # a 50 ms stall
    assert t == pytest.approx(0.0513) and dt == pytest.approx(0.003)


@pytest.mark.parametrize('mode, stamp, kind', [
    ('lockstep', 7_000_000, REPEAT), ('lockstep', 0, RESTART), ('lockstep', 3_000_000, STALE),
    ('lockstep', 8_000_000, NEW), ('realtime', 0, STALE), ('realtime', 6_999_999, STALE),
    ('realtime', 7_000_000, REPEAT), ('realtime', 7_000_001, NEW)])
def test_stamps_are_classified(mode, stamp, kind):
    clock = SampleClock(mode, 1000.0)
    for ns in (0, 5_000_000, 7_000_000):
        clock.advance(ns)
    assert clock.classify(stamp) == kind


def test_realtime_silence_longer_than_restart_after_is_a_new_run():
    clock = SampleClock('realtime', 1000.0, restart_after=1.0)
    clock.advance(5_000_000_000)
    assert clock.classify(5_999_000_000) == NEW           # a long stall, the same run
    assert clock.classify(6_000_000_001) == RESTART       # silent for more than 1 s
    clock.restart_after = 2.0                             # live change
    assert clock.classify(6_000_000_001) == NEW
    lockstep = SampleClock('lockstep', 1000.0, restart_after=1.0)
    lockstep.advance(0)
    assert lockstep.classify(10_000_000_000) == RESTART   # lockstep: a skipped sample


def test_lockstep_samples_are_consecutive_and_a_skipped_one_starts_a_run_from_it():
    clock = SampleClock('lockstep', 1000.0)
    assert clock.advance(5 * MS) == (0.0, 0.001)           # t from the run's first sample
    assert clock.classify(6 * MS) == NEW
    assert clock.classify(7 * MS) == NEW                   # handed before 6 was used
    assert clock.classify(9 * MS) == RESTART               # 8 skipped: the plant's new run
    assert clock.advance(6 * MS) == (0.001, 0.001)
    clock.reset()
    assert clock.advance(9 * MS) == (0.0, 0.001)
    assert clock.classify(0) == RESTART                    # a restarted plant: sample 0
    assert clock.classify(9 * MS) == REPEAT


MS = 1_000_000


def test_a_sample_later_than_max_age_behind_the_quickest_transit_is_late():
    clock = SampleClock('realtime', 1000.0, restart_after=1.0, max_age=50.0)
    offset = 123_456 * MS                     # the two clocks need not agree
    for k in range(10):                       # transits of 0.3 to 2 ms
        assert not clock.late(k * MS, k * MS + offset + (300_000 if k % 2 else 2 * MS))
    # a burst re-sent after a 1 s outage: 1000 ms late, then 600, then 51 ms
    for k, delay in ((10, 1000), (11, 600), (12, 51)):
        assert clock.late(k * MS, k * MS + offset + delay * MS)
    assert not clock.late(13 * MS, 13 * MS + offset + 50 * MS)     # 49.7 ms: not late
    assert not clock.late(14 * MS, 14 * MS + offset + 1 * MS)


def test_late_for_longer_than_restart_after_means_the_clocks_moved():
    clock = SampleClock('realtime', 1000.0, restart_after=1.0, max_age=50.0)
    assert not clock.late(0, MS)
    step = 200 * MS                            # the plant's clock stepped back 200 ms
    verdicts = [clock.late(k * MS, k * MS + MS + step) for k in range(1, 1100)]
    first_accepted = verdicts.index(False)
    assert all(verdicts[:first_accepted]) and not any(verdicts[first_accepted:])
    assert 1000 <= first_accepted <= 1002       # after restart_after of late arrivals


@pytest.mark.parametrize('mode, max_age', [('realtime', 0.0), ('lockstep', 50.0)])
def test_no_sample_is_late_without_max_age_or_in_lockstep(mode, max_age):
    clock = SampleClock(mode, 1000.0, max_age=max_age)
    assert not clock.late(0, MS)
    assert not clock.late(MS, 10_000 * MS)


def test_a_gap_keeps_the_quickest_transit_and_an_announced_run_forgets_it():
    clock = SampleClock('realtime', 1000.0, restart_after=1.0, max_age=50.0)
    assert not clock.late(0, MS)
    clock.reset()                  # a gap: the same plant, what it re-sends is still late
    assert clock.late(5 * MS, 500 * MS)
    clock.reset(floor_ns=5 * MS)   # a run the plant announced: maybe another clock
    assert not clock.late(5 * MS, 500 * MS)    # its first sample sets the base
    assert clock.late(6 * MS, 600 * MS)


def test_a_burst_re_sent_after_a_3_s_outage_is_late_even_across_the_gap():
    clock = SampleClock('realtime', 1000.0, restart_after=1.0, max_age=50.0)
    for k in range(100):
        assert not clock.late(k * MS, k * MS + MS)
    restore = 3100 * MS            # the link comes back; the writer re-sends its last 1000,
    #                                one every 10 µs: all but the last ~50 ms of them are late
    arrivals = {k: restore + (k - 2100) * 10_000 for k in range(2100, 3100)}
    verdicts = {k: clock.late(k * MS, arrival) for k, arrival in arrivals.items()}
    assert all(verdicts[k] == (arrivals[k] - k * MS - MS > 50 * MS) for k in verdicts)
    assert sum(verdicts.values()) > 940
    assert not clock.late(3101 * MS, 3101 * MS + MS)      # then fresh samples


def test_an_announced_first_stamp_that_never_comes_is_dropped_after_restart_after():
    clock = SampleClock('realtime', 1000.0, restart_after=0.5)
    clock.reset(floor_ns=10 ** 18)            # a bogus announcement, far in the future
    verdicts = [clock.classify(k * MS) for k in range(1, 600)]
    assert set(verdicts[:500]) == {STALE} and set(verdicts[500:]) == {NEW}


def test_a_new_run_announced_with_its_first_stamp_refuses_the_old_runs_samples():
    clock = SampleClock('realtime', 1000.0, restart_after=1.0)
    for k in range(5):
        clock.advance(10_000 * MS + k * MS)
    # the restarted plant's clock is earlier: its samples would be stale ...
    assert clock.classify(3_000 * MS) == STALE
    clock.reset(floor_ns=3_000 * MS)         # ... until its run start is known
    assert clock.classify(10_004 * MS - 1) == NEW      # (a stamp of either run is new now)
    assert clock.classify(2_999 * MS) == STALE          # before the new run's first sample
    assert clock.classify(3_000 * MS) == NEW
    clock.advance(3_000 * MS)
    assert clock.classify(3_001 * MS) == NEW


# --- EstimatePairing ------------------------------------------------------------------------
E = Estimate(0.1, 0.0, 0.1, 0.0, 1.0)


def pairing(mode='realtime', timeout=10.0, hold=50.0, completable=True):
    clock = SampleClock(mode, 1000.0)
    counted = []
    p = EstimatePairing(clock, counted.append)
    p.counted = counted               # what it handed to count(), in order
    p.estimate_timeout, p.estimate_hold, p.completable = timeout, hold, completable
    return p


def answer(p, source):
    """What the node does with a source: take the state, advance the clock."""
    ns, x, estimate = p.take(source)
    p.clock.advance(ns)
    return ns, estimate


def test_the_first_sample_waits_for_its_estimate_then_the_next_is_completed_here():
    p = pairing('lockstep')
    assert p.state(0, 'x0') is None                        # nothing to complete from
    assert p.estimate(0, E) == RECEIVED
    assert answer(p, RECEIVED) == (0, E)
    assert p.state(1 * MS, 'x1') == COMPLETED              # from the estimate of sample 0
    assert answer(p, COMPLETED) == (1 * MS, E)


def test_without_the_observers_parameters_or_a_finite_estimate_it_waits():
    p = pairing('lockstep', completable=False)
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    assert p.state(1 * MS, 'x1') is None                   # its parameters are unknown
    p.completable = True
    assert p.source() == COMPLETED
    q = pairing('lockstep')
    q.estimate(0, E._replace(z=float('nan')))
    answer(q, q.state(0, 'x0'))
    assert q.state(1 * MS, 'x1') is None                   # z not finite: wait for its own


def test_a_state_the_observer_took_and_this_controller_did_not_is_waited_for():
    p = pairing()
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    answer(p, p.state(1 * MS, 'x1'))                       # completed
    for k in (1, 2):                                       # the observer took sample 2 ...
        assert p.estimate(k * MS, E) is None
    assert p.state(3 * MS, 'x3') is None                   # ... this one not: wait for 3
    assert p.estimate(3 * MS, E) == RECEIVED


def test_a_newer_state_replaces_the_waiting_one_and_the_replaced_one_is_counted():
    p = pairing(completable=False)
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    assert p.state(1 * MS, 'x1') is None
    assert p.state(2 * MS, 'x2') is None and p.dropped == 1 and p.counted == ['dropped']
    assert p.state(1 * MS, 'x1') is None and p.pending[0] == 2 * MS   # overtaken already
    assert p.estimate(2 * MS, E) == RECEIVED
    assert answer(p, RECEIVED)[0] == 2 * MS


def test_a_silent_observer_is_held_for_estimate_hold_periods_then_none_then_back():
    p = pairing(timeout=10.0, hold=20.0, completable=False)
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    sources = {}
    for k in range(1, 40):
        source = p.state(k * MS, f'x{k}')
        if source is not None:
            sources[k] = source
            answer(p, source)
    # waits while the newest estimate is at most 10 periods old; then it is held while
    # at most 10 + 20 periods old, then none
    assert set(sources) == set(range(11, 40))
    assert all(sources[k] == HELD for k in range(11, 31))
    assert all(sources[k] == WITHOUT for k in range(31, 40)) and p.fallback == WITHOUT
    assert answer(p, p.state(40 * MS, 'x40'))[1] is None   # d̂ = 0
    assert p.estimate(41 * MS, E) is None                  # for no state yet
    assert p.state(41 * MS, 'x41') == RECEIVED and p.fallback is None


def test_an_observer_that_lags_estimate_timeout_states_in_a_row_is_not_waited_for():
    p = pairing(timeout=3.0, completable=False)
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    for k in range(1, 4):                     # each overtaken before its estimate came
        assert p.state(k * MS, f'x{k}') is None
        p.estimate((k - 1) * MS if k > 1 else 0, E)
    assert p.in_a_row == 2
    assert p.state(4 * MS, 'x4') == HELD      # the third in a row: sample 2's estimate held


def test_lockstep_always_waits_and_a_restart_drops_the_old_runs_waiting_state():
    p = pairing('lockstep', timeout=1.0, completable=False)
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    assert all(p.state(1 * MS, 'x1') is None for _ in range(5))   # no timing in lockstep
    p.clock.reset()
    p.reset(keep=9 * MS)
    assert p.pending is None and p.estimates == {}
    assert p.state(9 * MS, 'y0') is None
    assert p.estimate(9 * MS, E) == RECEIVED
    assert answer(p, RECEIVED)[0] == 9 * MS


def test_an_estimate_completed_here_that_differs_from_the_observers_is_counted():
    p = pairing()
    p.estimate(0, E)
    answer(p, p.state(0, 'x0'))
    answer(p, p.state(1 * MS, 'x1'))
    p.completed = (1 * MS, (E.d_hat_f, E.d_hat_f_dot))
    p.estimate(1 * MS, E)
    assert p.mismatched == 0
    p.completed = (2 * MS, (E.d_hat_f + 1e-6, E.d_hat_f_dot))
    p.estimate(2 * MS, E)
    assert p.mismatched == 1 and p.counted == ['mismatched']


def test_without_the_observer_every_state_is_answered_at_once_with_none():
    p = pairing()
    p.use_observer = False
    assert p.state(0, 'x0') == WITHOUT and p.fallback is None
    assert answer(p, WITHOUT) == (0, None)
