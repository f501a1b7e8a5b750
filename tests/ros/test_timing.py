"""PlantTiming: the loop's timing as the plant measures it (no processes)."""
import pytest

from nftsmc_ros.timing import PlantTiming

MS = 1_000_000


def test_latency_late_and_unanswered_are_counted_from_the_plant_s_view():
    timing = PlantTiming(1000.0)
    for k in range(10):
        timing.published(k * MS)
        if k % 5 == 4:
            continue                                  # never answered
        if k % 5 == 3:
            timing.published((k + 1) * MS)            # the next state went out first
            timing.answered_at(k * MS, k * MS + int(1.2 * MS))
            continue
        timing.answered_at(k * MS, k * MS + int(0.4 * MS))
    summary = timing.summary()
    assert summary['answered'] == 8 and summary['late'] == 2
    assert summary['latency_p50_ms'] == pytest.approx(0.4)
    assert summary['latency_max_ms'] == pytest.approx(1.2)


def test_samples_per_minute_shows_a_drifting_rate():
    timing = PlantTiming(1000.0)
    t = 0
    for k in range(150_000):
        timing.published(t)
        t += MS if k < 60_000 else int(1.25 * MS)     # slower from the second minute
    per_minute = timing.summary()['samples_per_minute']
    assert per_minute[0] == 60_000 and per_minute[1] == 48_000


def test_the_nanoseconds_reader_reads_the_clock_as_now_does_sim_time_too():
    from rclpy.clock import Clock, ClockType
    from rclpy.time import Time
    from nftsmc_ros.node_main import nanoseconds_reader
    clock = Clock(clock_type=ClockType.ROS_TIME)
    read = nanoseconds_reader(clock)
    before = clock.now().nanoseconds
    reading = read()
    assert before <= reading <= clock.now().nanoseconds and isinstance(reading, int)
    clock._set_ros_time_is_active(True)                  # as a TimeSource does with /clock
    clock.set_ros_time_override(Time(nanoseconds=1_234_567_891))
    assert read() == clock.now().nanoseconds == 1_234_567_891
