"""A stall of the host, offline: what the nodes' SampleClock makes of a long interval.

The realtime tests excuse ‖x‖ out of the band for a moment after a timing fault of the host
(harness.RECOVERY), so what the nodes themselves do on a long interval is checked here,
where the stall is exact: the plant integrates the stall with the last u held (as the plant
node does), observer and controller take (t, dt) from a SampleClock as their nodes do, and
``max_interval`` caps the interval they integrate.  Each command is applied at its sample,
without the latency of realtime: this checks the cap alone.  The realtime stalls seen also
delayed the answers to the samples around them (commands answering states 3-7 periods
old), which kicked ‖x‖ to 0.038-0.061 (docs/reliability.md, Tests).

A freeze is the other fault: the plant keeps time while observer and controller fall behind
(another process took the core), so the plant holds their last command for a while; the
realtime tests excuse a command held more than harness.LAG periods old.  Here its cost.
"""
import math

import pytest

from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import rk4_zoh
from nftsmc_ros.sampling import SampleClock

from integration.harness import BAND, LAG

RATE_HZ, STALL_AT = 250.0, 6.0      # the realtime tests' rate; settled (in 3e-2) from 3.9 s


def peak_after_stall(stall, max_interval, example=1, until=7.0):
    """max ‖x‖ over [STALL_AT, until] with one sample interval of ``stall`` s at STALL_AT."""
    return _peak(max_interval, example, until, stall=stall)


def peak_after_freeze(freeze, example=1, until=7.0):
    """max ‖x‖ over [STALL_AT, until] with observer and controller skipping the samples of
    ``freeze`` s from STALL_AT while the plant keeps time, holding their last command; they
    then take the latest sample, whose interval SampleClock caps at max_interval."""
    return _peak(validate(for_example(example))['max_interval'], example, until,
                 freeze=freeze)


def _peak(max_interval, example, until, stall=None, freeze=0.0):
    plant = EXAMPLES[example]()
    values = validate({**for_example(example), 'rate_hz': RATE_HZ,
                       'max_interval': max_interval})
    clock = SampleClock('realtime', RATE_HZ, max_interval=max_interval,
                        restart_after=values['restart_after'])
    observer, controller = TSMObserver(plant, values), Controller(plant, values)
    x = tuple(float(v) for v in plant.x0)
    observer.reset(x[2])
    controller.reset()
    ns, stalled, peak, u = 0, False, 0.0, 0.0
    while True:
        t = ns / 1e9                      # SampleClock's t too: the run starts at 0
        if t > until:
            return peak
        if not STALL_AT <= t < STALL_AT + freeze - 1e-9:
            t, dt = clock.advance(ns)
            estimate = observer.estimate(t, x, dt)
            u = float(controller.step(t, x, estimate.d_hat_f, estimate.d_hat_f_dot, dt).u)
            observer.update(u)
        if t >= STALL_AT:
            peak = max(peak, math.hypot(*x))
        span = 1.0 / RATE_HZ
        if stall is not None and t >= STALL_AT and not stalled:
            span, stalled = stall, True
        # the plant node's substeps scaled to the span, u held over it
        substeps = max(1, math.ceil(values['substeps'] * span * RATE_HZ))
        x = tuple(float(v) for v in rk4_zoh(plant, t, x, u, span, substeps))
        ns += round(span * 1e9)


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


def test_a_freeze_short_of_a_lag_fault_stays_in_half_the_band():
    # commands up to LAG (5) periods old, i.e. frozen for 4 periods past the design's one,
    # are judged, not excused: measured 0.0126 (16 ms) against 0.0073 without a freeze
    assert peak_after_freeze((LAG - 1) / RATE_HZ) < BAND / 2


def test_a_longer_freeze_costs_more_of_the_band():
    # measured 0.0245 at 40 ms and 0.036 at 60 ms: why a command that old is a fault
    assert peak_after_freeze(0.040) > 0.75 * BAND
    assert peak_after_freeze(0.060) > BAND
