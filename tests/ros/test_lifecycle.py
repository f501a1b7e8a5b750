"""Managed nodes on the driven clock, asserted exactly in samples (docs/nodes.md).

Sample k is the plant's k-th state of the run; a transition asked for between two steps acts
from the next sample on, as a fault does in test_sim_faults.
"""
import numpy as np
import pytest

from nftsmc_core.sim import ControllerOutage
from nftsmc_ros import documents, interface

from .conftest import assert_same_run, offline
from .test_sim_faults import HOLD_FOR, TIMEOUT, answers, applied, flags, stamp, statuses


def lifecycle(loop, node):
    """The states ``node`` announced on ``lifecycle``, in order."""
    announced = [documents.read_lifecycle(data) for _, _, data in
                 loop.records[interface.LIFECYCLE]]
    return [d['state'] for d in announced if d['node'] == node]


@pytest.mark.parametrize('safe_command', ['zero', 'hold'])
def test_a_deactivated_controller_gets_the_safe_command_from_the_next_sample_and_control_back(
        make_loop, safe_command):
    loop = make_loop(safe_command=safe_command)
    stopped, back, end = 250, 280, 560       # back - stopped < command_timeout: not a timeout
    assert back - stopped < TIMEOUT
    loop.step(stopped)
    assert loop.change_state('controller', 'deactivate')
    loop.step(back - stopped)
    assert loop.change_state('controller', 'activate')
    loop.step(end - back)
    u, answered = applied(loop), answers(loop)
    # it answered every sample before, none while inactive, every one from `back` on
    assert all(stamp(loop, k) in answered for k in range(stopped))
    assert not any(stamp(loop, k) in answered for k in range(stopped, back))
    assert all(stamp(loop, k) in answered for k in range(back, end))
    # the safe command from the first sample it did not answer, not command_timeout later
    last = answered[stamp(loop, stopped - 1)]     # its last command
    safe_u = 0.0 if safe_command == 'zero' else last
    assert last != 0.0 and np.all(u[stopped:back + 1] == safe_u)
    (safe,) = statuses(loop, 'safe')
    period = 1.0 / loop.values['rate_hz']
    assert safe['reason'] == 'controller inactive' and safe['u'] == safe_u
    assert safe['t'] == pytest.approx(stopped * period, abs=1e-9)
    (resumed,) = statuses(loop, 'running', 'commands back')
    assert resumed['t'] == pytest.approx(back * period, abs=1e-9)
    assert lifecycle(loop, 'controller')[-3:] == ['active', 'inactive', 'active']
    # the plant, the observer on the u the plant applied, the controller from a clean
    # integrator from `back` on: all as the offline replay of a stop on purpose
    assert_same_run(loop.trace(), offline(loop, end, outages=[
        ControllerOutage(stopped, back, stopped=True)]))
    # a stop on purpose is not a dead controller: no timeout, and the samples it did not
    # answer are not the loop's lateness (the second from 1 s to 2 s holds them)
    assert loop.nodes['plant'].stepping.commands.watchdog.timeouts == 0
    reports = loop.diagnostics['plant']
    assert len(reports) >= 2 and all(r['unanswered'] == 0 for r in reports)


def test_a_deactivated_observer_puts_the_controller_on_its_fallback_from_the_next_sample(
        make_loop):
    loop = make_loop()
    stopped, back, end = 200, 200 + HOLD_FOR + 30, 200 + HOLD_FOR + 60
    loop.step(stopped)
    assert loop.change_state('observer', 'deactivate')
    loop.step(back - stopped)
    assert loop.change_state('observer', 'activate')
    loop.step(end - back)
    seen = flags(loop)
    source = interface.FLAG_HELD_ESTIMATE | interface.FLAG_NO_ESTIMATE
    by_sample = [seen.get(stamp(loop, k)) for k in range(end)]
    assert all(f is not None and not f & source for f in by_sample[:stopped])
    # at once, without waiting estimate_timeout: its last estimate (of sample stopped - 1)
    # while at most estimate_hold periods old, then none
    assert [f & source for f in by_sample[stopped:stopped + HOLD_FOR]] == \
        [interface.FLAG_HELD_ESTIMATE] * HOLD_FOR
    assert [f & source for f in by_sample[stopped + HOLD_FOR:back]] == \
        [interface.FLAG_NO_ESTIMATE] * (back - stopped - HOLD_FOR)
    estimates = {s for s, _, _ in loop.records[interface.ESTIMATE]}
    assert not any(stamp(loop, k) in estimates for k in range(stopped, back))
    # activated: it estimates from the next state (a fresh observer), paired from the one after
    assert all(stamp(loop, k) in estimates for k in range(back, end))
    assert all(f is not None and not f & source for f in by_sample[back + 1:])
    assert not statuses(loop, 'safe')           # the controller never stopped answering


