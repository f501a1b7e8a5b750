"""The stack as real processes, judged on what a slow host cannot break: the README's main
job closes the loop, converges below a loose band, tracks a setpoint sent to it and stops
cleanly on Ctrl-C; lockstep tracking a sine equals the offline simulator; the composed mode
runs to its end.  Behaviour and control quality are tested exactly on a driven clock
(tests/ros).  Each test runs in its own ROS domain and kills what it starts."""
import json
import os
import signal
import subprocess

import numpy as np
import pytest

from nftsmc_analysis.recording import load_run, setpoints
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import SIGNALS, simulate

from .harness import (background_job, children_of, cmdline, main_job, not_converged,
                      run_main_job, wait_for)

pytestmark = pytest.mark.integration

DEADLINE = 5.0       # s: the offline run settles into 3e-2 by 3.9 s, into LOOSE by 2.3 s
SINE = {'reference': 'sine', 'reference_amplitude': 0.5, 'reference_frequency': 0.5}


def read_trace_csv(path):
    with open(path) as stream:
        header = stream.readline().strip().split(',')
    return header, np.loadtxt(path, delimiter=',', skiprows=1)


def test_the_main_job_closes_the_loop_tracks_a_setpoint_and_stops_cleanly_on_ctrl_c(tmp_path):
    # the README's main job (Example 1, four processes, recorded and analysed) at RATE_HZ,
    # sent a setpoint with `nftsmc setpoint` (docs/theory.md §9), stopped by Ctrl-C once
    # the plant's own clock is past the deadline and five seconds past the setpoint
    out = tmp_path / 'out'
    job, env, model = background_job(out, '--duration', '60', 'reference=topic')
    try:
        wait_for(lambda: model.seconds() >= 0.5, 120, 'the run to start')
        sent = subprocess.run(main_job('setpoint', '0.5'), env=env, capture_output=True,
                              text=True, timeout=60)
        assert sent.returncode == 0, sent.stderr
        until = max(DEADLINE + 1.0, model.seconds() + 5.5)
        wait_for(lambda: model.seconds() >= until, 120, 'the run to pass the deadline')
        children = children_of(job.pid)
        recorder = [pid for pid in children if 'recorder_node' in cmdline(pid)]
        assert len(children) == 4 and len(recorder) == 1
        job.send_signal(signal.SIGINT)           # the job alone, not its process group
        stdout, stderr = job.communicate(timeout=120)
    finally:
        model.close()
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
    assert job.returncode == 130, stderr
    assert not any(alive(pid) for pid in children)
    document = json.loads((out / 'metrics.json').read_text())
    assert document['node_exit_codes'] == {'plant': 0, 'observer': 0, 'controller': 0,
                                           'recorder': 0}
    # the interrupted run's bag was closed with its metadata, and analysed
    assert (out / 'bag' / 'metadata.yaml').is_file()
    for name in ('trace.csv', 'fig1_states.png', 'observer_ex1.png'):
        assert (out / name).is_file(), name
    run = load_run(out / 'bag')
    answered = np.isfinite(run.trace['u'])
    assert answered.mean() > 0.5, 'the loop did not close'
    assert np.all(np.abs(run.trace['u'][answered]) <= for_example(1)['u_max'])
    assert not_converged(run.trace, DEADLINE) is None, stdout
    # the setpoint: taken, recorded, marked; x1 within 1e-2 of it within 5 s (τ = 0.5 s:
    # the filter has 1 % of the step left then)
    taken = setpoints(run)
    assert [s['level'] for s in taken] == [0.5]
    assert [s['level'] for s in document['setpoints']] == [0.5]
    since = run.trace.t >= taken[0]['t'] + 5.0
    assert since.sum() > 100 and np.nanmax(np.abs(run.trace['x1'][since] - 0.5)) < 1e-2


def test_lockstep_reproduces_the_offline_simulator_within_1e_9(tmp_path):
    # tracking a sine (docs/theory.md §9): the law's error system, the reference on its own
    # topic and in the bag, all to 1e-9 (regulation, r = 0, is the same on a driven clock:
    # tests/ros)
    out, stdout = run_main_job(tmp_path, '--mode', 'lockstep', '--duration', '2',
                               *(f'{k}={v}' for k, v in SINE.items()))
    header, data = read_trace_csv(out / 'trace.csv')
    reference = simulate(EXAMPLES[1](), validate({**for_example(1), **SINE}), duration=2.0)
    assert data.shape == (reference.t.size, len(SIGNALS) + 1)
    for j, name in enumerate(header):
        expected = reference.t if name == 't' else reference[name]
        np.testing.assert_allclose(data[:, j], expected, rtol=0, atol=1e-9, err_msg=name)
    assert np.ptp(data[:, header.index('r')]) > 0.9          # the sine, not the regulator's 0
    document = json.loads((out / 'metrics.json').read_text())
    assert document['reference']['max_state_deviation'] <= 1e-9
    # the trace came from the bag the main job recorded, and is next to it
    assert (out / 'bag' / 'metadata.yaml').is_file() and 'bag/ (rosbag2, MCAP)' in stdout


def alive(pid):
    try:
        with open(f'/proc/{pid}/stat') as stream:
            return stream.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def test_the_composed_job_runs_to_its_end_and_converges(tmp_path):
    out, stdout = run_main_job(tmp_path, '--composed', '--duration', f'{DEADLINE + 1.0:g}')
    document = json.loads((out / 'metrics.json').read_text())
    assert document['node_exit_codes'] == {'loop': 0, 'recorder': 0}
    assert (out / 'loop.log').is_file() and not (out / 'plant.log').exists()
    run = load_run(out / 'bag')
    assert np.isfinite(run.trace['u']).mean() > 0.5, 'the loop did not close'
    assert not_converged(run.trace, DEADLINE) is None, stdout
