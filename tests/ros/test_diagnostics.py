"""/diagnostics: each loop node reports once a second of its clock, counting faults instead of
logging each one; on the driven clock (tests/ros/simloop.py), counted in samples."""
import pytest
from rclpy.clock import Clock, ClockType

from nftsmc_controller.pairing import WITHOUT
from nftsmc_ros import diagnostics, interface
from nftsmc_ros.diagnostics import LoopStats

from .conftest import RATE_HZ

SECOND = round(RATE_HZ)      # samples a second


def test_loop_stats_count_a_window_and_keep_totals():
    stats = LoopStats(1000.0, ('late',))
    for k, stamp in enumerate((0, 1_000_000, 2_000_000, 5_000_000)):
        stats.sample(stamp)
    stats.count('late', 2)
    first = stats.window(1.0)
    assert first['samples'] == 4 and first['rate_hz'] == 4.0
    assert first['period_mean_ms'] == pytest.approx(5.0 / 3)
    assert first['period_max_ms'] == pytest.approx(3.0)
    assert first['period_std_ms'] == pytest.approx(((1 - 5 / 3) ** 2 * 2 + (3 - 5 / 3) ** 2)
                                                   ** 0.5 / 3 ** 0.5)
    assert (first['late'], first['late_total']) == (2, 2)
    stats.restart()                       # a new run: no period across it
    stats.sample(9_000_000)
    stats.count('late')
    second = stats.window(0.5)
    assert second['samples'] == 1 and second['rate_hz'] == 2.0 and 'period_mean_ms' not in second
    assert (second['late'], second['late_total']) == (1, 3)


def reports(loop, node):
    return loop.diagnostics.get(node, [])


def test_every_node_reports_once_a_second_and_a_quiet_loop_is_ok(make_loop):
    loop = make_loop()
    loop.step(3 * SECOND)
    for node in ('plant', 'observer', 'controller'):
        statuses = reports(loop, node)
        assert len(statuses) == 3, node
        assert [s['at'] - statuses[0]['at'] for s in statuses] == [0, 10**9, 2 * 10**9]
        assert all(s['level'] == 'OK' for s in statuses), statuses
        # a second's samples, but for the run's start within the first
        assert [s['samples'] for s in statuses[1:]] == [SECOND, SECOND], node
        assert statuses[-1]['period_max_ms'] == pytest.approx(1e3 / RATE_HZ)
    plant = reports(loop, 'plant')[-1]
    assert plant['late_total'] == plant['unanswered_total'] == plant['refused_total'] == 0
    assert reports(loop, 'controller')[-1]['fallback'] == ''


def test_a_flood_of_bad_input_is_counted_exactly_and_logged_once_a_second(make_loop,
                                                                         monkeypatch):
    loop = make_loop()
    loop.step(10)
    observer = loop.nodes['observer']
    lines = []
    monkeypatch.setattr(observer.get_logger(), 'warning', lambda text, **_: lines.append(text))
    for _ in range(200):                  # garbage, non-finite states, a foreign frame
        loop.inject(interface.STATE, b'\x00\x01\x00\x00garbage')
    for _ in range(100):
        loop.inject(interface.STATE, interface.encode(interface.STATE, loop.now_ns, (float('nan'),
                                                                                     0.0, 0.0)))
    loop.step(2 * SECOND)
    last = reports(loop, 'observer')[-1]
    assert last['garbled_total'] == 200 and last['refused_total'] == 100
    # 300 faults, one line: the report of the second they came in
    assert len(lines) == 1 and '200 garbled' in lines[0] and '100 refused' in lines[0]


def test_a_killed_controller_turns_the_plant_to_error_and_counts_each_unanswered_sample(
        make_loop):
    loop = make_loop(command_timeout=50.0)
    loop.step(SECOND + 10)
    loop.destroy('controller')
    loop.step(2 * SECOND)
    plant = reports(loop, 'plant')
    assert plant[0]['level'] == 'OK' and plant[-1]['level'] == 'ERROR'
    assert 'safe command zero applied' in plant[-1]['message'] and plant[-1]['safe'] == 'True'
    # every sample after the last answered one went unanswered (the last one sent is
    # counted only once the next goes out)
    sent_since = sum(1 for stamp, _, _ in loop.records[interface.STATE]
                     if stamp > loop.records[interface.CONTROLLER_STATE][-1][0])
    last_report = plant[-1]['at']
    after = sum(1 for stamp, _, _ in loop.records[interface.STATE]
                if loop.records[interface.CONTROLLER_STATE][-1][0] < stamp <= last_report)
    assert plant[-1]['unanswered_total'] == after - 1 and sent_since >= after
    assert plant[-1]['timeouts_total'] == 1


def test_a_silent_observer_is_a_warning_of_the_controller_with_its_fallback(make_loop):
    loop = make_loop()
    loop.step(SECOND + 10)
    loop.destroy('observer')
    loop.step(SECOND)
    controller = reports(loop, 'controller')[-1]
    assert controller['level'] == 'WARN' and controller['fallback'] == WITHOUT
    assert controller['no_estimate'] > 0 and 'observer silent' in controller['message']


def test_commands_held_back_count_each_sample_they_left_unanswered_and_each_late_one(
        make_loop):
    loop = make_loop()
    loop.step(SECOND + 10)
    before = reports(loop, 'plant')[-1]
    loop.cut('plant', topics=(interface.CONTROLLER_STATE,), hold=True)
    loop.step(3)                      # three samples go out, their commands held back
    loop.restore('plant', topics=(interface.CONTROLLER_STATE,))
    loop.step(SECOND)
    after = reports(loop, 'plant')[-1]
    # of the three, the first two were not answered before the next went out, and their
    # commands came late; the third's came (at the restore) before the next sample
    assert after['late_total'] - before['late_total'] == 2
    assert after['unanswered_total'] - before['unanswered_total'] == 2


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text, **_):
        self.lines.append(text)


class Publishing:
    """What Diagnostics needs of a node: a name, a publisher, a timer, a logger, a clock."""

    def __init__(self):
        self.logger, self.published = Logger(), []

    def get_name(self):
        return 'node'

    def create_publisher(self, kind, topic, depth):
        return type('Publisher', (), {'publish': lambda _, msg: self.published.append(msg)})()

    def create_timer(self, period, callback):
        return None

    def get_logger(self):
        return self.logger

    def get_clock(self):
        return Clock(clock_type=ClockType.STEADY_TIME)


@pytest.mark.parametrize('level', [diagnostics.OK, diagnostics.WARN])
def test_a_slip_in_a_second_the_node_calls_ok_is_reported_not_logged_a_fault_always(level):
    node = Publishing()
    stats = diagnostics.LoopStats(500.0, ('garbled', 'mismatched'))
    report = diagnostics.Diagnostics(node, stats, lambda figures: (level, 'told'),
                                     faults=('garbled',), slips=('mismatched',))
    stats.count('mismatched')
    report.report()
    assert report.last['mismatched'] == 1 and len(node.published) == 1
    name = diagnostics.LEVELS[level]
    assert node.logger.lines == ([] if level == diagnostics.OK else
                                 [f'in the last 1 s: 1 mismatched ({name}: told)'])
    stats.count('garbled')
    report.report()
    assert node.logger.lines[-1] == f'in the last 1 s: 1 garbled ({name}: told)'
