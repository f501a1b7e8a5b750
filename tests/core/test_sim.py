"""The offline closed loop (nftsmc_core.sim): convergence of the paper's examples, the
discrete-time semantics of docs/theory.md §5, batches, the integrator, and the rclpy-free import."""
import csv
import math
import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from nftsmc_core import params as schema
from nftsmc_core.controller import Controller
from nftsmc_core.metrics import SETTLE_THRESHOLD, compute_metrics, settle_time
from nftsmc_core.observer import TSMObserver
from nftsmc_core.plants import Plant, example1, example2
from nftsmc_core.sim import (SIGNALS, ControllerOutage, Trace, closed_loop_step, rk4_zoh,
                             simulate)

REPO = pathlib.Path(__file__).resolve().parents[2]
TS = 1e-3


def norm_of(trace):
    return np.linalg.norm(trace.x, axis=1)


# --- the paper's examples converge ------------------------------------------------------

@pytest.mark.parametrize('example', [1, 2])
def test_paper_example_converges_to_norm_below_1e_2_within_6_s_and_stays(closed_loop_run,
                                                                         example):
    trace = closed_loop_run(example)
    metrics = compute_metrics(trace)
    norm = norm_of(trace)
    assert metrics['settle_time'] is not None and metrics['settle_time'] < 6.0
    assert metrics['x_final_norm'] < 1e-2
    # "stays there": every sample from 6 s to the end of the 10 s run is inside the ball
    assert np.all(norm[trace.t >= 6.0] < SETTLE_THRESHOLD)
    np.testing.assert_allclose(metrics['settle_time'], settle_time(trace.t, norm), rtol=0)
    # and it really started outside (the examples' x(0) have ‖x‖ > 1)
    assert norm[0] > 1.0
    assert np.all(np.isfinite(trace['u'])) and not np.any(trace['held'])


@pytest.mark.parametrize('mode', schema.DERIVATIVE_MODES)
def test_example_1_converges_with_analytic_and_with_delayed_derivatives(closed_loop_run, mode):
    trace = closed_loop_run(1, mode)
    assert trace.meta['params']['derivative_mode'] == mode
    metrics = compute_metrics(trace)
    assert metrics['settle_time'] is not None and metrics['settle_time'] < 6.0
    assert metrics['x_final_norm'] < 1e-2


def test_analytic_and_delayed_derivatives_give_different_commands(closed_loop_run):
    # the two modes are really different computations of ḟ, not one code path
    analytic, delayed = closed_loop_run(1, 'analytic'), closed_loop_run(1, 'delayed')
    assert np.max(np.abs(analytic['udot'] - delayed['udot'])) > 1e-6


def test_example_1_closed_loop_crosses_w_zero_with_all_u_finite(closed_loop_run):
    trace = closed_loop_run(1)
    w, s = trace['w'], trace['s']
    crossings = np.flatnonzero(np.sign(w[1:]) != np.sign(w[:-1]))
    assert crossings.size >= 1
    # at (at least) one crossing s is clearly not zero: this is the singular point of Eq. 27
    assert np.max(np.abs(s[crossings])) > 1e-3
    assert np.all(np.isfinite(trace['u'])) and np.all(np.isfinite(trace['udot']))
    assert not np.any(trace['held'])
    # bounded command: well under the default actuator limit, never saturated
    assert np.max(np.abs(trace['u'])) < trace.meta['params']['u_max']
    assert not np.any(trace['saturated'])


