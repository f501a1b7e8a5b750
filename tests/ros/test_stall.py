"""Why ``max_interval`` caps the interval observer and controller integrate: a stall of the
host, offline.

The plant integrates the stall with the last u held (as the plant node does), observer and
controller take (t, dt) from a SampleClock as their nodes do, and ``max_interval`` caps the
interval they integrate.  Each command is applied at its sample, without latency: this
measures the cap alone (that the nodes do exactly this on a driven clock is
tests/ros/test_sim_faults.py).
"""
import math

import numpy as np
import pytest

from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_core.params import controller_params, for_example, observer_params, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import rk4_zoh
from nftsmc_ros.sampling import SampleClock

RATE_HZ, STALL_AT = 250.0, 6.0      # settled into BAND from 3.9 s at this rate
BAND = 3e-2     # ‖x‖ the sgn term leaves at 250 Hz without a stall: 0.0073


def stalled_run(values, stall_at, stall_ns, samples, example=1):
    """(x1, x2, x3, u) of each of ``samples`` samples, sample ``stall_at`` coming ``stall_ns``
    after the one before (every other one period after it).

    The plant integrates each interval with u held, its substeps scaled to the interval as
    the plant node's; observer and controller take (t, dt) from a SampleClock as their nodes
    do, which caps dt at max_interval periods.
    """
    plant, rate = EXAMPLES[example](), values['rate_hz']
    clock = SampleClock('realtime', rate, values['max_interval'], values['restart_after'])
    observer = TSMObserver(plant, observer_params(values))
    controller = Controller(plant, controller_params(values))
    x, ns, rows = tuple(float(v) for v in plant.x0), 0, []
    period_ns = round(1e9 / rate)
    for k in range(samples):
        t, dt = clock.advance(ns)
        estimate = observer.estimate(t, x, dt)
        u = float(controller.step(t, x, estimate.d_hat_f, estimate.d_hat_f_dot, dt).u)
        observer.update(u)
        rows.append((*x, u))
        span = (stall_ns if k == stall_at - 1 else period_ns) / 1e9
        substeps = max(1, math.ceil(values['substeps'] * span * rate - 1e-6))
        x = tuple(float(v) for v in rk4_zoh(plant, ns / 1e9, x, u, span, substeps))
        ns += round(span * 1e9)
    return np.array(rows)


def peak_after_stall(stall, max_interval, example=1, until=7.0):
    """max ‖x‖ from STALL_AT on, to ``until`` s, with one interval of ``stall`` s after the
    sample at STALL_AT."""
    values = validate({**for_example(example), 'rate_hz': RATE_HZ,
                       'max_interval': max_interval})
    at = round(STALL_AT * RATE_HZ)
    rows = stalled_run(values, at + 1, round(stall * 1e9), round(until * RATE_HZ) + 1, example)
    return float(np.max(np.linalg.norm(rows[at:, :3], axis=1)))


@pytest.mark.parametrize('stall', [0.025, 0.05])
def test_one_clean_stall_leaves_the_loop_in_the_band_with_the_default_cap(stall):
    default = validate(for_example(1))['max_interval']
    assert peak_after_stall(stall, default) < BAND / 2


def test_without_the_cap_the_same_stall_kicks_the_loop_out_of_the_band():
    # 25 ms integrated in one step of the sgn law: measured 0.037, three times the capped
    assert peak_after_stall(0.025, 200.0) > BAND


def test_the_stall_happened_the_capped_loop_feels_it():
    # a normal interval at STALL_AT: the band of the sgn term alone (0.0073); the 25 ms
    # stall: 0.0112
    assert peak_after_stall(0.025, 3.0) > 1.2 * peak_after_stall(1.0 / RATE_HZ, 3.0)
