"""The README's main job as real processes, its controller deactivated and activated again
with ``nftsmc lifecycle`` while it runs; judged from the bag, by samples.  The exact samples
and the offline replay are tested on a driven clock (tests/ros/test_lifecycle.py)."""
import json
import os
import signal
import subprocess

import numpy as np
import pytest

from nftsmc_analysis.recording import load_run
from nftsmc_ros import interface

from .harness import RATE_HZ, background_job, main_job, wait_for

pytestmark = pytest.mark.integration

STOP_AT, STOPPED_FOR = 2.0, 1.0     # s of the plant's model time; Ctrl-C ends the job


def lifecycle(env, *args):
    # a generous --timeout: discovery of a new participant is slow on a loaded host
    return subprocess.run(main_job('lifecycle', 'controller', *args, '--timeout', '60'), env=env,
                          capture_output=True, text=True, timeout=120)


def test_nftsmc_lifecycle_deactivates_and_activates_the_controller_of_a_running_main_job(
        tmp_path):
    out = tmp_path / 'out'
    job, env, model = background_job(out, '--duration', '600')
    try:
        wait_for(lambda: model.seconds() >= STOP_AT, 120, f'{STOP_AT:g} s of the run')
        got = lifecycle(env, 'get')
        assert got.returncode == 0 and got.stdout.strip() == '/controller: active', got
        stopped = lifecycle(env, 'deactivate')
        assert stopped.returncode == 0, stopped.stderr
        assert stopped.stdout.strip() == '/controller: deactivate: active -> inactive'
        resumed_from = model.seconds() + STOPPED_FOR
        wait_for(lambda: model.seconds() >= resumed_from, 120, 'a second without control')
        back = lifecycle(env, 'activate')
        assert back.returncode == 0, back.stderr
        again = lifecycle(env, 'activate')            # not from active: refused, exit 2
        assert again.returncode == 2 and 'refused activate: it is active' in again.stderr
        after = model.seconds() + 1.0
        wait_for(lambda: model.seconds() >= after, 120, 'a second of control again')
        job.send_signal(signal.SIGINT)                # the end of the run, analysed
        stdout, stderr = job.communicate(timeout=180)
    finally:
        model.close()
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
    assert job.returncode == 130, stderr
    run = load_run(out / 'bag')
    marks = [(c['node'], c['transition'], c['k']) for c in run.transitions]
    (deactivated, activated) = [k for node, _, k in marks if node == 'controller']
    assert [t for node, t, _ in marks if node == 'controller'] == ['deactivate', 'activate']
    stamps = sorted({s for s, _, _ in run.records[interface.STATE]})
    answered = {s for s, _, _ in run.records[interface.CONTROLLER_STATE]}
    # no state stamped after its deactivation was answered until it was active again, but
    # for those still in flight when it was activated (stamped just before, taken after):
    # none older than max_state_age (50 periods) is ever answered
    late_in_gap = [k for k in range(deactivated, activated) if stamps[k] in answered]
    assert all(k >= activated - 50 for k in late_in_gap), late_in_gap
    assert activated - deactivated >= STOPPED_FOR * RATE_HZ
    # the plant applied the safe command (zero) from a sample of that gap on, not
    # command_timeout samples after it, and got commands back after the activation
    statuses = run.statuses
    (safe,) = [s for s in statuses if s.get('reason') == 'controller inactive']
    assert safe['reason'] == 'controller inactive' and safe['u'] == 0.0
    t = run.trace.t
    assert t[deactivated] <= safe['t'] < t[activated]
    # the return that follows this stop (an outage earlier in the run has its own)
    commands_back = next(s for s in statuses if s.get('reason') == 'commands back'
                         and s['t'] >= safe['t'])
    assert commands_back['t'] >= t[max(activated - 50, deactivated)]   # (in flight: above)
    held = [values[1] for _, _, values in run.records[interface.DISTURBANCE]     # u, at t
            if safe['t'] <= values[2] < commands_back['t']]
    assert len(held) > 0.5 * STOPPED_FOR * RATE_HZ and not any(held)
    # from the activation on, the controller answers again
    assert np.mean([s in answered for s in stamps[activated + 1:]]) > 0.9
    document = json.loads((out / 'metrics.json').read_text())
    assert [c['transition'] for c in document['lifecycle_transitions']
            if c['node'] == 'controller'] == ['deactivate', 'activate']
