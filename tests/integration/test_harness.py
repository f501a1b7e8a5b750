"""The realtime tests' convergence criterion (harness.not_converged), on made-up runs.

No processes: a run here is a list of state stamps, the arrival of each command, the
command the plant held at each sample and a ‖x‖ per sample, so every way the criterion can
say no (or, raising HostTooBusy, that it cannot tell) is shown to say it.
"""
import numpy as np
import pytest

from nftsmc_core.sim import SIGNALS, Trace

from .harness import (BAND, DIVERGED, LAG, OUTER, RECOVERY, HostTooBusy, TooBusy,
                      assert_converged, command_ages, excused, judged_stamps, not_converged,
                      plant_samples, realtime_values, timing_faults)

VALUES = realtime_values()
PERIOD_NS = round(1e9 / VALUES['rate_hz'])
LIMIT_NS = VALUES['max_interval'] * PERIOD_NS       # a longer period: a fault


def made_up_run(norm, period_ns=None, latency_ns=None, held_back=None):
    """(trace, records) of samples with these ‖x‖ (as x1), periods and latencies (ns); at
    sample k the plant holds the command of sample k - held_back[k] (default 1: the last)."""
    n = len(norm)
    period_ns = np.full(n, PERIOD_NS) if period_ns is None else np.asarray(period_ns)
    latency_ns = np.full(n, PERIOD_NS // 2) if latency_ns is None else np.asarray(latency_ns)
    held_back = np.ones(n, dtype=int) if held_back is None else np.asarray(held_back)
    stamps = 10**12 + np.concatenate(([0], np.cumsum(period_ns[1:]))).astype(np.int64)
    u = 0.001 * np.arange(n) + 0.5              # every command's u is its own
    held = [u[k - held_back[k]] if k >= held_back[k] else 0.0 for k in range(n)]
    records = {'state': [(int(s), int(s), ()) for s in stamps],
               'disturbance': [(int(s), int(s), (0.0, h, 0.0)) for s, h in zip(stamps, held)],
               'diagnostics': [(int(s), int(s + d), (v,)) for s, d, v in
                               zip(stamps, latency_ns, u)]}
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
    assert why is not None and 'none in the recovery' in why and 't = 3.000 s' in why


def test_leaving_it_just_after_a_long_period_is_excused_for_recovery():
    norm = np.full(seconds(4.0), 0.5 * BAND)
    periods = np.full(norm.size, PERIOD_NS)
    fault = seconds(2.0)
    periods[fault] = LIMIT_NS + PERIOD_NS
    trace, records = made_up_run(norm, period_ns=periods)
    assert (timing_faults(records, VALUES) > 0).sum() == 1
    at = trace.t[fault]
    inside = (trace.t > at) & (trace.t <= at + 0.9 * RECOVERY)
    trace.signals['x1'] = np.where(inside, 2.0 * BAND, norm)
    assert not_converged(trace, records, VALUES, 1.0) is None
    # still out of BAND after RECOVERY: not excused
    late = (trace.t > at) & (trace.t <= at + 1.5 * RECOVERY)
    trace.signals['x1'] = np.where(late, 2.0 * BAND, norm)
    assert 'none in the recovery' in not_converged(trace, records, VALUES, 1.0)


def test_a_period_within_max_interval_and_a_late_record_are_no_faults():
    # the latency seen where the records were taken includes that process's own delays
    n = seconds(2.0)
    periods = np.full(n, LIMIT_NS)
    trace, records = made_up_run(np.zeros(n), period_ns=periods, latency_ns=10 * periods)
    assert not (timing_faults(records, VALUES) > 0).any()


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
    why = not_converged(trace, records, VALUES, 1.0)
    assert isinstance(why, TooBusy) and 'too often to tell' in why
    with pytest.raises(HostTooBusy, match='too often to tell'):
        assert_converged(why)


def test_a_miss_or_a_kick_past_outer_among_too_few_judged_is_too_busy_to_tell_not_nan():
    n = seconds(4.0)
    periods = np.full(n, PERIOD_NS)
    periods[seconds(1.5)::seconds(0.2)] = 2 * LIMIT_NS      # 0.5 s of the window judged
    norm = np.full(n, 0.5 * BAND)
    norm[seconds(1.2)] = 1.5 * BAND                           # judged, out of the band
    trace, records = made_up_run(norm, period_ns=periods)
    assert isinstance(not_converged(trace, records, VALUES, 1.0), TooBusy)
    beyond = norm.copy()
    beyond[seconds(3.0)] = 1.5 * OUTER                        # excused, beyond OUTER
    trace, records = made_up_run(beyond, period_ns=periods)
    assert isinstance(not_converged(trace, records, VALUES, 1.0), TooBusy)
    for diverged in (np.nan, DIVERGED):                       # never the host's
        beyond[seconds(3.0)] = diverged
        trace, records = made_up_run(beyond, period_ns=periods)
        why = not_converged(trace, records, VALUES, 1.0)
        assert 'diverged' in why and not isinstance(why, TooBusy)
    # the same miss with enough judged: a plain failure
    periods[seconds(2.5):] = PERIOD_NS
    trace, records = made_up_run(norm, period_ns=periods)
    why = not_converged(trace, records, VALUES, 1.0)
    assert 'none in the recovery' in why and not isinstance(why, TooBusy)


def test_assert_converged_fails_a_miss_as_a_plain_assertion_and_passes_none():
    assert_converged(None)
    with pytest.raises(AssertionError) as failure:
        assert_converged('|x| = 1', 'the log')
    assert failure.type is AssertionError and str(failure.value) == '|x| = 1 | the log'


@pytest.mark.parametrize('norm', [np.nan, 1.0])
def test_the_last_sample_counts(norm):
    values = np.full(seconds(2.0), 0.5 * BAND)
    values[-1] = norm
    trace, records = made_up_run(values)
    assert not_converged(trace, records, VALUES, 1.0) is not None


def test_a_lost_state_record_is_no_fault_when_the_plant_sent_the_sample():
    # three state records lost in a row (best-effort recorder): the plant's disturbance of
    # the same stamps shows it kept its timer
    trace, records = made_up_run(np.zeros(seconds(2.0)))
    records['state'] = [r for i, r in enumerate(records['state']) if not 100 <= i < 104]
    assert not (timing_faults(records, VALUES) > 0).any()
    records['disturbance'] = [r for i, r in enumerate(records['disturbance'])
                              if not 100 <= i < 104]
    assert (timing_faults(records, VALUES) > 0).sum() == 1       # neither topic: the plant stalled


def test_an_excused_nan_fails():
    norm = np.full(seconds(4.0), 0.5 * BAND)
    periods = np.full(norm.size, PERIOD_NS)
    periods[seconds(2.0)] = 2 * LIMIT_NS
    norm[seconds(2.0) + 1] = np.nan
    trace, records = made_up_run(norm, period_ns=periods)
    assert 'diverged' in not_converged(trace, records, VALUES, 1.0)


def test_only_the_selected_samples_are_judged():
    norm = np.full(seconds(4.0), 0.5 * BAND)
    norm[seconds(3.0)] = 2.0 * BAND
    trace, records = made_up_run(norm)
    others = np.ones(norm.size, dtype=bool)
    others[seconds(3.0)] = False
    assert not_converged(trace, records, VALUES, 1.0, only=others) is None
    assert 'none in the recovery' in not_converged(trace, records, VALUES, 1.0)


def test_a_long_stall_is_excused_for_twice_its_length():
    norm = np.zeros(seconds(4.0))
    periods = np.full(norm.size, PERIOD_NS)
    periods[seconds(1.0)] = 400_000_000                 # 0.4 s: excused for 0.8 s
    trace, records = made_up_run(norm, period_ns=periods)
    at = trace.t[seconds(1.0)]
    spared = excused(trace.t, timing_faults(records, VALUES))
    assert spared[(trace.t >= at) & (trace.t <= at + 0.79)].all()
    assert not spared[(trace.t > at + 0.81) | (trace.t < at)].any()


def test_plant_samples_are_those_its_disturbance_topic_also_carries():
    trace, records = made_up_run(np.zeros(10))
    records['state'].append((records['state'][3][0] + 1, 0, ()))      # a foreign state
    assert plant_samples(records).tolist() == [True] * 4 + [False] + [True] * 6


def test_a_command_held_more_than_lag_periods_old_is_a_fault_one_lag_old_is_not():
    n = seconds(2.0)
    # the LAG periods up to seconds(1.0) 60 us long each: the age reads 0.3 ms over LAG
    # periods, as jitter makes it (the cut lies half a period past LAG)
    periods = np.full(n, PERIOD_NS)
    periods[seconds(1.0) - LAG + 1:seconds(1.0) + 1] += 60_000
    back = np.ones(n, dtype=int)
    back[seconds(0.8)] = VALUES['max_interval']             # 3 periods old
    back[seconds(1.0)] = LAG                                # the oldest that is no fault
    back[seconds(1.5)] = LAG + 1
    trace, records = made_up_run(np.zeros(n), period_ns=periods, held_back=back)
    ages = command_ages(records)
    assert ages[seconds(0.5)] == pytest.approx(PERIOD_NS / 1e6)
    assert ages[seconds(0.8)] == pytest.approx(3 * PERIOD_NS / 1e6)
    assert ages[seconds(1.0)] == pytest.approx((LAG * PERIOD_NS + 300_000) / 1e6)
    assert ages[seconds(1.5)] == pytest.approx((LAG + 1) * PERIOD_NS / 1e6)
    assert np.isnan(ages[0])                                 # nothing held yet
    faults = timing_faults(records, VALUES)
    assert np.flatnonzero(faults).tolist() == [seconds(1.5)]
    assert faults[seconds(1.5)] == pytest.approx(ages[seconds(1.5)])


def test_a_kick_after_the_loop_fell_behind_is_excused_for_recovery():
    # the plant kept time (no long period) but held a command LAG + 2 periods old
    n = seconds(4.0)
    back = np.ones(n, dtype=int)
    back[seconds(2.0)] = LAG + 2
    norm = np.full(n, 0.5 * BAND)
    norm[seconds(2.0) + 10] = 2.0 * BAND
    trace, records = made_up_run(norm, held_back=back)
    assert not_converged(trace, records, VALUES, 1.0) is None
    norm[seconds(2.0) - 1] = 2.0 * BAND                      # before it: not excused
    trace, records = made_up_run(norm, held_back=back)
    assert 'none in the recovery' in not_converged(trace, records, VALUES, 1.0)


def test_judged_stamps_are_the_states_outside_every_recovery():
    norm = np.zeros(seconds(3.0))
    periods = np.full(norm.size, PERIOD_NS)
    periods[seconds(1.0)] = 2 * LIMIT_NS
    trace, records = made_up_run(norm, period_ns=periods)
    stamps = [stamp for stamp, _, _ in records['state']]
    judged = judged_stamps(records, VALUES)
    spared = excused(trace.t, timing_faults(records, VALUES))
    assert judged == {s for s, out in zip(stamps, spared) if not out}
    assert stamps[seconds(1.0)] not in judged and stamps[seconds(1.0) - 1] in judged
    assert len(judged) == norm.size - spared.sum() and 0 < spared.sum() < norm.size