def test_a_paused_plant_resumes_its_run_with_no_sample_lost_or_repeated(make_loop):
    loop = make_loop()
    paused, pause, end = 200, 120, 500
    loop.step(paused)
    assert loop.change_state('plant', 'deactivate')
    loop.step(pause)                              # the clock runs on; the run does not
    assert loop.samples == paused
    assert loop.change_state('plant', 'activate')
    loop.step(end - paused)
    assert loop.samples == end
    stamps = np.array([stamp(loop, k) for k in range(end)])
    gaps = np.diff(stamps) // loop.period_ns
    assert gaps[paused - 1] == pause + 1 and np.all(np.delete(gaps, paused - 1) == 1)
    (pause_status,) = statuses(loop, 'paused')
    (resumed,) = statuses(loop, 'running', 'resumed')
    period = 1.0 / loop.values['rate_hz']
    assert pause_status['t'] == pytest.approx((paused - 1) * period, abs=1e-9)
    assert resumed['t'] == pytest.approx(paused * period, abs=1e-9)
    assert resumed['first_stamp'] == stamps[paused]
    # observer and controller went on as if there had been no pause: the offline run
    assert_same_run(loop.trace(), offline(loop, end))


def test_a_plant_activated_after_x0_was_set_starts_a_new_run_from_it(make_loop):
    loop = make_loop()
    loop.step(100)
    assert loop.change_state('plant', 'deactivate')
    x0 = (0.3, -0.2, 0.1)
    assert all(r.successful for r in loop.set_parameters('plant', x0=x0))
    loop.step(10)
    assert loop.samples == 100                    # still paused
    assert loop.change_state('plant', 'activate')
    loop.step(300)
    (_, first), (_, second) = [(s['run'], s['first_stamp']) for s in
                               statuses(loop, 'running', 'run starts')]
    assert tuple(loop.records[interface.STATE][100][2]) == x0
    fresh = loop.trace(since=second)
    reference = offline(loop, 300, x0=x0)
    assert_same_run(fresh, reference)


def test_without_autostart_a_node_says_in_one_line_that_it_waits_for_configure(make_loop, capfd):
    loop = make_loop(nodes=())
    loop.start('controller', autostart=False)
    lines = [line for line in capfd.readouterr().err.splitlines() if '[controller]' in line]
    assert [line.split(']: ', 1)[1] for line in lines] == [
        'autostart is false: unconfigured, waiting for configure (nftsmc lifecycle controller '
        'configure, or ros2 lifecycle set /controller configure)']
    assert loop.get_state('controller') == 'unconfigured'


@pytest.mark.parametrize('bad, fix', [({'p0': 9}, {'p0': 3}), ({'beta': -1.0}, {'beta': 1.0})],
                         ids=['a cross-field rule (p0 < q0)', "beyond the descriptor's range"])
def test_a_bad_parameter_fails_configure_with_the_reason_and_the_node_stays_unconfigured(
        make_loop, bad, fix):
    loop = make_loop(nodes=('observer',))
    loop.destroy('observer')                  # started again unconfigured, with a bad value
    node = loop.start('observer', autostart=False, **bad)
    (name,) = bad
    assert lifecycle(loop, 'observer')[-1] == 'unconfigured'
    assert not loop.change_state('observer', 'configure')
    assert node.lifecycle_state == 'unconfigured' and name in node.refusal
    assert loop.get_state('observer') == 'unconfigured'
    assert not loop.change_state('observer', 'activate')       # not from unconfigured
    # a parameter set while unconfigured is taken as it is; configure validates the whole
    assert all(r.successful for r in loop.set_parameters('observer', **fix))
    assert loop.change_state('observer', 'configure')
    assert loop.get_state('observer') == 'inactive' and node.refusal is None
    assert loop.change_state('observer', 'activate')
    assert lifecycle(loop, 'observer')[-3:] == ['unconfigured', 'inactive', 'active']


def test_cleanup_releases_every_topic_and_configure_makes_them_again(make_loop):
    loop = make_loop(nodes=('observer', 'controller'))
    node = loop.nodes['controller']
    made = {p.topic_name for p in node.publishers} | {s.topic_name for s in node.subscriptions}
    assert loop.change_state('controller', 'deactivate')
    assert loop.change_state('controller', 'cleanup')
    left = {p.topic_name for p in node.publishers} | {s.topic_name for s in node.subscriptions}
    loop_topics = {f'/{t}' for t in (interface.STATE, interface.ESTIMATE,
                                     interface.CONTROLLER_STATE, interface.COMMAND)}
    assert loop_topics <= made and not loop_topics & left
    assert loop.change_state('controller', 'configure')
    again = {p.topic_name for p in node.publishers} | {s.topic_name for s in node.subscriptions}
    assert again == made


