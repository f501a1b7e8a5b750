"""A reader that is not the loop stops for 2 s: the loop goes on, the reader loses what
it must and the bag says so.  The recorder of the main job is stopped with SIGSTOP mid-run and
continued; the loop is judged by the plant's own counts at its end (its latched ``ended``
status, which a lagging recorder still gets, where it may miss /diagnostics), the loss by that
status against the bag."""
import json
import os
import signal

import pytest

from .harness import RATE_HZ, background_job, children_of, cmdline, wait_for

pytestmark = pytest.mark.integration

STOP_AT, STOPPED_FOR, DURATION = 2.0, 2.0, 6.0    # s of the plant's model time
# a loop that waited for the stopped reader would lose the stop's samples, a third of the
# run; the recorder, best-effort on the streams, costs the loop nothing when it resumes (the
# figure is bench.sh starts --stop-recorder's): the bound lies far from both, for slow hosts
MAX_UNANSWERED = 0.05


def test_the_loop_goes_on_while_its_recorder_is_stopped_for_two_seconds(tmp_path):
    out = tmp_path / 'out'
    job, _, model = background_job(out, '--duration', f'{DURATION:g}')
    recorder = None
    try:
        wait_for(lambda: model.seconds() >= STOP_AT, 120, f'{STOP_AT:g} s of the run')
        (recorder,) = [pid for pid in children_of(job.pid) if 'recorder_node' in cmdline(pid)]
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
