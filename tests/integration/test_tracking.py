"""Tracking with the real processes (docs/theory.md §9): a setpoint sent with ``nftsmc
setpoint`` while the realtime main job runs is tracked, recorded and marked by the analysis
(lockstep tracking a sine equals the offline run: test_loop.py).  The test runs in its own
ROS domain and kills what it starts."""
import json
import os
import signal
import subprocess

import numpy as np
import pytest

from nftsmc_analysis.recording import load_run, setpoints

from .harness import background_job, main_job, wait_for

pytestmark = pytest.mark.integration


def test_a_setpoint_sent_to_the_running_main_job_is_tracked_recorded_and_marked(tmp_path):
    out = tmp_path / 'out'
    job, env, model = background_job(out, '--duration', '60', 'reference=topic')
    try:
        wait_for(lambda: model.seconds() >= 0.5, 120, 'the run to start')
        sent = subprocess.run(main_job('setpoint', '0.5'), env=env, capture_output=True,
                              text=True, timeout=60)
        assert sent.returncode == 0, sent.stderr
        after = model.seconds()
        wait_for(lambda: model.seconds() >= after + 5.5, 120, 'five seconds after it')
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
    assert taken[0]['t'] >= 0.5
    # within 1e-2 of it within 5 s (τ = 0.5 s: the filter has 1 % of the step left then;
    # the run itself settles from its x(0) by 4.6 s)
    since = t >= max(taken[0]['t'] + 5.0, 4.6)
    assert since.sum() > 100 and np.nanmax(np.abs(x1[since] - 0.5)) < 1e-2
    document = json.loads((out / 'metrics.json').read_text())
    assert [s['level'] for s in document['setpoints']] == [0.5]
