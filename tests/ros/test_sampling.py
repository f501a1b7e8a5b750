"""SampleClock: the stamp logic of the observer and controller nodes (no processes)."""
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
    assert lockstep.classify(10_000_000_000) == NEW       # lockstep: only sample 0 restarts