def test_example_2_without_control_does_not_converge():
    # u ≡ 0.  The linearisation at the origin, inside |x1| < 1/P:
    # x3' = (-6.8 + 12 P) x1 - 3.9 x2 - x3 = 11.2 x1 - 3.9 x2 - x3, i.e. λ³ + λ² + 3.9 λ - 11.2,
    # has a real root > 0: the origin is unstable, and d0 forces the state away anyway.
    roots = np.roots([1.0, 1.0, 3.9, -11.2])
    assert np.max(roots.real) > 1.0

    plant = example2()
    period, duration = 0.01, 25.0
    samples = int(round(duration / period)) + 1
    t = period * np.arange(samples)
    norms = np.empty((samples, 2))
    # the paper's x(0), and a start near 0: each run on floats (rk4_zoh's fast path, the
    # numpy model's to 1e-12: test_fast_path.py)
    for run, x in enumerate((tuple(float(v) for v in plant.x0), (1e-3, 0.0, 0.0))):
        for k in range(samples):
            norms[k, run] = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
            x = rk4_zoh(plant, k * period, x, 0.0, period, 10)
    late = t >= 5.0
    paper, near_origin = norms[:, 0], norms[:, 1]
    # neither run ever settles into the 1e-2 ball
    assert np.all(np.isnan(settle_time(t, norms)))
    # from the paper's x(0) the state stays far from the origin (docs/theory.md §3: ‖x‖
    # keeps wandering, between 0.8 and 8); asserted with margin: 50 × the settle threshold
    assert paper[late].min() > 0.5
    # started 1e-3 from the origin, the state is pushed away by more than two decades
    assert near_origin[late].max() > 100 * near_origin[0]
    # ... without diverging: both wander on a bounded set, swinging over a wide range
    assert np.all(norms.max(axis=0) < 20.0)
    assert np.all(norms[late].max(axis=0) > 5 * norms[late].min(axis=0))


# --- discrete-time semantics of docs/theory.md §5 -----------------------------------------

