"""Faults on a clock the test drives, asserted exactly, in samples: a killed controller and the
plant's watchdog, a killed observer and the controller's fallbacks, a restarted plant, a cut
link, late states and old commands re-sent after an outage, seeded message loss, a stall.

Sample k is the plant's k-th state of the run.  ``step(n)`` publishes the next n samples and
delivers everything that follows from each; a fault applied between two steps acts from the
next sample on.
"""
import numpy as np
import pytest

from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_core.params import controller_params, observer_params
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import ControllerOutage
from nftsmc_ros import interface

from .conftest import RATE_HZ, assert_same_run, offline
from .test_stall import stalled_run

TIMEOUT = 50          # command_timeout's default, in samples
HOLD_FROM = 10        # estimate_timeout's default
HOLD_FOR = 50         # estimate_hold's default
STALE = 50            # max_state_age and command_max_age, in periods


def applied(loop):
    """Per plant sample: the u the plant held when it took the sample (its disturbance.y):
    the command answering the sample before, or the safe command from the sample on which
    the watchdog applies it."""
    return np.array([values[1] for _, _, values in loop.records[interface.DISTURBANCE]])


def flags(loop):
    """{stamp: controller_state flags} of every command the controller published."""
    return {stamp: int(values[5]) for stamp, _, values in loop.records[interface.CONTROLLER_STATE]}


def stamp(loop, k):
    """The stamp of plant sample k."""
    return loop.records[interface.DISTURBANCE][k][0]


def answers(loop):
    """{stamp: u} of the controller's commands (the last one for a stamp re-sent)."""
    return {stamp: values[0] for stamp, _, values in loop.records[interface.CONTROLLER_STATE]}


def assert_held_between_commands(loop, samples):
    """On each of ``samples`` the plant holds the command answering the sample before, or,
    where none came, what it held before (ZOH): exactly."""
    u, answered = applied(loop), answers(loop)
    for j in samples:
        before = answered.get(stamp(loop, j - 1))
        assert u[j] == (u[j - 1] if before is None else before), j


def statuses(loop, state=None, reason=None):
    return [s for s in loop.statuses() if (state is None or s['state'] == state)
            and (reason is None or s.get('reason') == reason)]


# --- the controller dies ----------------------------------------------------------------

@pytest.mark.parametrize('safe_command', ['zero', 'hold'])
def test_a_killed_controller_gives_the_safe_command_after_exactly_command_timeout_samples(
        make_loop, safe_command):
    loop = make_loop(safe_command=safe_command)
    killed, back, end = 250, 500, 700
    loop.step(killed)
    loop.destroy('controller')
    loop.step(back - killed)
    loop.start('controller')                     # a new process: a fresh integrator
    loop.step(end - back)
    u = applied(loop)
    last = u[killed]                             # the dead controller's last command
    assert u[killed - 1] != last and np.all(u[killed:killed + TIMEOUT] == last)
    assert np.all(u[killed + TIMEOUT:back] == (0.0 if safe_command == 'zero' else last))
    (safe,) = statuses(loop, 'safe')
    period = 1.0 / loop.values['rate_hz']
    assert safe['t'] == pytest.approx((killed + TIMEOUT) * period, abs=1e-9)
    assert safe['u'] == u[killed + TIMEOUT] and safe['safe_command'] == safe_command
    (resumed,) = statuses(loop, 'running', 'commands back')
    assert resumed['t'] == pytest.approx(back * period, abs=1e-9)
    # the plant, the observer on the u the plant applied, and the new controller from its
    # first sample: all as the offline replay of the outage
    assert_same_run(loop.trace(), offline(loop, end, outages=[ControllerOutage(killed, back)]))


def test_command_timeout_zero_never_gives_the_safe_command(make_loop):
    loop = make_loop(command_timeout=0.0)
    loop.step(100)
    loop.destroy('controller')
    loop.step(200)
    assert not statuses(loop, 'safe') and np.all(applied(loop)[100:] == applied(loop)[100])


def test_the_watchdog_is_armed_by_the_first_command(make_loop):
    loop = make_loop(nodes=('observer', 'plant'))       # no controller ever
    loop.step(2 * TIMEOUT)
    assert loop.samples == 2 * TIMEOUT and not statuses(loop, 'safe')


# --- the observer dies -----------------------------------------------------------------

