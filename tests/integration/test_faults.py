"""Faults with real processes: a killed controller, a killed observer, a restarted plant.
The actuator never sees garbage, the plant says what it does, the loop recovers."""
import math
import os
import re
import signal
import time

import numpy as np
import pytest
from std_msgs.msg import String

from nftsmc_bringup.alignment import decode_records, trace_from_records
from nftsmc_bringup.monitor import Spinner
from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_core.params import for_example
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate
from nftsmc_ros import interface as io

from .harness import (RATE_HZ, HostTooBusy, assert_converged, judged_stamps,
                      not_converged_at_end, offline_run, realtime_values, samples_in,
                      wait_for)

pytestmark = pytest.mark.integration


class StatusWatch:
    """The plant's latched plant_status messages, as this test process receives them."""

    def __init__(self, loop):
        self.node = loop.context and __import__('rclpy').create_node('status_watch',
                                                                     context=loop.context)
        self.seen = []
        self.node.create_subscription(String, io.PLANT_STATUS,
                                      lambda m: self.seen.append(io.read_status(m.data)),
                                      io.CONFIG_QOS)
        self.spinner = Spinner(self.node)

    def states(self):
        return [s['state'] for s in self.seen]

    def close(self):
        self.spinner.stop()
        self.node.destroy_node()


def kill(process):
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def node_process(loop, name):
    (process,) = [p for p in loop.processes if name in ' '.join(map(str, p.args))
                  and p.poll() is None]
    return process


def converged_again(loop, values):
    """(trace, why the loop is not in BAND over its last 2 s of commands, or None)."""
    records = loop.monitor.records()
    trace = trace_from_records(records, values)
    answered = np.isfinite(trace['u'])
    return trace, not_converged_at_end(trace, records, values, only=answered)


def outages(seen):
    """[(safe status, the running status that ended it or None)] in order."""
    pairs = []
    for i, status in enumerate(seen):
        if status['state'] == 'safe':
            after = next((s for s in seen[i + 1:] if s['state'] == 'running'), None)
            pairs.append((status, after))
    return pairs


def run_then_kill(loop, duration, executable):
    """Start the loop for ``duration`` s, SIGKILL ``executable`` after 3 s; the plant and
    the wall-clock ns just before the kill.

    restart_after is 5 s, not 1 s: on the slow host the replacement process's start (its
    imports take a core for seconds) once starved the controller for over 1 s, which then
    started a new run.  The plant runs on; no gap of its stamps is meant to reset here."""
    loop.start_loop('-p', f'duration:={duration}', '-p', 'restart_after:=5.0')
    plant = loop.processes[-1]
    wait_for(lambda: loop.monitor.count(io.STATE) >= samples_in(3.0), 60, '3 s of loop')
    killed = time.time_ns()
    kill(node_process(loop, executable))
    return plant, killed


class FlagWatch:
    """(stamp, flags) of the diagnostics the monitor has received, each decoded once."""

    def __init__(self, loop):
        self.raw, self.rows = loop.monitor.raw[io.DIAGNOSTICS], []

    def _update(self):
        new = self.raw[len(self.rows):]          # the monitor only appends
        self.rows += [(stamp, int(v[5])) for stamp, _, v in
                      decode_records({io.DIAGNOSTICS: new})[io.DIAGNOSTICS]]

    def seen_since(self, ns, test):
        """Whether a sample stamped at or after ``ns`` had flags for which ``test`` holds."""
        self._update()
        return any(stamp >= ns and test(f) for stamp, f in self.rows)

    def in_order(self):
        """Every (stamp, flags) received so far, in stamp order."""
        self._update()
        return sorted(self.rows)