def test_shutdown_finalizes_the_node_and_ends_its_run(make_loop):
    loop = make_loop(nodes=('observer', 'controller'))
    node = loop.nodes['controller']
    assert loop.change_state('controller', 'shutdown')      # from active
    assert node.lifecycle_state == 'finalized' and not node.active
    assert node.run_done.done() and node.run_done.result() == 0     # the process exits 0
    loop_topics = {f'/{t}' for t in (interface.STATE, interface.ESTIMATE,
                                     interface.CONTROLLER_STATE)}
    assert not loop_topics & ({p.topic_name for p in node.publishers}
                              | {s.topic_name for s in node.subscriptions})
    assert lifecycle(loop, 'controller')[-1] == 'finalized'
    assert not loop.change_state('controller', 'configure')  # nothing leaves finalized


@pytest.mark.parametrize('bad', [{'p0': 9}, {'beta': -1.0}])
def test_with_autostart_a_bad_parameter_ends_the_start_with_the_reason(context, bad):
    # as before managed nodes: node_main prints this one line and exits 2
    from rclpy.parameter import Parameter

    from nftsmc_observer.observer_node import ObserverNode
    (name, value), = bad.items()
    with pytest.raises(ValueError, match=f'invalid startup parameters: .*{name}'):
        ObserverNode(context=context, parameter_overrides=[Parameter(name, value=value)])


@pytest.mark.parametrize('ended', ['never configured', 'shut down'])
def test_a_plant_that_is_not_configured_ends_its_process_cleanly(make_loop, ended):
    # node_main drains the plant's publishers before it goes: there are none to drain
    loop = make_loop(nodes=('observer', 'controller'))
    if ended == 'never configured':
        plant = loop.start('plant', autostart=False)
    else:
        plant = loop.start('plant')
        assert loop.change_state('plant', 'shutdown') and plant.run_done.done()
    plant.drain(loop.executor)        # returns at once, raising nothing
    assert not plant.params.loaded


def test_a_defect_in_configure_fails_it_with_the_exception_named_not_silently(context):
    # rclpy turns an exception in a transition callback into ERROR and says nothing
    from nftsmc_observer.observer_node import ObserverNode

    class Broken(ObserverNode):
        def configure_loop(self):
            super().configure_loop()
            raise KeyError('no such thing')
    with pytest.raises(ValueError, match="KeyError: 'no such thing'"):
        Broken(context=context)


def test_observer_and_controller_announce_the_readers_their_writers_matched(make_loop):
    # the plant starts a run on these (PlantNode.missing_links): the graph shows a reader
    # before another participant's writer has matched it
    loop = make_loop()
    loop.step(5)
    announced = [documents.read_lifecycle(data) for _, _, data in
                 loop.records[interface.LIFECYCLE]]

    def last(kind):
        return [d for d in announced if d['node'] == kind][-1]
    observer, controller = loop.nodes['observer'], loop.nodes['controller']
    assert last('observer')['links'] == {
        interface.ESTIMATE: observer.count_subscribers(interface.ESTIMATE)} and \
        observer.count_subscribers(interface.ESTIMATE) >= 1
    assert last('controller')['links'] == {
        interface.CONTROLLER_STATE: controller.count_subscribers(interface.CONTROLLER_STATE),
        interface.COMMAND: controller.count_subscribers(interface.COMMAND)}
    assert 'links' not in last('plant')


def test_a_lifecycle_document_is_read_or_its_reader_gets_the_default():
    text = documents.lifecycle_document('controller', 'active', 'activate', 5)
    assert documents.read_lifecycle(text)['state'] == 'active'
    for other in ('not json', '{"node": "controller"}', '[1, 2]',
                  documents.lifecycle_document('controller', 'active', None, 5)
                  .replace('"stamp": 5', '"stamp": true')):
        assert documents.read_lifecycle(other, default={}) == {}
        with pytest.raises(ValueError):
            documents.read_lifecycle(other)


def test_a_plant_status_is_read_or_its_reader_gets_the_default():
    assert documents.read_plant_status('{"state": "running"}')['state'] == 'running'
    for other in ('not json', '{"state": "bored"}', '[1]'):
        assert documents.read_plant_status(other, default=None) is None
        with pytest.raises(ValueError):
            documents.read_plant_status(other)