def classic_rk4(plant, t, x, u, period, substeps):
    """RK4 in vector form, u held (an independent re-implementation)."""
    h = period / substeps
    x = np.array(x, dtype=float)
    for i in range(substeps):
        ti = t + i * h
        rhs = lambda tt, xx: np.array(plant.rhs(tt, tuple(xx), u), dtype=float)  # noqa: E731
        k1 = rhs(ti, x)
        k2 = rhs(ti + h / 2, x + h / 2 * k1)
        k3 = rhs(ti + h / 2, x + h / 2 * k2)
        k4 = rhs(ti + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def hand_sample_example1(p, t, x, z, d_hat_f, u_prev, ts):
    """One sample of theory §5 for Example 1 with the NFTSMC (analytic ḟ), from the equations."""
    x1, x2, x3 = x
    f = -3 * x3 - 4 * x2 - 2 * x1 + x1 * x2
    b = 1.0
    sgn = lambda a: (a > 0) - (a < 0)                                  # noqa: E731
    # observer, Eqs. 13, 15, and the filter rate
    s_o = z - x3
    common = (-p['k'] * s_o - p['beta'] * sgn(s_o)
              - p['epsilon'] * abs(s_o) ** (p['p0'] / p['q0']) * sgn(s_o) - abs(f) * sgn(s_o))
    d_hat = common - f
    d_hat_f_dot = (d_hat - d_hat_f) / p['tau_d']
    # controller, theory §4, from (x_k, d̂_f,k, d̂_f',k, u_(k-1))
    c1, c0, lam, mu, eta = p['c1'], p['c0'], p['lambda'], p['mu'], p['eta']
    x3_dot = f + b * u_prev + d_hat_f
    s = x3 + c1 * x2 + c0 * x1
    s_dot = x3_dot + c1 * x3 + c0 * x2
    f_dot = (-2 + x2) * x2 + (-4 + x1) * x3 - 3 * x3_dot
    w = s_dot + lam * s
    sigma = s + abs(w) ** (1 / eta) * sgn(w) / mu
    reach = p['kappa'] * abs(sigma) ** eta * sgn(sigma) + p['gamma'] * sigma
    u_dot = (-f_dot - d_hat_f_dot - c1 * x3_dot - c0 * x3 - lam * s_dot
             - mu * eta * max(abs(w), p['w_min']) ** (1 - 1 / eta) * (s_dot + reach)) / b
    u = u_prev + ts * u_dot
    # observer on u_k (Eq. 14), filter step
    z_next = z + ts * (common + b * u)
    d_hat_f_next = d_hat_f + ts * d_hat_f_dot
    return dict(s_o=s_o, d_hat=d_hat, d_hat_f=d_hat_f, d_hat_f_dot=d_hat_f_dot, s=s,
                s_dot=s_dot, w=w, sigma=sigma, udot=u_dot, u=u, z_next=z_next,
                d_hat_f_next=d_hat_f_next)


@pytest.mark.parametrize('x, z_offset, d_hat_f, u_prev, t', [
    ((-1.0, 1.5, 1.0), 0.0, 0.0, 0.0, 0.0),                 # the first sample of Example 1
    ((0.31, -0.42, 0.27), 2e-3, 0.35, 1.4, 2.417),
    ((-0.02, 0.05, -0.11), -7e-4, -0.6, -2.2, 7.9),
])
def test_one_sample_by_hand_equals_closed_loop_step(x, z_offset, d_hat_f, u_prev, t):
    p = schema.for_example(1)
    plant = example1()
    observer = TSMObserver(plant, schema.observer_params(p))
    controller = Controller(plant, schema.controller_params(p))
    observer.reset(x[2])
    observer.z, observer.d_hat_f = np.array(x[2] + z_offset), np.array(d_hat_f)
    controller.reset()
    controller.u = np.array(u_prev)

    sample = closed_loop_step(plant, observer, controller, t, x, TS)
    expected = hand_sample_example1(p, t, x, x[2] + z_offset, d_hat_f, u_prev, TS)
    for name in ('s_o', 'd_hat', 'd_hat_f', 'd_hat_f_dot', 's', 's_dot', 'w', 'sigma', 'udot',
                 'u'):
        np.testing.assert_allclose(sample[name], expected[name], rtol=1e-10, atol=1e-10,
                                   err_msg=name)
    np.testing.assert_allclose(sample['d'], plant.d(t, x, expected['u']), rtol=1e-14)
    assert controller.u == sample['u']

    # the plant holds u_k over [t_k, t_k + Ts) and integrates with RK4 substeps ...
    x_next = rk4_zoh(plant, t, x, sample['u'], TS, p['substeps'])
    np.testing.assert_allclose(x_next, classic_rk4(plant, t, x, expected['u'], TS, p['substeps']),
                               rtol=1e-12, atol=1e-14)
    # ... and sample k+1 sees z_(k+1) = z_k + Ts z'_k(u_k) and d̂_f,(k+1)
    following = closed_loop_step(plant, observer, controller, t + TS, x_next, TS)
    np.testing.assert_allclose(following['s_o'], expected['z_next'] - x_next[2], rtol=1e-10,
                               atol=1e-12)
    np.testing.assert_allclose(following['d_hat_f'], expected['d_hat_f_next'], rtol=1e-10,
                               atol=1e-12)


def test_simulate_is_the_loop_of_theory_section_5_sample_for_sample():
    p = schema.for_example(2)
    plant = example2()
    trace = simulate(plant, p, duration=0.2)
    observer = TSMObserver(plant, schema.observer_params(p))
    controller = Controller(plant, schema.controller_params(p))
    x = tuple(float(v) for v in plant.x0)
    observer.reset(x[2])
    controller.reset()
    for k in range(trace.t.size):
        sample = closed_loop_step(plant, observer, controller, k * TS, x, TS)
        for name in SIGNALS:
            np.testing.assert_allclose(trace[name][k], sample[name], rtol=1e-12, atol=1e-12,
                                       err_msg=f'{name}[{k}]')
        x = classic_rk4(plant, k * TS, x, sample['u'], TS, p['substeps'])


@pytest.mark.parametrize('law, mode', [(law, 'analytic') for law in schema.LAWS]
                         + [('nftsmc', 'delayed')])
def test_a_batch_simulation_equals_n_single_runs(law, mode):
    p = schema.validate({**schema.for_example(1), 'law': law, 'derivative_mode': mode})
    phases = np.array([0.0, 1.1, 4.0])
    x0 = np.array([[-1.0, 0.5, 0.2], [1.5, -0.7, 0.0], [1.0, 0.3, -1.2]])   # shape (3, N)
    batch = simulate(example1(phase=phases), p, duration=0.5, x0=x0)
    assert batch['x1'].shape == (batch.t.size, 3)
    for i, phase in enumerate(phases):
        single = simulate(example1(phase=phase), p, duration=0.5, x0=x0[:, i])
        for name in SIGNALS:
            np.testing.assert_allclose(batch[name][:, i], single[name], rtol=1e-12, atol=1e-12,
                                       err_msg=f'{name}, run {i}')


# --- simulate and Trace bookkeeping --------------------------------------------------------------

@pytest.mark.parametrize('duration, rate', [(0.25, 1000.0), (0.3, 200.0), (0.01, 500.0)])
def test_simulate_samples_k_ts_from_zero_to_the_duration(duration, rate):
    p = schema.validate({**schema.for_example(1), 'rate_hz': rate})
    trace = simulate(example1(), p, duration=duration)
    n = int(round(duration * rate))
    assert trace.t.size == n + 1
    np.testing.assert_allclose(trace.t, np.arange(n + 1) / rate, rtol=1e-12)
    np.testing.assert_allclose(trace.t[-1], duration, rtol=1e-12)
    assert tuple(trace.x[0]) == example1().x0
    assert set(SIGNALS) == set(trace.signals)
    assert trace.meta['plant'] == 'example1' and trace.meta['duration'] == duration


def test_the_first_sample_starts_observer_and_controller_from_rest():
    trace = simulate(example1(), schema.for_example(1), duration=0.01)
    assert trace['s_o'][0] == 0.0 and trace['d_hat_f'][0] == 0.0   # z(0) = x3(0), d̂_f(0) = 0
    # u(0^-) = 0, so u_0 = Ts u̇_0
    np.testing.assert_allclose(trace['u'][0], TS * trace['udot'][0], rtol=1e-12)


def test_simulate_records_only_the_selected_signals():
    trace = simulate(example1(), schema.for_example(1), duration=0.05, record=('x1', 'x2', 'x3', 'u'))
    assert set(trace.signals) == {'x1', 'x2', 'x3', 'u'}
    full = simulate(example1(), schema.for_example(1), duration=0.05)
    np.testing.assert_array_equal(trace['u'], full['u'])


@pytest.mark.parametrize('duration', [0.0, -1.0, float('nan')])
def test_simulate_rejects_a_non_positive_duration(duration):
    with pytest.raises(ValueError, match='duration'):
        simulate(example1(), schema.for_example(1), duration=duration)


def test_trace_rejects_signals_of_the_wrong_length():
    with pytest.raises(ValueError):
        Trace(np.arange(3.0), {'x1': np.zeros(4)})
    with pytest.raises(ValueError):
        Trace(np.zeros((2, 2)), {})


def test_trace_csv_has_a_header_and_one_row_per_sample(tmp_path):
    trace = simulate(example1(), schema.for_example(1), duration=0.02)
    path = tmp_path / 'trace.csv'
    trace.to_csv(path)
    with open(path) as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ['t'] + list(trace.signals)
    assert len(rows) == 1 + trace.t.size
    np.testing.assert_allclose([float(v) for v in rows[-1]],
                               [trace.t[-1]] + [float(trace[n][-1]) for n in trace.signals],
                               rtol=1e-15)


def test_trace_csv_refuses_a_batch(tmp_path):
    batch = simulate(example1(), schema.for_example(1), duration=0.01, x0=np.ones((3, 2)))
    with pytest.raises(ValueError):
        batch.to_csv(tmp_path / 'trace.csv')


# --- the RK4 zero-order-hold integrator ----------------------------------------------------

def test_rk4_zoh_is_exact_for_the_triple_integrator():
    # f = 0, b = 1, d = 0, u held: x1 is a cubic in t, which RK4 integrates exactly
    plant = Plant('chain', lambda t, x: 0.0, lambda t, x: 1.0, lambda t, x, u: 0.0, (0, 0, 0))
    x0, u, period = (0.3, -0.2, 0.5), 1.7, 0.37
    x = rk4_zoh(plant, 0.0, x0, u, period, 3)
    tt = period
    expected = (x0[0] + x0[1] * tt + x0[2] * tt ** 2 / 2 + u * tt ** 3 / 6,
                x0[1] + x0[2] * tt + u * tt ** 2 / 2,
                x0[2] + u * tt)
    np.testing.assert_allclose(x, expected, rtol=1e-13, atol=1e-15)


def test_rk4_zoh_converges_at_fourth_order():
    # Example 1 is smooth (Example 2 has the kink of X(x1), which limits the order)
    plant, x0, u, period = example1(), (-1.0, 1.5, 1.0), 0.4, 0.2
    reference = rk4_zoh(plant, 0.3, x0, u, period, 512)
    errors = [np.linalg.norm(np.subtract(rk4_zoh(plant, 0.3, x0, u, period, m), reference))
              for m in (4, 8)]
    # halving h divides the error by 2^4 = 16 (allow 10 .. 24)
    assert 10 < errors[0] / errors[1] < 24


# --- the core never needs rclpy ---------------------------------------------------------------

IMPORT_WITHOUT_RCLPY = textwrap.dedent('''
    import importlib, importlib.abc, pkgutil, sys

    class NoRclpy(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == 'rclpy' or name.startswith('rclpy.'):
                raise ImportError('rclpy is blocked in this test')
            return None

    sys.meta_path.insert(0, NoRclpy())
    try:
        import rclpy  # noqa: F401
    except ImportError:
        pass
    else:
        sys.exit('the guard did not block rclpy')

    import nftsmc_core
    names = [m.name for m in pkgutil.walk_packages(nftsmc_core.__path__, 'nftsmc_core.')]
    for required in ('functions', 'params', 'plants', 'observer', 'controller', 'sim', 'metrics'):
        assert 'nftsmc_core.' + required in names, required
    for name in names:
        importlib.import_module(name)
    from nftsmc_core import metrics, params, plants, sim
    trace = sim.simulate(plants.example1(), params.for_example(1), duration=0.01)
    metrics.compute_metrics(trace, transient=0.0)
    assert not [m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.')]
    print('imported', len(names), 'modules without rclpy')
''')


def test_the_core_imports_and_runs_with_rclpy_unimportable():
    env = {**os.environ, 'PYTHONPATH': str(REPO / 'src' / 'nftsmc_core')}
    result = subprocess.run([sys.executable, '-c', IMPORT_WITHOUT_RCLPY], env=env,
                            capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert 'without rclpy' in result.stdout


def test_the_closed_loop_calls_every_plant_function_time_first():
    # observer, controller (ḟ, ḃ by central differences), disturbance and RK4 substeps
    calls = []

    def f(t, x):
        calls.append((t, x))
        return -x[0] - 3.0 * x[1] - 3.0 * x[2]

    def b(t, x):
        calls.append((t, x))
        return 1.0 + 0.0 * t

    def d(t, x, u):
        calls.append((t, x))
        return 0.1 * np.sin(t) + 0.0 * u

    duration = 0.01
    simulate(Plant('spy', f, b, d, (0.1, 0.0, 0.0)), schema.for_example(1), duration=duration)
    assert len(calls) > 40
    for t, x in calls:
        assert np.ndim(t) == 0 and -1e-12 <= t <= duration + 1e-5, t
        assert len(x) == 3 and all(np.ndim(v) == 0 for v in x), x


def _input_plant():
    """Example 1's nominal model whose disturbance is the input the plant holds: d = u, so
    a trace's d shows what the plant applied."""
    example = example1()
    return Plant(name='held_input', f=example.f, b=example.b, d=lambda t, x, u: u + 0.0 * x[0],
                 x0=example.x0, grad_f=example.grad_f)


@pytest.mark.parametrize('safe_command, timeout', [('zero', 10.0), ('zero', 10.5),
                                                   ('hold', 10.0)])
def test_a_controller_outage_holds_then_applies_the_safe_command_past_command_timeout(
        safe_command, timeout):
    params = schema.validate({**schema.for_example(1), 'rate_hz': 250.0,
                              'command_timeout': timeout, 'safe_command': safe_command})
    start, end = 100, 150
    trace = simulate(_input_plant(), params, duration=200 / 250.0,
                     outages=[ControllerOutage(start, end)])
    last = trace['u'][start - 1]
    safe_from = start + int(np.ceil(timeout))      # the plant fires once that many went out
    held = trace['d'][start:end + 1]               # the u each sample was taken with
    expected = np.where(np.arange(start, end + 1) < safe_from, last,
                        0.0 if safe_command == 'zero' else last)
    np.testing.assert_array_equal(held, expected)
    assert np.all(np.isnan(trace['u'][start:end])) and np.isfinite(trace['u'][end])
    # a fresh controller answers sample `end`: u_(k-1) = 0 and no integrator state
    fresh = Controller(_input_plant(), schema.controller_params(params))
    estimate = (trace['d_hat_f'][end], trace['d_hat_f_dot'][end])
    first = fresh.step(0.0, tuple(trace.x[end]), *estimate, 1 / 250.0)
    assert trace['u'][end] == pytest.approx(float(first.u), abs=1e-12)
