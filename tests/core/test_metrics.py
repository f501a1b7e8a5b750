"""Run metrics (nftsmc_core.metrics): settle time and the metrics.json figures."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from nftsmc_core.metrics import SETTLE_THRESHOLD, compute_metrics, settle_time
from nftsmc_core.sim import SIGNALS, Trace

PROPERTY = settings(max_examples=200, deadline=None)
T5 = np.arange(5.0)


def test_settle_threshold_is_1e_2():
    assert SETTLE_THRESHOLD == 1e-2


@pytest.mark.parametrize('norm, expected', [
    ([2.0, 1.0, 0.5, 0.005, 0.001], 3.0),          # enters at t = 3 and stays
    ([2.0, 0.005, 0.02, 0.001, 0.001], 3.0),       # a first entry that does not last does not count
    ([0.001, 0.002, 0.003, 0.004, 0.005], 0.0),    # inside from the start
    ([0.5, 0.3, 0.01, 0.001, 0.009], 3.0),         # ‖x‖ = threshold is not "below"
    ([2.0, 1.0, 0.5, 0.2, 0.1], None),             # never
    ([0.001, 0.001, 0.001, 0.001, 0.5], None),     # leaves at the end: not settled
])
def test_settle_time_is_the_first_time_after_which_the_norm_stays_below_threshold(norm, expected):
    assert settle_time(T5, np.array(norm)) == expected


def test_settle_time_accepts_another_threshold():
    norm = np.array([2.0, 1.0, 0.5, 0.05, 0.01])
    assert settle_time(T5, norm, threshold=0.1) == 3.0
    assert settle_time(T5, norm, threshold=1e-3) is None


norm_columns = hnp.arrays(float, st.tuples(st.integers(2, 30), st.integers(1, 5)),
                          elements=st.sampled_from([0.0, 1e-3, 5e-3, 9.99e-3, 1e-2, 0.5, 3.0]))


@PROPERTY
@given(norms=norm_columns)
def test_settle_time_of_a_batch_equals_the_settle_time_of_each_run(norms):
    t = np.linspace(0.0, 1.0, norms.shape[0])
    batch = settle_time(t, norms)
    assert batch.shape == (norms.shape[1],)
    for i in range(norms.shape[1]):
        single = settle_time(t, norms[:, i])
        if single is None:
            assert math.isnan(batch[i])
        else:
            assert batch[i] == single


@PROPERTY
@given(norm=hnp.arrays(float, st.integers(1, 40),
                       elements=st.floats(min_value=0.0, max_value=0.1)))
def test_settle_time_satisfies_its_definition(norm):
    t = np.arange(norm.size) * 0.5
    result = settle_time(t, norm)
    if result is None:
        assert norm[-1] >= SETTLE_THRESHOLD
        return
    k = int(np.flatnonzero(t == result)[0])
    assert np.all(norm[k:] < SETTLE_THRESHOLD)            # stays below from then on
    assert k == 0 or norm[k - 1] >= SETTLE_THRESHOLD       # and not earlier


def synthetic_trace():
    """A trace whose metrics are known in closed form (on [0, 2] s, 1 ms samples)."""
    t = np.linspace(0.0, 2.0, 2001)
    n = t.size
    signals = {name: np.zeros(n) for name in SIGNALS}
    signals['x1'] = np.exp(-t)
    signals['x2'] = np.zeros(n)
    signals['x3'] = np.zeros(n)
    signals['u'] = np.sin(np.pi * t)
    signals['udot'] = np.pi * np.cos(np.pi * t)
    signals['d'] = 0.5 * np.sin(3.0 * t)
    signals['d_hat_f'] = signals['d'] + 0.1
    signals['d_hat'] = signals['d'] + 0.3 * (-1.0) ** np.arange(n)
    signals['saturated'] = (np.arange(n) % 100 == 0).astype(float)   # 21 samples
    signals['held'] = (np.arange(n) == 7).astype(float)              # 1 sample
    return Trace(t, signals, {'plant': 'synthetic'})


def test_compute_metrics_matches_closed_form_values():
    m = compute_metrics(synthetic_trace(), transient=1.0)
    # ‖x‖ = e^-t: below 1e-2 only after ln(100) ≈ 4.6 s, i.e. never within 2 s
    assert m['settle_time'] is None
    assert m['settle_threshold'] == SETTLE_THRESHOLD
    np.testing.assert_allclose(m['x_final_norm'], math.exp(-2.0), rtol=1e-12)
    np.testing.assert_allclose(m['max_abs_u'], 1.0, rtol=1e-12)            # sin(π/2)
    # ∫ e^-2t dt over [0, 2] and ∫ sin²(π t) dt = 1; trapezoid error O(h²) with h = 1e-3
    np.testing.assert_allclose(m['ise_x'], (1 - math.exp(-4.0)) / 2, rtol=1e-6)
    np.testing.assert_allclose(m['ise_u'], 1.0, rtol=1e-6)
    # total variation of sin(π t) on [0, 2]: up 1, down 2, up 1 (the peaks are on the grid)
    np.testing.assert_allclose(m['tv_u'], 4.0, rtol=1e-12)
    # d̂_f = d + 0.1 and d̂ = d ± 0.3: RMS errors 0.1 and 0.3 exactly
    np.testing.assert_allclose(m['rms_observer_error_filtered'], 0.1, rtol=1e-12)
    np.testing.assert_allclose(m['rms_observer_error_raw'], 0.3, rtol=1e-12)
    assert m['observer_transient'] == 1.0
    assert m['saturated_samples'] == 21 and m['held_samples'] == 1
    assert m['samples'] == 2001


def test_the_observer_error_is_taken_only_after_the_transient():
    trace = synthetic_trace()
    trace.signals['d_hat_f'] = trace['d_hat_f'].copy()
    trace.signals['d_hat_f'][trace.t < 0.5] += 1e3           # a huge initial transient
    np.testing.assert_allclose(compute_metrics(trace, transient=0.5)['rms_observer_error_filtered'],
                               0.1, rtol=1e-12)
    assert compute_metrics(trace, transient=0.0)['rms_observer_error_filtered'] > 100


def test_compute_metrics_settle_time_agrees_with_settle_time():
    trace = synthetic_trace()
    trace.signals['x1'] = np.where(trace.t < 1.2, 1.0, 1e-3)
    m = compute_metrics(trace)
    np.testing.assert_allclose(m['settle_time'], 1.2, rtol=1e-12)
    np.testing.assert_allclose(m['x_final_norm'], 1e-3, rtol=1e-12)


def test_metrics_are_plain_json_types():
    m = compute_metrics(synthetic_trace())
    for key, value in m.items():
        assert value is None or type(value) in (int, float), key


def test_samples_without_r_leave_the_settle_time_and_tracking_errors_alone():
    from nftsmc_core import params as schema
    from nftsmc_core.plants import example1
    from nftsmc_core.sim import simulate
    trace = simulate(example1(), schema.validate({**schema.for_example(1),
                                                  'reference': 'sine'}), duration=8.0)
    whole = compute_metrics(trace)
    for k in (trace.t.size - 1, 7000, 7001):     # a recording that lacks these r
        trace['r'][k] = trace['e1'][k] = np.nan
    gappy = compute_metrics(trace)
    assert gappy['settle_time'] == whole['settle_time'] is not None
    assert gappy['tracking_error_max'] == pytest.approx(whole['tracking_error_max'], rel=1e-3)
