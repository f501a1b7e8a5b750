"""Tracking with the real processes (docs/theory.md §9): lockstep with a sine is the offline
run to 1e-9, from the bag the main job recorded; a setpoint sent with ``nftsmc setpoint``
while the realtime main job runs is tracked, recorded and marked by the analysis.  Each
test runs in its own ROS domain and kills what it starts."""
import json
import os
import signal
import subprocess

import numpy as np
import pytest

from nftsmc_analysis.recording import load_run, setpoints
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate

from .harness import background_job, main_job, run_main_job, wait_for

pytestmark = pytest.mark.integration

SINE = {'reference': 'sine', 'reference_amplitude': 0.5, 'reference_frequency': 0.5}


def test_lockstep_tracks_a_sine_as_the_offline_simulator_within_1e_9(tmp_path):
    out, _ = run_main_job(tmp_path, '--mode', 'lockstep', '--duration', '2',
                          *(f'{k}={v}' for k, v in SINE.items()))
    document = json.loads((out / 'metrics.json').read_text())
    assert document['reference']['max_state_deviation'] <= 1e-9
    data = np.genfromtxt(out / 'trace.csv', delimiter=',', names=True)
    offline = simulate(EXAMPLES[1](), validate({**for_example(1), **SINE}), duration=2.0)
    for name in ('r', 'e1', 'u'):
        np.testing.assert_allclose(data[name], offline[name], rtol=0, atol=1e-9, err_msg=name)
    assert np.ptp(data['r']) > 0.9               # the sine, not the regulator's 0


def test_a_setpoint_sent_to_the_running_main_job_is_tracked_recorded_and_marked(tmp_path):
    out = tmp_path / 'out'
    job, env, model = background_job(out, '--duration', '60', 'reference=topic')
    try:
        wait_for(lambda: model.seconds() >= 2.0, 120, 'the run to start')
        sent = subprocess.run(main_job('setpoint', '0.5'), env=env, capture_output=True,
                              text=True, timeout=60)
        assert sent.returncode == 0, sent.stderr
        after = model.seconds()
        wait_for(lambda: model.seconds() >= after + 6.0, 120, 'six seconds after it')
        job.send_signal(signal.SIGINT)
        job.communicate(timeout=120)
    finally:
        model.close()
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
    run = load_run(out / 'bag')
    taken = setpoints(run)
    assert [s['level'] for s in taken] == [0.5]
    t, x1 = run.trace.t, run.trace['x1']
    assert taken[0]['t'] >= 2.0
    # within 1e-2 of it within 5 s (τ = 0.5 s: the filter has 1 % of the step left then)
    since = t >= taken[0]['t'] + 5.0
    assert since.sum() > 100 and np.nanmax(np.abs(x1[since] - 0.5)) < 1e-2
    document = json.loads((out / 'metrics.json').read_text())
    assert [s['level'] for s in document['setpoints']] == [0.5]