def test_killed_controller_safe_command_then_a_new_controller_takes_over(loop):
    status = StatusWatch(loop)
    try:
        plant, _ = run_then_kill(loop, 14.0, 'controller_node')
        # no new controller until the plant has been safe for a while (not a short stall)
        wait_for(lambda: status.seen[-1]['state'] == 'safe'
                 and loop.monitor.count(io.STATE) - samples_in(3.0) > samples_in(1.0), 20,
                 'the plant to stay safe without a controller')
        loop.start_node('controller', '-p', 'restart_after:=5.0')
        wait_for(lambda: status.seen[-1]['state'] == 'running'
                 and status.seen[-1].get('reason') == 'commands back', 60,
                 'commands to come back')
        wait_for(lambda: plant.poll() is not None, 60, 'the run to end')
    finally:
        status.close()
    # the outage is the longest safe period (a stall on this machine can make a short one)
    safe, resumed = max(outages(status.seen), key=lambda pair: pair[1]['t'] - pair[0]['t'])
    # noticed after command_timeout: 50 samples sent unanswered, whatever the host did
    # meanwhile; counted from the last command the monitor got, so 49 if it came a period
    # late, 51-52 if the kill cut the last one or two off before the plant got them (two in
    # flight when commands run two periods late: CI saw 52); in wall time not
    # before 0.9 of 50 periods and, if the plant's timer kept time, within 50 periods plus
    # the wake-up slack (a stall of the plant once stretched them to 1.27 s)
    records = loop.monitor.records()
    model_time = {stamp: v[2] for stamp, _, v in records[io.DISTURBANCE]}
    last = max(model_time[stamp] for stamp, _, _ in records[io.DIAGNOSTICS]
               if model_time.get(stamp, math.inf) < safe['t'])
    sent = sorted(t for t in model_time.values() if last < t < safe['t'] - 1e-9)
    assert 49 <= len(sent) <= 52, (len(sent), safe)
    timeout_ms = 50 * 1000.0 / RATE_HZ
    assert 0.9 * timeout_ms <= safe['silent_ms'], safe
    if max(np.diff([last, *sent, safe['t']])) <= realtime_values()['max_interval'] / RATE_HZ:
        assert safe['silent_ms'] <= timeout_ms + 20.0, safe
    assert safe['safe_command'] == 'zero' and safe['u'] == 0.0
    assert resumed['t'] - safe['t'] > 1.0
    assert 'applying the safe command zero' in loop.log('plant')
    assert 'commands are back' in loop.log('plant')
    run_start = np.median([stamp - v[2] * 1e9 for stamp, _, v in records['disturbance']])
    held = [v[1] for stamp, _, v in records['disturbance']
            if safe['t'] + 0.002 < (stamp - run_start) / 1e9 < resumed['t'] - 0.002]
    assert len(held) > samples_in(0.5) and all(u == 0.0 for u in held), 'u not zero while safe'
    trace, why = converged_again(loop, realtime_values())
    # the observer integrated the u = 0 the plant applied, not the dead controller's last u
    # (about 0.6 at 3 s: b = 1, so d̂ would be off by that much more than in a normal run,
    # whose mean error depends on the rate: 0.06 offline at 1 kHz, 0.25 at 250 Hz). The same
    # outage offline, u = 0 from 3 s: 0.28 at 250 Hz, and 0.75 with the dead controller's u
    t = trace.t - trace.t[0]
    late_in_outage = (t > safe['t'] + 0.5) & (t < resumed['t'] - 0.002)
    error = np.abs(trace['d_hat_f'] - trace['d'])[late_in_outage]
    normal = offline_run()
    normal_error = np.mean(np.abs(normal['d_hat_f'] - normal['d'])[normal.t > 2.0])
    assert error.size > samples_in(0.2) and np.nanmean(error) < normal_error + 0.15, \
        (np.nanmean(error), normal_error)
    assert 'integrating u = 0' in loop.log('observer')
    assert np.all(np.abs(trace['u'][np.isfinite(trace['u'])]) <= for_example(1)['u_max'])
    assert_converged(why, 'the loop did not converge again')


def test_killed_observer_held_estimate_then_no_observer_then_recovery(loop):
    status = StatusWatch(loop)
    try:
        # judged from the flags of the samples after the kill: a stall of the loop before
        # it can make a fallback of its own (seen on a slow host: 82 periods without a
        # state), and the fallback's log lines are throttled to one a second
        plant, killed = run_then_kill(loop, 12.0, 'observer_node')
        watch = FlagWatch(loop)
        wait_for(lambda: watch.seen_since(killed, lambda f: f & io.FLAG_NO_ESTIMATE), 10,
                 'the controller to drop the estimate')
        restarted = time.time_ns()
        loop.start_node('observer', '-p', 'restart_after:=5.0')
        wait_for(lambda: watch.seen_since(restarted, lambda f: not f & (
            io.FLAG_NO_ESTIMATE | io.FLAG_HELD_ESTIMATE)), 60, 'the estimates to come back')
        wait_for(lambda: plant.poll() is not None, 60, 'the run to end')
    finally:
        status.close()
    log = loop.log('controller')
    # a stall of the host across the whole hold window leaves nothing to hold: the first
    # estimate the controller then misses is already too old (CI saw 252 periods)
    first = re.search(r'no estimate for (\d+) periods', log)
    values = realtime_values()
    window = values['estimate_timeout'] + values['estimate_hold']
    if first and int(first.group(1)) > window and 'holding its last estimate' not in log:
        raise HostTooBusy(f'the controller first missed the estimate {first.group(1)} '
                          f'periods late, past the hold window of {window:g}: a stall of '
                          'the host skipped the held phase')
    for said in ('holding its last estimate', 'running without the estimate',
                 'estimates are back'):
        assert said in log, said
    # a stall now and then may hold the estimate briefly; flapping was ~100 times a run
    assert log.count('holding its last estimate') <= 6, 'the fallback flapped in normal running'
    # commands kept coming while the observer was down: the plant never went safe for long
    assert all(after and after['t'] - safe['t'] < 0.2 for safe, after in outages(status.seen))
    rows = watch.in_order()
    after_kill = [row for row in rows if row[0] >= killed]
    none_at = next(stamp for stamp, f in after_kill if f & io.FLAG_NO_ESTIMATE)
    held_at = None                 # start of the run of held estimates that led to it
    for stamp, f in after_kill:
        if stamp >= none_at:
            break
        held_at = (held_at or stamp) if f & io.FLAG_HELD_ESTIMATE else None
    assert held_at is not None, 'no held estimate before running without one'
    # held from estimate_timeout (10) to estimate_timeout + estimate_hold (60) periods
    held_for = (none_at - held_at) / 1e9 * RATE_HZ
    assert 48.0 <= held_for <= 53.0, held_for
    # recovered: over the last second the estimate was the observer's again; a stall may
    # hold it for a few periods there too, as in normal running (seen: 5 samples at 1 kHz),
    # judged outside the recoveries of timing faults (CI saw 65 of 250 held on a host that
    # broke the timing 65 times in the last 2 s)
    judged = judged_stamps(loop.monitor.records(), values)
    last = [f for stamp, f in rows[-samples_in(1.0):] if stamp in judged]
    if len(last) < samples_in(0.5):
        raise HostTooBusy(f'{len(last)} of the last {samples_in(1.0)} samples outside the '
                          'recoveries of timing faults: too few to tell')
    assert not any(f & io.FLAG_NO_ESTIMATE for f in last), 'still running without estimates'
    assert sum(bool(f & io.FLAG_HELD_ESTIMATE) for f in last) <= 0.02 * len(last), 'held'
    _, why = converged_again(loop, values)
    assert_converged(why, 'the loop did not converge again')


