"""SampleClock: the stamp logic of the observer and controller nodes, in samples (no
processes, no clock)."""
import pytest

from nftsmc_ros.sampling import NEW, REPEAT, RESTART, STALE, SampleClock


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
