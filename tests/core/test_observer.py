"""The TSM disturbance observer, Eqs. 13-15 plus the filtered estimate (docs/theory.md §2)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from nftsmc_core import params as schema
from nftsmc_core.metrics import compute_metrics
from nftsmc_core.observer import TSMObserver
from nftsmc_core.plants import Plant, example1, example2
from nftsmc_core.sim import rk4_zoh

PROPERTY = settings(max_examples=150, deadline=None)


def params_with(**values):
    return schema.validate({**schema.defaults(), **values})


def hand_sample(plant, p, t, x, z, d_hat_f, u, ts):
    """Eqs. 13-15 and the filter of theory §2, §5 in plain Python, for one sample."""
    f = plant.f(t, x)
    b = plant.b(t, x)
    s_o = z - x[2]                                                     # Eq. 13
    sgn = (s_o > 0) - (s_o < 0)
    if p['phi_o'] > 0:                                                 # Eq. 32
        sgn = max(-1.0, min(1.0, s_o / p['phi_o']))
    terminal = abs(s_o) ** (p['p0'] / p['q0']) * ((s_o > 0) - (s_o < 0))
    common = -p['k'] * s_o - p['beta'] * sgn - p['epsilon'] * terminal - abs(f) * sgn
    z_dot = common + b * u                                             # Eq. 14
    d_hat = common - f                                                 # Eq. 15
    d_hat_f_dot = (d_hat - d_hat_f) / p['tau_d']
    return {'s_o': s_o, 'd_hat': d_hat, 'd_hat_f': d_hat_f, 'd_hat_f_dot': d_hat_f_dot,
            'd_hat_f_next': d_hat_f + ts * d_hat_f_dot, 'z_next': z + ts * z_dot}


# --- one sample against a hand computation ---------------------------------------

@pytest.mark.parametrize('plant_factory', [example1, example2])
@pytest.mark.parametrize('z_offset', [0.37, -0.021, 0.0])       # s_o > 0, s_o < 0, s_o = 0
@pytest.mark.parametrize('phi_o', [0.0, 0.05])
def test_one_sample_of_the_observer_equals_eqs_13_to_15_computed_by_hand(plant_factory, z_offset,
                                                                         phi_o):
    plant = plant_factory()
    p = params_with(phi_o=phi_o, k=2.5, beta=1.2, epsilon=0.7, p0=3, q0=5, tau_d=0.02)
    t, ts, u = 0.73, 1e-3, -1.9
    x = (0.4, -1.1, 0.8)
    x_next = (0.39, -1.08, 0.83)          # any next sample: z, d̂_f do not depend on it
    z, d_hat_f = x[2] + z_offset, 0.31

    observer = TSMObserver(plant, schema.observer_params(p))
    observer.reset(x[2])
    observer.z, observer.d_hat_f = np.array(z), np.array(d_hat_f)   # the state (z_k, d̂_f,k)
    estimate = observer.estimate(t, x, ts)
    observer.update(u)
    following = observer.estimate(t + ts, x_next, ts)

    expected = hand_sample(plant, p, t, x, z, d_hat_f, u, ts)
    for name in ('s_o', 'd_hat', 'd_hat_f', 'd_hat_f_dot'):
        np.testing.assert_allclose(getattr(estimate, name), expected[name], rtol=1e-13,
                                   atol=1e-13, err_msg=name)
    # sample k+1 starts from z_(k+1) = z_k + Ts z'_k and d̂_f,(k+1) = d̂_f,k + Ts d̂_f',k
    np.testing.assert_allclose(following.d_hat_f, expected['d_hat_f_next'], rtol=1e-13,
                               atol=1e-13)
    np.testing.assert_allclose(following.s_o, expected['z_next'] - x_next[2], rtol=1e-13,
                               atol=1e-13)
    np.testing.assert_allclose(observer.z, expected['z_next'], rtol=1e-13, atol=1e-13)


def test_the_estimate_published_is_the_filter_state_before_its_step():
    # theory §5: d̂_f,k is published, then d̂_f,(k+1) = d̂_f,k + Ts (d̂_k - d̂_f,k)/τ_d
    observer = TSMObserver(example1(), schema.observer_params(params_with()))
    observer.reset(1.0)
    first = observer.estimate(0.0, (-1.0, 1.5, 1.0), 1e-3)
    assert first.d_hat_f == 0.0
    observer.update(0.0)
    second = observer.estimate(1e-3, (-1.0, 1.5, 1.0), 1e-3)
    np.testing.assert_allclose(second.d_hat_f, 1e-3 * first.d_hat / 0.01, rtol=1e-13)


def test_reset_starts_z_at_x3_and_the_filter_at_zero():
    observer = TSMObserver(example1(), schema.observer_params(params_with()))
    observer.reset(0.42)
    assert observer.z == 0.42 and observer.d_hat_f == 0.0
    estimate = observer.estimate(0.0, (0.0, 0.0, 0.42), 1e-3)
    assert estimate.s_o == 0.0 and estimate.d_hat_f == 0.0


def test_estimate_without_reset_starts_from_the_current_x3():
    observer = TSMObserver(example2(), schema.observer_params(params_with()))
    estimate = observer.estimate(0.0, (0.5, 1.0, 1.0), 1e-3)
    assert estimate.s_o == 0.0


def test_update_before_any_estimate_is_refused():
    observer = TSMObserver(example1(), schema.observer_params(params_with()))
    observer.reset(1.0)
    with pytest.raises(RuntimeError):
        observer.update(0.0)


def test_the_input_cancels_out_of_the_observer_error_dynamics():
    # ż - ẋ3 = (Eq. 14) - (f + b u + d) = d̂ - d: z moves by the same amount for every u,
    # less the b u Ts that the plant's x3 also receives.
    plant, p, ts, x = example1(), params_with(), 1e-3, (0.2, 0.3, -0.4)
    steps = []
    for u in (-5.0, 0.0, 3.0):
        observer = TSMObserver(plant, schema.observer_params(p))
        observer.reset(x[2] + 0.01)
        observer.estimate(0.1, x, ts)
        observer.update(u)
        following = observer.estimate(0.1 + ts, x, ts)
        steps.append(following.s_o - ts * plant.b(0.1, x) * u)
    np.testing.assert_allclose(steps, steps[0], rtol=1e-13, atol=1e-15)


# --- properties --------------------------------------------------------------------------

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


@PROPERTY
@given(x=st.tuples(finite, finite, finite), z=finite, d_hat_f=finite, u=finite,
       t=st.floats(min_value=0.0, max_value=100.0), example=st.sampled_from([1, 2]),
       phi_o=st.sampled_from([0.0, 0.01, 1.0]))
def test_observer_outputs_are_finite_for_finite_inputs(x, z, d_hat_f, u, t, example, phi_o):
    plant = (example1 if example == 1 else example2)()
    observer = TSMObserver(plant, schema.observer_params(params_with(phi_o=phi_o)))
    observer.reset(x[2])
    observer.z, observer.d_hat_f = np.array(z), np.array(d_hat_f)
    estimate = observer.estimate(t, x, 1e-3)
    observer.update(u)
    following = observer.estimate(t + 1e-3, x, 1e-3)
    for value in (estimate.s_o, estimate.d_hat, estimate.d_hat_f, estimate.d_hat_f_dot,
                  following.s_o, following.d_hat, following.d_hat_f, following.d_hat_f_dot):
        assert np.all(np.isfinite(value))


@PROPERTY
@given(x=st.tuples(finite, finite, finite), s_o=st.floats(min_value=1e-9, max_value=1e3))
def test_the_injection_opposes_s_o(x, s_o):
    # ṡ_o = d̂ - d: with β > |d| the injection term drives s_o towards 0 from either side
    plant, p = example2(), params_with(beta=1.0)
    rates = []
    for sign in (1.0, -1.0):
        observer = TSMObserver(plant, schema.observer_params(p))
        observer.reset(x[2])
        observer.z = np.array(x[2] + sign * s_o)
        estimate = observer.estimate(0.0, x, 1e-3)
        rates.append(estimate.d_hat - plant.d(0.0, x, 0.0))
    # d = -0.8 cos(0) = -0.8 and β = 1 > 0.8, so s_o > 0 falls and s_o < 0 rises
    assert rates[0] < 0 < rates[1]


# --- convergence to the true lumped disturbance ---------------------------------------

SINE_AMPLITUDE, SINE_OMEGA = 0.5, 3.0   # d = a sin(ω t), |d| <= 0.5 < β = 1 (condition after Eq. 14)


def sine_plant():
    """A stable third-order plant of Eq. 2 with f, b known and d = a sin(ω t) in closed form."""
    def f(t, x):
        return -1.0 * x[0] - 3.0 * x[1] - 3.0 * x[2]           # poles at -1, -1, -1

    def b(t, x):
        return 2.0 + 0.0 * np.asarray(x[0], dtype=float)

    def d(t, x, u):
        return SINE_AMPLITUDE * np.sin(SINE_OMEGA * t) + 0.0 * np.asarray(x[0], dtype=float)

    return Plant('sine', f, b, d, (0.1, 0.0, 0.0))


def known_input(t):
    return 0.2 * np.sin(2.0 * t) + 0.1


def run_open_loop_observer(plant, p, duration):
    """Plant driven by a known input, observed by the TSM observer; theory §5 order."""
    ts = 1.0 / p['rate_hz']
    observer = TSMObserver(plant, schema.observer_params(p))
    x = tuple(float(v) for v in plant.x0)
    observer.reset(x[2])
    rows = []
    for k in range(int(round(duration / ts)) + 1):
        t = k * ts
        estimate = observer.estimate(t, x, ts)
        u = known_input(t)
        observer.update(u)
        rows.append((t, estimate.s_o, estimate.d_hat, estimate.d_hat_f, plant.d(t, x, u),
                     plant.f(t, x)))
        x = rk4_zoh(plant, t, x, u, ts, p['substeps'])
    return {name: np.array(column) for name, column in
            zip(('t', 's_o', 'd_hat', 'd_hat_f', 'd', 'f'), zip(*rows))}


def discrete_low_pass(signal, alpha):
    """The observer's filter F_(k+1) = F_k + α (input_k - F_k), F_0 = 0, applied to ``signal``."""
    out = np.zeros_like(signal)
    for k in range(signal.size - 1):
        out[k + 1] = out[k] + alpha * (signal[k] - out[k])
    return out