@pytest.mark.parametrize('told_by', ['gap', 'plant_status'])
def test_restarted_plant_starts_a_clean_run_in_observer_and_controller(loop, told_by):
    # use_observer false: the controller's first command then depends on its own state only.
    # plant_status: restart_after is made so long that no gap in the stamps can tell the
    # new run; the plant's "run starts" status must
    restart_after = '1.0' if told_by == 'gap' else '30.0'
    loop.start_loop('-p', 'duration:=3.0', '-p', 'use_observer:=false',
                    '-p', f'restart_after:={restart_after}')
    first = loop.processes[-1]
    wait_for(lambda: first.poll() is not None, 60, 'the first run to end')
    ends = max(stamp for stamp, _, _ in loop.monitor.records()['state'])
    if told_by == 'gap':       # silent for longer than restart_after (1 s)
        time.sleep(max(0.0, 1.2 - (time.time_ns() - ends) / 1e9))
    loop.start_node('plant', '-p', 'duration:=7.0', '-p', 'wait_for_subscribers:=3')
    second = loop.processes[-1]
    wait_for(lambda: second.poll() is not None, 60, 'the second run to end')
    for node in ('observer', 'controller'):
        text = loop.log(node)
        assert f'{node} reset' in text
        by_gap = 'new plant run (no state sample for more than restart_after' in text
        by_status = 'new plant run (plant_status: run ' in text
        if told_by == 'gap':       # whichever comes first: the status or the first sample
            assert by_gap != by_status, text
        else:
            assert by_status and not by_gap, text
    records = {topic: [r for r in rows if r[0] > ends]
               for topic, rows in loop.monitor.records().items()}
    values = realtime_values(use_observer=False)
    trace = trace_from_records(records, values)
    # the new run starts from scratch: the paper's x(0) again ...
    np.testing.assert_allclose(trace.x[0], simulate(EXAMPLES[1](), values, duration=0.01).x[0],
                               rtol=0, atol=1e-12)
    # ... and the first estimate and the first command of the new run are a fresh observer's
    # and a fresh controller's on that sample's state (z(0) = x3, s_o = 0, d̂_f = 0; no
    # integrator state, no windup carried over). They need not be of sample 0: a reader
    # that matches a new writer late misses its first samples (volatile QoS)
    period = 1.0 / values['rate_hz']
    (estimated,), (answered,) = (np.flatnonzero(np.isfinite(trace[name]))[:1]
                                 for name in ('d_hat_f', 'u'))
    # within 0.25 s of the run's start (matched late on the slow host: sample 27, 0.108 s)
    assert max(estimated, answered) < samples_in(0.25)
    fresh = TSMObserver(EXAMPLES[1](), values).estimate(0.0, tuple(trace.x[estimated]), period)
    for name in ('s_o', 'd_hat', 'd_hat_f'):
        assert trace[name][estimated] == pytest.approx(float(getattr(fresh, name)), abs=1e-9)
    first = Controller(EXAMPLES[1](), values).step(0.0, tuple(trace.x[answered]), 0.0, 0.0,
                                                    period)
    assert trace['u'][answered] == pytest.approx(float(first.u), abs=1e-9)
    # and the run goes as a fresh one does (without the observer d stays uncompensated)
    reference = simulate(EXAMPLES[1](), values, duration=7.0)
    assert np.nanmax(np.abs(trace['u'])) <= 1.2 * np.max(np.abs(reference['u']))
    band = 2.0 * np.linalg.norm(reference.x[-samples_in(2.0):], axis=1).max()
    why = not_converged_at_end(trace, records, values, band=band)
    assert_converged(why)
