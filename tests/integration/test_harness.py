"""The realtime tests' convergence criterion (harness.not_converged), on made-up runs.

No processes: a run here is a list of state stamps, the arrival of each command and a
‖x‖ per sample, so every way the criterion can say no is shown to say it.
"""
import numpy as np
import pytest

from nftsmc_core.sim import SIGNALS, Trace

from .harness import BAND, OUTER, RECOVERY, not_converged, realtime_values, timing_faults

VALUES = realtime_values()
PERIOD_NS = round(1e9 / VALUES['rate_hz'])
LIMIT_NS = VALUES['max_interval'] * PERIOD_NS       # a longer period or latency: a fault


def made_up_run(norm, period_ns=None, latency_ns=None):
    """(trace, records) of samples with these ‖x‖ (as x1), periods and latencies (ns)."""
    n = len(norm)
    period_ns = np.full(n, PERIOD_NS) if period_ns is None else np.asarray(period_ns)
    latency_ns = np.full(n, PERIOD_NS // 2) if latency_ns is None else np.asarray(latency_ns)
    stamps = 10**12 + np.concatenate(([0], np.cumsum(period_ns[1:]))).astype(np.int64)
    records = {'state': [(int(s), int(s), ()) for s in stamps],
               'diagnostics': [(int(s), int(s + d), ()) for s, d in zip(stamps, latency_ns)]}
    signals = {name: np.zeros(n) for name in SIGNALS}
    signals['x1'] = np.asarray(norm, dtype=float)
    return Trace((stamps - stamps[0]) / 1e9, signals), records


def seconds(t):
    return int(round(t * VALUES['rate_hz']))


def test_a_run_in_band_throughout_passes():
    trace, records = made_up_run(np.full(seconds(4.0), 0.5 * BAND))
    assert not_converged(trace, records, VALUES, 1.0) is None


def test_leaving_the_band_without_a_timing_fault_fails():
    norm = np.full(seconds(4.0), 0.5 * BAND)
    norm[seconds(3.0)] = 1.5 * BAND
    trace, records = made_up_run(norm)
    why = not_converged(trace, records, VALUES, 1.0)
    assert why is not None and 'none within' in why and 't = 3.000 s' in why


def test_leaving_it_just_after_a_long_period_is_excused_for_recovery():
    norm = np.full(seconds(4.0), 0.5 * BAND)
    periods = np.full(norm.size, PERIOD_NS)
    fault = seconds(2.0)
    periods[fault] = LIMIT_NS + PERIOD_NS
    trace, records = made_up_run(norm, period_ns=periods)
    assert timing_faults(records, VALUES).sum() == 1
    at = trace.t[fault]
    inside = (trace.t > at) & (trace.t <= at + 0.9 * RECOVERY)
    trace.signals['x1'] = np.where(inside, 2.0 * BAND, norm)
    assert not_converged(trace, records, VALUES, 1.0) is None
    # still out of BAND after RECOVERY: not excused
    late = (trace.t > at) & (trace.t <= at + 1.5 * RECOVERY)
    trace.signals['x1'] = np.where(late, 2.0 * BAND, norm)
    assert 'none within' in not_converged(trace, records, VALUES, 1.0)


def test_a_period_within_max_interval_and_a_late_record_are_no_faults():
    # the latency seen where the records were taken includes that process's own delays
    n = seconds(2.0)
    periods = np.full(n, LIMIT_NS)
    trace, records = made_up_run(np.zeros(n), period_ns=periods, latency_ns=10 * periods)
    assert not timing_faults(records, VALUES).any()


def test_a_kick_beyond_outer_fails_even_after_a_fault():
    norm = np.full(seconds(4.0), 0.5 * BAND)
    periods = np.full(norm.size, PERIOD_NS)
    periods[seconds(2.0)] = 10 * LIMIT_NS
    trace, records = made_up_run(norm, period_ns=periods)
    trace.signals['x1'][seconds(2.0) + 1] = 1.5 * OUTER
    assert 'OUTER' in not_converged(trace, records, VALUES, 1.0)


def test_a_host_that_breaks_the_timing_all_the_time_fails_rather_than_excusing():
    n = seconds(4.0)
    periods = np.full(n, PERIOD_NS)
    periods[::seconds(0.2)] = 2 * LIMIT_NS       # a stall every 0.2 s
    trace, records = made_up_run(np.full(n, 2.0 * BAND), period_ns=periods)
    assert 'too often to tell' in not_converged(trace, records, VALUES, 1.0)


@pytest.mark.parametrize('norm', [np.nan, 1.0])
def test_the_last_sample_counts(norm):
    values = np.full(seconds(2.0), 0.5 * BAND)
    values[-1] = norm
    trace, records = made_up_run(values)
    assert not_converged(trace, records, VALUES, 1.0) is not None
