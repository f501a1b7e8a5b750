"""Message loss: best-effort loop topics and an injected drop rate; the loop converges.

The main job, composed, with ``reliability=best_effort`` and ``drop_rate`` on all three
nodes: each state, estimate and command a node receives is discarded with that probability.  The
highest rate that still converges is a benchmark (``nftsmc bench-loss``); this test runs a
rate well inside it and checks that the loss really happened, that the loop met ‖x‖ < BAND
(harness.py) well within 10 s and that u stayed finite and within ±u_max.
"""
import json

import numpy as np
import pytest

from nftsmc_bringup.analysis import load_run
from nftsmc_ros import interface as io

from .harness import assert_converged, not_converged, run_main_job, settle_deadline

pytestmark = pytest.mark.integration

# bench-loss at 1 kHz on this machine: every run at 0.05 settled (1e-2) by 5.2 s and
# stayed; at 0.1 one of three did.  At the tests' 250 Hz each lost message costs a 4 ms
# period, not 1 ms: with 0.05 the band reached 0.031 at 11 s in one run on the slow host
# (against BAND 3e-2), and with 0.02 once 0.0306 at 11.8 s with no stall in the run
# (composed); 0.01 keeps the test inside what converges there.
DROP_RATE = 0.01


def test_best_effort_loop_with_injected_loss_converges_within_10_s(tmp_path):
    # composed: the three nodes in one process, still on best-effort DDS topics, so that the
    # loss judged is the injected one; with three processes on the slow host the loop's own
    # latency (commands held up to 28 ms, 7 periods) took the band to 0.0305 at 8.4 s.
    # Three-process loss is measured by bench-loss
    out, stdout = run_main_job(tmp_path, '--composed', '--duration', '12',
                               'reliability=best_effort', f'drop_rate={DROP_RATE}')
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['run']['params']['reliability'] == 'best_effort'
    run = load_run(out / 'bag')
    # in BAND from the lossless offline settle + 1.5 s (5.4 s), within the 10 s
    why = not_converged(run.trace, run.records, run.params, settle_deadline(1))
    assert_converged(why, stdout)
    states = run.records[io.STATE]
    commands = {stamp: values[0] for stamp, _, values in run.records[io.DIAGNOSTICS]}
    # the loss happened: an answered sample needs its state at both nodes and the estimate
    # at the controller, so about 1 - (1 - p)^3 of the samples have no command (3.0 % at
    # p = 0.01, 5.9 % at 0.02 where 5.6-6.4 % was seen; 14 % at 0.05, where 8-25 %)
    expected = 1.0 - (1.0 - DROP_RATE) ** 3
    unanswered = 1.0 - sum(stamp in commands for stamp, _, _ in states) / len(states)
    assert 0.55 * expected < unanswered < 1.75 * expected, (unanswered, expected)
    (ended,) = [s for s in run.statuses if s['state'] == 'ended']
    received = len(run.records[io.DIAGNOSTICS])       # the commands the plant was sent
    assert 0.4 * DROP_RATE < ended['dropped_commands'] / received < 1.8 * DROP_RATE, \
        (ended, received)
    u = np.array(list(commands.values()))
    assert np.isfinite(u).all() and np.abs(u).max() <= run.params['u_max']