def test_an_observer_that_lags_integrates_the_u_the_plant_applied_on_every_sample(make_loop):
    # its states held for longer than estimate_timeout: meanwhile the controller answers
    # on the observer's last estimate, so its commands come before their states do
    loop = make_loop()
    integrated = []
    observer = loop.nodes['observer']
    update = observer.core.update
    observer.core.update = lambda u: (integrated.append(u), update(u))
    lag = HOLD_FROM + 10
    loop.step(100)
    loop.cut('observer', [interface.STATE], hold=True)
    loop.step(lag)
    assert integrated[-1] == applied(loop)[99]          # nothing since sample 99's state
    loop.restore('observer', [interface.STATE])
    loop.step(20)
    # Eq. 14 over the interval after sample j uses the u the plant held over it: the one
    # it had when it took sample j + 1
    u = applied(loop)
    assert integrated[-(lag + 20):] == list(u[100:100 + lag + 20])
    assert any(f & interface.FLAG_HELD_ESTIMATE for f in flags(loop).values())   # it did lag

def test_a_killed_observer_held_estimate_then_none_then_its_successor_at_exact_samples(
        make_loop):
    loop = make_loop()
    killed, back, end = 250, 400, 500
    loop.step(killed)
    loop.destroy('observer')
    loop.step(back - killed)
    loop.start('observer')
    loop.step(end - back)
    seen = flags(loop)
    source = interface.FLAG_HELD_ESTIMATE | interface.FLAG_NO_ESTIMATE
    by_sample = [seen.get(stamp(loop, k)) for k in range(end)]
    assert all(f is not None and not f & source for f in by_sample[:killed])
    # the sample it was killed on is still answered as ever: the controller completes the
    # observer's step from its estimate of the sample before (docs/theory.md §6)
    assert by_sample[killed] is not None and not by_sample[killed] & source
    # then it waits for the estimate of each state until estimate_timeout samples after
    # the last estimate: no command for those
    assert by_sample[killed + 1:killed + HOLD_FROM] == [None] * (HOLD_FROM - 1)
    # then the last estimate (of sample killed - 1) while it is at most
    # estimate_timeout + estimate_hold periods old, then none
    assert all(f & source == interface.FLAG_HELD_ESTIMATE
               for f in by_sample[killed + HOLD_FROM:killed - 1 + HOLD_FROM + HOLD_FOR + 1])
    assert all(f & source == interface.FLAG_NO_ESTIMATE
               for f in by_sample[killed + HOLD_FROM + HOLD_FOR:back])
    # the new observer's first estimate comes after the controller answered that sample
    # without one (the newest estimate it had was too old to wait for); from the next
    # sample on each state is paired with its estimate again
    assert by_sample[back] & source == interface.FLAG_NO_ESTIMATE
    assert all(f is not None and not f & source for f in by_sample[back + 1:])
    # commands never stopped for as long as the plant's watchdog waits; it held the last
    # command over the samples the controller did not answer, and applied each other
    assert not statuses(loop, 'safe')
    assert np.all(applied(loop)[killed + 1:killed + HOLD_FROM + 1] == applied(loop)[killed + 1])
    assert_held_between_commands(loop, range(1, end))


def test_a_controller_that_never_saw_an_estimate_waits_and_the_plant_is_never_safe(make_loop):
    # the estimate fallback is armed by the first estimate, the watchdog by the first command
    loop = make_loop(nodes=('controller', 'plant'))
    loop.step(2 * (HOLD_FROM + HOLD_FOR))
    assert loop.samples == 2 * (HOLD_FROM + HOLD_FOR)
    assert not loop.records[interface.CONTROLLER_STATE]
    assert not statuses(loop, 'safe') and np.all(applied(loop) == 0.0)


def test_the_plant_clips_a_command_to_its_actuator_range(make_loop):
    loop = make_loop(u_limit=1.0)
    loop.step(200)
    u, answered = applied(loop), answers(loop)
    commanded = np.array([answered[stamp(loop, j - 1)] for j in range(1, 200)])
    assert np.max(np.abs(commanded)) > 1.0              # Example 1 asks for more at first
    np.testing.assert_array_equal(u[1:200], np.clip(commanded, -1.0, 1.0))