@pytest.fixture(scope='module')
def sine_runs():
    runs = {}
    for tau_d in (0.01, 0.05):
        p = params_with(tau_d=tau_d)
        runs[tau_d] = (p, run_open_loop_observer(sine_plant(), p, duration=4.0))
    return runs


@pytest.mark.parametrize('tau_d', [0.01, 0.05])
def test_s_o_stays_in_a_discrete_sliding_band_of_order_ts(sine_runs, tau_d):
    # s_o(0) = 0.  One Euler step moves s_o by Ts (d̂ - d) - ρ; in sliding mode |d̂ - d| is at most
    # β + 2|f| + |d| plus the small terms k|s_o| + ε|s_o|^(3/5) (< 0.1 here) and ρ = O(Ts²).
    p, run = sine_runs[tau_d]
    ts = 1.0 / p['rate_hz']
    band = ts * (p['beta'] + 2 * np.max(np.abs(run['f'])) + SINE_AMPLITUDE + 0.1)
    assert np.max(np.abs(run['s_o'])) <= band


@pytest.mark.parametrize('tau_d', [0.01, 0.05])
def test_raw_estimate_equals_the_disturbance_on_average(sine_runs, tau_d):
    # Summing s_o,(k+1) - s_o,k = Ts (d̂_k - d_k) - ρ_k over a window of W samples:
    # mean(d̂ - d) = (s_o,end - s_o,start + Σρ)/(W Ts), so |mean| <= 2 max|s_o| / (W Ts) + O(Ts).
    p, run = sine_runs[tau_d]
    ts, window = 1.0 / p['rate_hz'], 50
    after = np.flatnonzero(run['t'] >= 1.0)
    error = (run['d_hat'] - run['d'])[after]
    means = error[: error.size // window * window].reshape(-1, window).mean(axis=1)
    bound = 2 * np.max(np.abs(run['s_o'])) / (window * ts) + 10 * ts
    assert np.max(np.abs(means)) <= bound
    # ... while the raw estimate itself switches with an amplitude of about β:
    assert np.sqrt(np.mean(error ** 2)) > 0.5 * p['beta']


@pytest.mark.parametrize('tau_d', [0.01, 0.05])
def test_filtered_estimate_is_the_low_pass_of_d_up_to_the_sliding_band(sine_runs, tau_d):
    # With e = d̂_f - LPF[d] and g = e - s_o/τ_d: g' = (1-α) g - α s_o/τ_d + ρ/τ_d, so after the
    # transient |e| <= 2 max|s_o| / τ_d + max|ρ|/Ts; ρ/Ts <= Ts/2 max|d/dt ẋ3| (< 0.05 here).
    p, run = sine_runs[tau_d]
    ts = 1.0 / p['rate_hz']
    reference = discrete_low_pass(run['d'], ts / tau_d)
    after = run['t'] >= 1.0
    error = np.abs(run['d_hat_f'] - reference)[after]
    assert np.max(error) <= 2 * np.max(np.abs(run['s_o'])) / tau_d + 0.05


@pytest.mark.parametrize('tau_d', [0.01, 0.05])
def test_filtered_estimate_converges_to_the_sine_disturbance(sine_runs, tau_d):
    # Stated tolerance: the RMS error after 1 s is below the first-order filter lag
    # a ωτ/√(1+(ωτ)²)/√2 plus the sliding-band ripple bound above, and below 25 % of a.
    p, run = sine_runs[tau_d]
    after = run['t'] >= 1.0
    rms = np.sqrt(np.mean((run['d_hat_f'] - run['d'])[after] ** 2))
    wt = SINE_OMEGA * tau_d
    lag = SINE_AMPLITUDE * wt / math.sqrt(1 + wt ** 2) / math.sqrt(2)
    ripple = 2 * np.max(np.abs(run['s_o'][after])) / tau_d + 0.05
    assert rms <= lag + ripple
    assert rms < 0.25 * SINE_AMPLITUDE
    # filtering helps: the raw estimate is several times worse
    raw = np.sqrt(np.mean((run['d_hat'] - run['d'])[after] ** 2))
    assert raw > 3 * rms


def test_observer_tracks_example_1_lumped_disturbance_in_closed_loop(closed_loop_run):
    # Example 1: d = 0.39 sin(x1 x2 + x3 √t) + 0.6 sin(10 t) is known in closed form to the
    # simulator. Stated tolerance: RMS(d̂_f - d) after 1 s < 0.15, a quarter of d0's amplitude.
    trace = closed_loop_run(1)
    metrics = compute_metrics(trace, transient=1.0)
    after = trace.t >= 1.0
    rms = np.sqrt(np.mean((trace['d_hat_f'][after] - trace['d'][after]) ** 2))
    np.testing.assert_allclose(metrics['rms_observer_error_filtered'], rms, rtol=1e-12)
    assert rms < 0.15
    # and the estimate is informative: its error is far smaller than d itself
    assert rms < 0.25 * np.sqrt(np.mean(trace['d'][after] ** 2))


state = st.floats(-3.0, 3.0)


@PROPERTY
@given(st.tuples(state, state, state), st.tuples(state, state, state), st.floats(-10, 10),
       st.floats(1e-4, 1e-2), st.sampled_from((1, 2)))
def test_an_observer_resumed_from_anothers_sample_makes_its_next_estimate_to_the_bit(
        x0, x1, u, ts, example):
    # what the controller does with the observer's estimate of sample k-1 (its z, d̂_f, d̂)
    p = schema.for_example(example)
    plant = (example1, example2)[example - 1]()
    observer = TSMObserver(plant, schema.observer_params(p))
    observer.reset(x0[2])
    before = observer.estimate(0.0, x0, ts)
    observer.update(u)
    resumed = TSMObserver(plant, schema.observer_params(p))
    resumed.resume(observer.z, before.d_hat_f, before.d_hat, plant.f(0.0, x0),
                   plant.b(0.0, x0), u)
    assert resumed.estimate(ts, x1, ts) == observer.estimate(ts, x1, ts)


# --- the observer's own parameters --------------------------------------------------------

def test_the_observer_reads_exactly_its_own_parameters(names_read):
    read, logged = names_read
    for phi_o in (0.0, 0.05):
        observer = TSMObserver(example1(), logged(schema.observer_params(params_with(
            phi_o=phi_o))))
        for k in range(3):
            observer.estimate(k * 1e-3, (0.3, -0.2, 0.1 * k), 1e-3)
            observer.update(0.5)
    assert read == set(schema.OBSERVER_PARAMS)


@pytest.mark.parametrize('values, message', [
    (dict(params_with()), r'unknown: .*input_limit.*rate_hz'),      # a whole set, unvalidated
    ({**schema.observer_params(params_with()), 'command_source': 'stamped'},
     'unknown: command_source$'),
    ({n: v for n, v in schema.observer_params(params_with()).items() if n != 'tau_d'},
     'missing: tau_d$'),
])
def test_the_observer_refuses_parameters_other_than_its_own(values, message):
    with pytest.raises(ValueError, match=message):
        TSMObserver(example1(), values)
