"""A reader that is not the loop stops for 2 s: the loop keeps its rate, the reader loses what
it must and the bag says so.  The recorder of the main job is stopped with SIGSTOP mid-run and
continued; the loop is judged by the plant's own counts at its end (its latched ``ended``
status, which a lagging recorder still gets, where it may miss /diagnostics), the loss by that
status against the bag."""
import json
import os
import signal
import subprocess

import pytest

from .harness import RATE_HZ, ModelTime, job_environment, main_job, wait_for

pytestmark = pytest.mark.integration

STOP_AT, STOPPED_FOR, DURATION = 2.0, 2.0, 6.0    # s of the plant's model time
MAX_UNANSWERED = 0.01


def recorder_pid(job, out):
    """The recorder child of the main job ``job`` writing into ``out``."""
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/cmdline', 'rb') as stream:
                argv = stream.read().split(b'\0')
            with open(f'/proc/{entry}/stat') as stream:
                parent = int(stream.read().rsplit(')', 1)[1].split()[1])
        except OSError:
            continue
        if parent == job.pid and any(b'recorder_node' in arg for arg in argv) \
                and any(str(out).encode() in arg for arg in argv):
            return int(entry)
    raise AssertionError('no recorder process of the main job')


def test_a_recorder_stopped_for_two_seconds_costs_the_loop_nothing(tmp_path):
    out = tmp_path / 'out'
    env = job_environment()
    model = ModelTime(int(env['ROS_DOMAIN_ID']))
    job = subprocess.Popen(main_job('run', '--duration', f'{DURATION:g}', '--rate',
                                    f'{RATE_HZ:g}', '--out', str(out)),
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)
    recorder = None
    try:
        wait_for(lambda: model.seconds() >= STOP_AT, 120, f'{STOP_AT:g} s of the run')
        recorder = recorder_pid(job, out)
        os.kill(recorder, signal.SIGSTOP)
        resume_at = model.seconds() + STOPPED_FOR
        wait_for(lambda: model.seconds() >= resume_at, 120, 'two seconds of the run')
        os.kill(recorder, signal.SIGCONT)
        recorder = None
        stdout, stderr = job.communicate(timeout=180)
    finally:
        model.close()
        if recorder is not None:
            os.kill(recorder, signal.SIGCONT)
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
    assert job.returncode == 0, stderr
    document = json.loads((out / 'metrics.json').read_text())
    # the plant's own count at its end (its last /diagnostics may be among what was lost)
    (ended,) = [s for s in document['plant_status'] if s['state'] == 'ended']
    assert ended['samples'] > 0.9 * DURATION * RATE_HZ
    assert ended['unanswered'] < MAX_UNANSWERED * ended['samples'], ended
    assert not [s for s in document['plant_status'] if s['state'] == 'safe']
    # what the bag lacks of what the plant published is said, in the analysis's notes
    recorded = document['bag']['messages']['state']
    assert recorded <= ended['samples']
    if recorded < ended['samples']:
        assert any(f'the bag holds {recorded} of the {ended["samples"]} states' in note
                   for note in document['bag']['notes']), document['bag']['notes']