def test_without_the_observer_the_law_runs_on_no_estimate_from_the_start(make_loop):
    loop = make_loop(use_observer=False, nodes=('controller', 'plant'))
    loop.step(300)
    assert all(f & interface.FLAG_NO_ESTIMATE for f in flags(loop).values())
    reference = offline(loop, 300)
    assert_same_run(loop.trace(), reference,
                    names=('x1', 'x2', 'x3', 'u', 'udot', 's', 'w', 'sigma'))


# --- the plant restarts -------------------------------------------------------------------

@pytest.mark.parametrize('gap, restart_after', [(300, 1.0), (1, 1.0), (1, 30.0)],
                         ids=['after restart_after', 'at once', 'at once, long restart_after'])
def test_a_restarted_plant_runs_exactly_as_a_fresh_loop(make_loop, gap, restart_after):
    # "at once": no gap in the stamps tells the new run; the plant's "run starts" does
    loop = make_loop(restart_after=restart_after)
    loop.step(300)
    loop.destroy('plant')
    loop.step(gap - 1)
    loop.start('plant')
    loop.step(400)
    first = stamp(loop, 300)                     # the new plant's first sample
    assert_same_run(loop.trace(since=first), offline(loop, 400))
    assert len(statuses(loop, 'running', 'run starts')) == 2


def test_without_its_status_an_immediate_restart_is_not_told(make_loop):
    # the check of the test above: cut plant_status and the restart goes unnoticed, so
    # observer and controller carry the old run's state into the new one
    loop = make_loop(restart_after=30.0)
    loop.step(300)
    for node in ('observer', 'controller'):
        loop.cut(node, [interface.PLANT_STATUS])
    loop.destroy('plant')
    loop.start('plant')
    loop.step(400)
    differs = np.abs(loop.trace(since=stamp(loop, 300))['u'] - offline(loop, 400)['u'])
    assert differs[0] > 1e-3


# --- a cut link -----------------------------------------------------------------------------

PLANT_SIDE = {'observer': [interface.STATE, interface.PLANT_STATUS],
              'controller': [interface.STATE, interface.PLANT_STATUS],
              'plant': [interface.CONTROLLER_STATE]}


def cut_link(loop, hold=False):
    for node, topics in PLANT_SIDE.items():
        loop.cut(node, topics, hold=hold)


def restore_link(loop):
    for node, topics in PLANT_SIDE.items():
        loop.restore(node, topics)


def fresh_first_command(loop, k, values):
    """u of a fresh observer and a fresh controller on plant sample k's state."""
    x = tuple(float(v) for v in loop.trace().x[k])
    plant, period = EXAMPLES[1](), 1.0 / values['rate_hz']
    estimate = TSMObserver(plant, observer_params(values)).estimate(0.0, x, period)
    return float(Controller(plant, controller_params(values)).step(
        0.0, x, estimate.d_hat_f, estimate.d_hat_f_dot, period).u)


def test_a_cut_link_gives_the_safe_command_and_a_new_run_after_restart_after(make_loop):
    loop = make_loop()
    cut, restored = 250, 250 + 260              # 1.04 s: longer than restart_after
    loop.step(cut)
    cut_link(loop)
    loop.step(restored - cut)
    restore_link(loop)
    loop.step(200)
    u = applied(loop)
    assert np.all(u[cut:cut + TIMEOUT] == u[cut]) and np.all(u[cut + TIMEOUT:restored] == 0.0)
    (safe,) = statuses(loop, 'safe')
    period = 1.0 / loop.values['rate_hz']
    assert safe['t'] == pytest.approx((cut + TIMEOUT) * period, abs=1e-9)
    # the first state after the cut is a new run for observer and controller: their
    # first command is a fresh pair's, applied on that very sample
    (resumed,) = statuses(loop, 'running', 'commands back')
    assert resumed['t'] == pytest.approx(restored * period, abs=1e-9)
    assert command(loop, stamp(loop, restored)) == pytest.approx(
        fresh_first_command(loop, restored, loop.values), abs=1e-9)
    assert loop.nodes['controller'].clock.origin_ns == stamp(loop, restored)


def test_after_an_outage_a_reliable_links_resent_states_and_commands_are_not_acted_on(
        make_loop):
    # the link holds what it could not deliver and re-sends it at once on restore: states
    # and commands up to 99 periods old
    loop = make_loop()
    cut, restored = 250, 350
    loop.step(cut)
    loop.cut('controller', [interface.STATE], hold=True)
    loop.step(restored - cut)
    loop.restore('controller', [interface.STATE])
    # held states of samples cut..restored-1 arrive 99..0 periods late: more than
    # max_state_age (50) late are skipped
    late = (restored - cut) - (STALE + 1)
    answered = sorted(s for s in flags(loop) if s >= stamp(loop, cut))
    assert answered[0] == stamp(loop, restored - STALE - 1)
    plant = loop.nodes['plant']
    assert plant.refused == 0      # each command answered a state at most 50 periods old
    # now the commands: cut the plant's input and let it re-send 100 of them at once
    loop.step(50)
    cut = loop.samples
    loop.cut('plant', [interface.CONTROLLER_STATE], hold=True)
    loop.step(100)
    loop.restore('plant', [interface.CONTROLLER_STATE])
    assert plant.refused == 100 - (STALE + 1)        # 99..51 periods old
    loop.step(1)
    # the freshest of them is the one held from the next sample on
    assert applied(loop)[cut + 100] == command(loop, stamp(loop, cut + 99))
    # and the controller counted the states it skipped, as its /diagnostics says
    loop.step(round(RATE_HZ))
    assert loop.diagnostics['controller'][-1]['late_total'] == late


def command(loop, ns):
    """u of the controller's (last) command answering the state stamped ``ns``."""
    return [values[0] for s, _, values in loop.records[interface.CONTROLLER_STATE] if s == ns][-1]


# --- message loss, seeded -------------------------------------------------------------------

def lossy_run(make_loop, seed, samples):
    loop = make_loop(drop_rate=0.03, drop_seed=seed)
    loop.step(samples)
    return loop, loop.trace()


def test_seeded_message_loss_repeats_exactly_and_the_loop_converges(make_loop):
    loop, first = lossy_run(make_loop, 7, 1200)
    _, again = lossy_run(make_loop, 7, 1200)
    _, other = lossy_run(make_loop, 8, 300)
    assert_same_run(again, first, atol=0.0)
    assert not np.array_equal(np.isnan(other['u']), np.isnan(first['u'][:300]))
    dropped = {name: node.loss.dropped for name, node in loop.nodes.items()}
    assert all(count > 0 for count in dropped.values()), dropped
    # the plant holds a command until a newer one reaches it: on each sample it holds the
    # command answering the sample before, or (that one lost, or none made) what it held
    u, answered = applied(loop), answers(loop)
    for j in range(1, u.size):
        assert u[j] in (u[j - 1], answered.get(stamp(loop, j - 1))), j
    assert np.all(np.abs(u) <= loop.values['u_max'])
    unanswered = np.isnan(first['u'])
    assert 0 < unanswered.sum() < 0.2 * unanswered.size
    norm = np.linalg.norm(first.x, axis=1)
    assert np.all(norm[first.t >= 4.5] < 3e-2)


# --- a stall of the whole host -------------------------------------------------------------

@pytest.mark.parametrize('periods', [2, 10])
def test_a_stall_is_integrated_by_the_plant_and_capped_at_max_interval_by_the_loop(
        make_loop, periods):
    loop = make_loop()
    loop.step(300)
    loop.stall(periods)            # nothing runs for that long, then sample 300
    loop.step(100)
    assert stamp(loop, 300) - stamp(loop, 299) == periods * loop.period_ns
    trace = loop.trace()
    ours = np.column_stack([trace['x1'], trace['x2'], trace['x3'], trace['u']])
    np.testing.assert_allclose(ours, stalled_run(loop.values, 300, periods * loop.period_ns, 401),
                               rtol=0, atol=1e-9)


def test_the_controller_tells_each_fallback_on_its_logger_and_goes_on(make_loop, capfd):
    # the real rclpy logger (it refuses a second severity from one call site): the silence
    # is told with warnings, the return with an info line more than a second of stamps after
    loop = make_loop()
    second = round(RATE_HZ)
    loop.step(50)
    loop.destroy('observer')
    loop.step(2 * second)
    loop.start('observer')
    loop.step(second + 10)
    err = capfd.readouterr().err
    assert 'holding its last estimate' in err and 'running without the estimate' in err
    assert 'estimates are back: the law uses the observer again' in err
    by_sample = flags(loop)
    assert by_sample[stamp(loop, loop.samples - 1)] & (
        interface.FLAG_HELD_ESTIMATE | interface.FLAG_NO_ESTIMATE) == 0
