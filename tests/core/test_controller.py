"""Control laws on the state surface and the discrete controller (nftsmc_core.controller)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from nftsmc_core import params as schema
from nftsmc_core.controller import (Controller, ftsmc_udot, nftsmc_udot, pole_placement_gains,
                                    pole_placement_u, smc_u, state_surface)
from nftsmc_core.plants import example1, example2

PROPERTY = settings(max_examples=150, deadline=None)
TS = 1e-3


def params_with(**values):
    return schema.validate({**schema.for_example(1), **values})


def signed_power(a, r):
    return np.abs(a) ** r * np.sign(a)


# --- pole placement ----------------------------------------------------------------------

@pytest.mark.parametrize('poles, expected', [
    ((-2, -2, -2), (8, 12, 6)),          # (s + 2)^3 = s^3 + 6 s^2 + 12 s + 8
    ((-1, -2, -3), (6, 11, 6)),          # s^3 + 6 s^2 + 11 s + 6
    ((-5, -5, -5), (125, 75, 15)),
    ((-1 + 1j, -1 - 1j, -2), (4, 6, 4)),  # (s^2 + 2 s + 2)(s + 2)
])
def test_pole_placement_gains_are_the_characteristic_polynomial_coefficients(poles, expected):
    np.testing.assert_allclose(pole_placement_gains(poles), expected, rtol=1e-12)


@pytest.mark.parametrize('x, d_hat', [((-1.0, 1.5, 1.0), 0.3), ((0.2, -0.4, 2.0), -1.1)])
def test_pole_placement_law_makes_x3_dot_minus_k_bar_times_x(x, d_hat):
    p = params_with(law='pole_placement', pp_poles=(-1.0, -2.0, -3.0))
    f, b = 1.7, 2.5
    u = pole_placement_u(x, f, b, d_hat, p)
    # with d = d̂_f: x3' = f + b u + d = -(6 x1 + 11 x2 + 6 x3)
    np.testing.assert_allclose(f + b * u + d_hat, -(6 * x[0] + 11 * x[1] + 6 * x[2]), rtol=1e-12)


@pytest.mark.parametrize('x', [(-1.0, 1.5, 1.0), (0.2, -0.4, 2.0), (0.0, 0.0, 0.0)])
def test_classic_smc_makes_s_dot_minus_lambda_s_minus_k_sgn_s(x):
    p = params_with(law='smc')
    f, b, d_hat = -0.7, 1.5, 0.2
    s = state_surface(x, p['c1'], p['c0'])
    u = smc_u(x, s, f, b, d_hat, p)
    s_dot = f + b * u + d_hat + p['c1'] * x[2] + p['c0'] * x[1]
    np.testing.assert_allclose(s_dot, -p['lambda'] * s - p['smc_gain'] * np.sign(s), atol=1e-12)


def test_state_surface_is_x3_plus_c1_x2_plus_c0_x1():
    assert state_surface((1.0, 2.0, 3.0), 4.0, 5.0) == 3.0 + 8.0 + 5.0


# --- NFTSMC and FTSMC reach their reaching laws ---------------------------------------------

magnitudes = st.floats(min_value=-100.0, max_value=100.0, allow_nan=False)
gains = st.one_of(st.floats(min_value=0.2, max_value=5.0), st.floats(min_value=-5.0, max_value=-0.2))


@PROPERTY
@given(s=magnitudes, w_abs=st.floats(min_value=1e-3, max_value=1e3),
       w_sign=st.sampled_from([-1.0, 1.0]), s_ddot_free=magnitudes, b=gains,
       eta=st.floats(min_value=0.55, max_value=0.95))
def test_nftsmc_udot_gives_eq_31_reaching_law_where_w_is_above_the_floor(s, w_abs, w_sign,
                                                                        s_ddot_free, b, eta):
    # σ = s + (1/μ) sig(w)^(1/η)  =>  σ' = ṡ + (1/(μη)) |w|^(1/η - 1) ẇ,  ẇ = s̈ + λ ṡ,
    # s̈ = s_ddot_free + b u̇; the law must give σ' = -κ sig(σ)^η - γ σ (Eq. 31).
    p = params_with(eta=eta)
    lam, mu = p['lambda'], p['mu']
    w = w_sign * w_abs
    s_dot = w - lam * s
    u_dot, w_out, sigma = nftsmc_udot(s, s_dot, s_ddot_free, b, p)
    np.testing.assert_allclose(w_out, w, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sigma, s + signed_power(w, 1 / eta) / mu, rtol=1e-12, atol=1e-12)
    w_dot = s_ddot_free + b * u_dot + lam * s_dot
    sigma_dot = s_dot + abs(w) ** (1 / eta - 1) * w_dot / (mu * eta)
    target = -p['kappa'] * signed_power(sigma, eta) - p['gamma'] * sigma
    scale = abs(s_dot) + abs(abs(w) ** (1 / eta - 1) * w_dot / (mu * eta)) + abs(target) + 1.0
    np.testing.assert_allclose(sigma_dot, target, rtol=0, atol=1e-9 * scale)


@PROPERTY
@given(s=magnitudes, w=st.floats(min_value=-1e-3, max_value=1e-3), s_ddot_free=magnitudes,
       b=gains)
def test_nftsmc_udot_uses_the_floor_w_min_inside_the_singular_band(s, w, s_ddot_free, b):
    p = params_with()
    lam, mu, eta = p['lambda'], p['mu'], p['eta']
    s_dot = w - lam * s
    u_dot, _, sigma = nftsmc_udot(s, s_dot, s_ddot_free, b, p)
    factor = p['w_min'] ** (1 - 1 / eta)
    w_dot = -mu * eta * factor * (s_dot + p['kappa'] * signed_power(sigma, eta) + p['gamma'] * sigma)
    expected = (w_dot - lam * s_dot - s_ddot_free) / b
    np.testing.assert_allclose(u_dot, expected, rtol=1e-10, atol=1e-10)


@PROPERTY
@given(s_abs=st.floats(min_value=1e-6, max_value=100.0), s_sign=st.sampled_from([-1.0, 1.0]),
       s_dot=magnitudes, s_ddot_free=magnitudes, b=gains)
def test_ftsmc_udot_gives_eq_21_where_s_is_not_zero(s_abs, s_sign, s_dot, s_ddot_free, b):
    # σ = ṡ + λ s + μ sig(s)^η (Eq. 20)  =>  σ' = s̈ + λ ṡ + μ η |s|^(η-1) ṡ = -κ sig(σ)^η - γ σ.
    p = params_with()
    lam, mu, eta = p['lambda'], p['mu'], p['eta']
    s = s_sign * s_abs
    u_dot, w, sigma = ftsmc_udot(s, s_dot, s_ddot_free, b, p)
    np.testing.assert_allclose(sigma, s_dot + lam * s + mu * signed_power(s, eta), rtol=1e-12,
                               atol=1e-12)
    s_ddot = s_ddot_free + b * u_dot
    singular = mu * eta * abs(s) ** (eta - 1) * s_dot
    sigma_dot = s_ddot + lam * s_dot + singular
    target = -p['kappa'] * signed_power(sigma, eta) - p['gamma'] * sigma
    scale = abs(s_ddot) + abs(lam * s_dot) + abs(singular) + abs(target) + 1.0
    np.testing.assert_allclose(sigma_dot, target, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize('s', [-2.0, -0.3, 0.01, 0.5, 3.0])
def test_on_sigma_zero_the_surface_obeys_the_fast_terminal_law(s):
    # σ = 0  <=>  sig(w)^(1/η) = -μ s  <=>  w = ṡ + λ s = -μ^η sig(s)^η
    p = params_with()
    lam, mu, eta = p['lambda'], p['mu'], p['eta']
    s_dot = -lam * s - mu ** eta * signed_power(s, eta)
    _, _, sigma = nftsmc_udot(s, s_dot, 0.0, 1.0, p)
    np.testing.assert_allclose(sigma, 0.0, atol=1e-12)


# --- the singularity: crossing w = 0, and s -> 0 ---------------------------------------------

def nftsmc_bound(s, s_dot, s_ddot_free, b, p):
    """A-priori bound of |u̇| from the formula: the floored factor is at most w_min^(1-1/η)."""
    eta, mu = p['eta'], p['mu']
    w = s_dot + p['lambda'] * s
    sigma = s + np.abs(w) ** (1 / eta) / mu * np.sign(w)
    reach = np.abs(s_dot) + p['kappa'] * np.abs(sigma) ** eta + p['gamma'] * np.abs(sigma)
    return (mu * eta * p['w_min'] ** (1 - 1 / eta) * reach + p['lambda'] * np.abs(s_dot)
            + np.abs(s_ddot_free)) / abs(b)


@pytest.mark.parametrize('s', [0.5, -0.5, 2.0, 1e-3])
def test_nftsmc_udot_stays_bounded_and_continuous_while_w_crosses_zero_with_s_nonzero(s):
    p = params_with()
    w = np.concatenate([np.linspace(-1e-2, 1e-2, 4001), [0.0, 1e-300, -1e-300, 1e-15, -1e-15]])
    w = np.sort(w)
    s_dot = w - p['lambda'] * s
    s_ddot_free, b = 0.8, 1.0
    u_dot, w_out, _ = nftsmc_udot(np.full_like(w, s), s_dot, s_ddot_free, b, p)
    assert np.any(w_out < 0) and np.any(w_out > 0) and np.any(w_out == 0)   # it does cross
    assert np.all(np.isfinite(u_dot))
    assert np.all(np.abs(u_dot) <= nftsmc_bound(s, s_dot, s_ddot_free, b, p) * (1 + 1e-12))
    # continuous through w = 0: neighbouring samples differ by a small fraction of the bound
    jumps = np.abs(np.diff(u_dot))
    assert np.max(jumps) < 1e-2 * np.max(nftsmc_bound(s, s_dot, s_ddot_free, b, p))


@pytest.mark.parametrize('bound', [1e3, 1e6, 1e9, 1e12])
@pytest.mark.parametrize('s_dot', [1.0, -0.5])
def test_ftsmc_udot_exceeds_any_bound_as_s_tends_to_zero_with_s_dot_nonzero(bound, s_dot):
    # |u̇| >= μη|s|^(η-1)|ṡ| - (terms bounded as s -> 0); choose s where the singular term is
    # 2·bound: s_B = (μη|ṡ| / (2 bound))^(1/(1-η)).
    p = params_with()
    eta, mu = p['eta'], p['mu']
    s_b = (mu * eta * abs(s_dot) / (2 * bound)) ** (1 / (1 - eta))
    for s in (s_b, -s_b):
        ftsmc, _, _ = ftsmc_udot(s, s_dot, 0.8, 1.0, p)
        nftsmc, _, _ = nftsmc_udot(s, s_dot, 0.8, 1.0, p)
        assert abs(ftsmc) > bound
        # the NFTSMC, at the same (s, ṡ), stays under its a-priori bound, fixed as s -> 0
        assert abs(nftsmc) <= nftsmc_bound(s, s_dot, 0.8, 1.0, p) * (1 + 1e-12)
        assert nftsmc_bound(s, s_dot, 0.8, 1.0, p) < 1e4


def test_ftsmc_udot_grows_without_bound_monotonically_as_s_shrinks():
    p = params_with()
    s = np.logspace(-1, -15, 15)
    u_dot, _, _ = ftsmc_udot(s, 1.0, 0.0, 1.0, p)
    assert np.all(np.diff(np.abs(u_dot)) > 0)
    assert not np.isfinite(ftsmc_udot(0.0, 1.0, 0.0, 1.0, p)[0])


def test_without_a_meaningful_floor_the_nftsmc_factor_is_singular_at_w_zero():
    # the floor w_min is what bounds the law: with a tiny floor u̇ near w = 0 is huge
    s, w = 0.5, 1e-12
    bounded = nftsmc_udot(s, w - 10 * s, 0.0, 1.0, params_with(w_min=1e-3))[0]
    unbounded = nftsmc_udot(s, w - 10 * s, 0.0, 1.0, params_with(w_min=1e-15))[0]
    assert abs(unbounded) > 1e4 * abs(bounded)


def test_controller_holds_u_when_the_ftsmc_is_singular_at_s_zero():
    p = params_with(law='ftsmc')
    x = (1.0, -1.0, 0.0)                                 # s = 0 + 4 (-1) + 4 (1) = 0
    controller = Controller(example1(), schema.controller_params(p))
    controller.reset()
    controller.u = np.array(0.25)
    out = controller.step(0.5, x, 0.0, 0.0, TS)
    assert out.s == 0.0 and out.s_dot != 0.0
    assert bool(out.held) and out.u == 0.25 and out.u_dot == 0.0


# --- the discrete controller --------------------------------------------------------------

def hand_nftsmc_example1(x, u_prev, d_hat_f, d_hat_f_dot, p):
    """u̇ of theory §4 for Example 1 (b = 1, ḃ = 0), analytic ḟ, written out independently."""
    x1, x2, x3 = x
    c1, c0, lam, mu, eta = p['c1'], p['c0'], p['lambda'], p['mu'], p['eta']
    f = -3 * x3 - 4 * x2 - 2 * x1 + x1 * x2
    x3_dot = f + u_prev + d_hat_f
    s = x3 + c1 * x2 + c0 * x1
    s_dot = x3_dot + c1 * x3 + c0 * x2
    f_dot = (-2 + x2) * x2 + (-4 + x1) * x3 - 3 * x3_dot
    w = s_dot + lam * s
    sigma = s + signed_power(w, 1 / eta) / mu
    factor = max(abs(w), p['w_min']) ** (1 - 1 / eta)
    reach = p['kappa'] * signed_power(sigma, eta) + p['gamma'] * sigma
    return (-f_dot - d_hat_f_dot - c1 * x3_dot - c0 * x3 - lam * s_dot
            - mu * eta * factor * (s_dot + reach))


@pytest.mark.parametrize('x, u_prev, d_hat_f, d_hat_f_dot', [
    ((-1.0, 1.5, 1.0), 0.0, 0.0, 0.0),
    ((0.3, -0.2, 0.1), 1.2, 0.4, -3.0),
    ((0.01, 0.02, -0.05), -0.6, -0.2, 12.0),
])
def test_nftsmc_step_integrates_udot_into_u(x, u_prev, d_hat_f, d_hat_f_dot):
    p = params_with()
    controller = Controller(example1(), schema.controller_params(p))
    controller.reset()
    controller.u = np.array(u_prev)
    out = controller.step(0.2, x, d_hat_f, d_hat_f_dot, TS)
    expected_udot = hand_nftsmc_example1(x, u_prev, d_hat_f, d_hat_f_dot, p)
    np.testing.assert_allclose(out.u_dot, expected_udot, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out.u, u_prev + TS * expected_udot, rtol=1e-12, atol=1e-12)
    assert controller.u == out.u and not out.saturated and not out.held


@pytest.mark.parametrize('law', ['pole_placement', 'smc'])
def test_direct_laws_report_udot_as_the_backward_difference(law):
    p = params_with(law=law)
    controller = Controller(example1(), schema.controller_params(p))
    controller.reset()
    controller.u = np.array(0.4)
    x = (0.3, -0.2, 0.1)
    out = controller.step(0.2, x, 0.1, 0.0, TS)
    f = example1().f(0.2, x)
    expected = (pole_placement_u(x, f, 1.0, 0.1, p) if law == 'pole_placement'
                else smc_u(x, state_surface(x, 4.0, 4.0), f, 1.0, 0.1, p))
    np.testing.assert_allclose(out.u, expected, rtol=1e-12)
    np.testing.assert_allclose(out.u_dot, (expected - 0.4) / TS, rtol=1e-9)


def test_first_step_starts_from_u_zero():
    controller = Controller(example1(), schema.controller_params(params_with()))
    out = controller.step(0.0, (-1.0, 1.5, 1.0), 0.0, 0.0, TS)
    expected = hand_nftsmc_example1((-1.0, 1.5, 1.0), 0.0, 0.0, 0.0, params_with())
    np.testing.assert_allclose(out.u, TS * expected, rtol=1e-12)


def test_delayed_mode_uses_the_backward_difference_of_f_and_zero_at_the_first_sample():
    # Remark 3: ḟ ≈ (f(t) - f(t - h)) / h; at k = 0 there is no history, so ḟ = 0.
    p = params_with(derivative_mode='delayed')
    plant = example1()
    controller = Controller(plant, schema.controller_params(p))
    controller.reset()
    x0, x1 = (-1.0, 1.5, 1.0), (-0.9985, 1.501, 0.99)
    first = controller.step(0.0, x0, 0.0, 0.0, TS)
    second = controller.step(TS, x1, 0.0, 0.0, TS)
    for out, x, f_dot, u_prev in ((first, x0, 0.0, 0.0),
                                  (second, x1, (plant.f(TS, x1) - plant.f(0.0, x0)) / TS,
                                   first.u)):
        f = plant.f(0.0, x)
        x3_dot = f + u_prev
        s = state_surface(x, 4.0, 4.0)
        s_dot = x3_dot + 4 * x[2] + 4 * x[1]
        free = f_dot + 4 * x3_dot + 4 * x[2]
        expected, _, _ = nftsmc_udot(s, s_dot, free, 1.0, p)
        np.testing.assert_allclose(out.u_dot, expected, rtol=1e-9)


@pytest.mark.parametrize('law', schema.LAWS)
def test_without_the_observer_the_estimate_is_ignored(law):
    p = params_with(law=law, use_observer=False)
    outputs = []
    for d_hat_f, d_hat_f_dot in ((0.0, 0.0), (5.0, -40.0), (np.nan, np.nan)):
        controller = Controller(example2(), schema.controller_params(p))
        controller.reset()
        outputs.append(controller.step(0.3, (0.5, 1.0, 1.0), d_hat_f, d_hat_f_dot, TS))
    for out in outputs[1:]:
        assert out.u == outputs[0].u and not out.held


@pytest.mark.parametrize('law', ['nftsmc', 'ftsmc'])
def test_saturation_clips_u_and_holds_the_integrator_at_the_limit(law):
    # far from the origin the law asks for a large u; the command is clipped and flagged,
    # and the integrator state is the clipped u (no windup): it leaves the limit at once
    p = params_with(law=law, u_max=0.5)
    controller = Controller(example1(), schema.controller_params(p))
    controller.reset()
    x_far = (-3.0, 4.0, 5.0)
    for _ in range(50):
        out = controller.step(0.0, x_far, 0.0, 0.0, TS)
    assert abs(out.u) == 0.5 and bool(out.saturated)
    limit = float(out.u)
    back = controller.step(0.0, tuple(-v for v in x_far), 0.0, 0.0, TS)
    assert abs(back.u) < 0.5 and np.sign(back.u_dot) == -np.sign(limit)


def test_parameters_replaced_between_steps_take_effect():
    controller = Controller(example1(),
                            schema.controller_params(params_with(law='pole_placement')))
    controller.reset()
    x = (-3.0, 4.0, 5.0)
    free = controller.step(0.0, x, 0.0, 0.0, TS)
    controller.params = schema.controller_params(params_with(law='pole_placement', u_max=0.1))
    clipped = controller.step(0.0, x, 0.0, 0.0, TS)
    assert abs(free.u) > 0.1 and abs(clipped.u) == 0.1


@pytest.mark.parametrize('law', schema.LAWS)
@pytest.mark.parametrize('mode', schema.DERIVATIVE_MODES)
def test_a_batch_step_equals_single_steps(law, mode):
    p = params_with(law=law, derivative_mode=mode)
    xs = np.array([[-1.0, 0.3, 0.01], [1.5, -0.2, 0.02], [1.0, 0.1, -0.05]])
    d_hat, d_hat_dot = np.array([0.0, 0.4, -0.2]), np.array([0.0, -3.0, 12.0])
    batch = Controller(example1(), schema.controller_params(p))
    batch.reset((3,))
    singles = [Controller(example1(), schema.controller_params(p)) for _ in range(3)]
    for k in range(3):       # several steps, so the delayed mode has history
        out = batch.step(k * TS, tuple(xs * (1 - 0.01 * k)), d_hat, d_hat_dot, TS)
        for i, single in enumerate(singles):
            one = single.step(k * TS, tuple(xs[:, i] * (1 - 0.01 * k)), d_hat[i], d_hat_dot[i], TS)
            np.testing.assert_allclose(out.u[i], one.u, rtol=1e-12, atol=1e-15)


# --- properties: finite, bounded, NaN-safe --------------------------------------------------

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
states = st.tuples(finite, finite, finite)
configs = dict(law=st.sampled_from(schema.LAWS), use_observer=st.booleans(),
               mode=st.sampled_from(schema.DERIVATIVE_MODES), example=st.sampled_from([1, 2]))


def make_controller(law, use_observer, mode, example, **extra):
    p = schema.validate({**schema.for_example(example), 'law': law, 'use_observer': use_observer,
                         'derivative_mode': mode, **extra})
    controller = Controller((example1 if example == 1 else example2)(),
                            schema.controller_params(p))
    controller.reset()
    return controller


@PROPERTY
@given(x=states, x_before=states, d_hat=finite, d_hat_dot=finite, u_prev=finite,
       t=st.floats(min_value=0.0, max_value=100.0), **configs)
def test_control_outputs_are_finite_for_finite_inputs(x, x_before, d_hat, d_hat_dot, u_prev, t,
                                                      law, use_observer, mode, example):
    controller = make_controller(law, use_observer, mode, example)
    controller.step(t, x_before, d_hat, d_hat_dot, TS)     # history for the delayed mode
    controller.u = np.array(np.clip(u_prev, -100, 100))
    out = controller.step(t + TS, x, d_hat, d_hat_dot, TS)
    for name in ('u', 'u_dot', 's', 's_dot', 'w', 'sigma'):
        assert np.isfinite(getattr(out, name)), name


@PROPERTY
@given(x=states, d_hat=finite, d_hat_dot=finite, u_max=st.floats(min_value=1e-3, max_value=50.0),
       steps=st.integers(min_value=1, max_value=5), **configs)
def test_u_never_exceeds_u_max(x, d_hat, d_hat_dot, u_max, steps, law, use_observer, mode,
                               example):
    controller = make_controller(law, use_observer, mode, example, u_max=u_max)
    for k in range(steps):
        out = controller.step(k * TS, x, d_hat, d_hat_dot, TS)
        assert abs(out.u) <= u_max
        if out.saturated:
            assert abs(out.u) == u_max


@PROPERTY
@given(x=states, nan_at=st.sets(st.sampled_from([0, 1, 2]), min_size=1), d_hat=finite,
       u_prev=st.floats(min_value=-100.0, max_value=100.0), **configs)
def test_a_nan_state_never_produces_a_non_finite_u_the_controller_holds(x, nan_at, d_hat, u_prev,
                                                                        law, use_observer, mode,
                                                                        example):
    controller = make_controller(law, use_observer, mode, example)
    controller.step(0.0, x, d_hat, 0.0, TS)
    controller.u = np.array(u_prev)
    bad = tuple(np.nan if i in nan_at else v for i, v in enumerate(x))
    out = controller.step(TS, bad, d_hat, 0.0, TS)
    assert bool(out.held)
    assert out.u == u_prev and out.u_dot == 0.0
    assert controller.u == u_prev


@PROPERTY
@given(x=states, u_prev=st.floats(min_value=-100.0, max_value=100.0),
       law=configs['law'], mode=configs['mode'], example=configs['example'])
def test_a_nan_estimate_is_held_when_the_observer_is_used(x, u_prev, law, mode, example):
    controller = make_controller(law, True, mode, example)
    controller.reset()
    controller.u = np.array(u_prev)
    out = controller.step(0.1, x, np.nan, np.nan, TS)
    assert bool(out.held) and out.u == u_prev


# --- the controller's own parameters ------------------------------------------------------

def test_the_controller_reads_exactly_its_own_parameters(names_read):
    read, logged = names_read
    for law in schema.LAWS:
        for mode in schema.DERIVATIVE_MODES:
            for use_observer in (True, False):
                p = params_with(law=law, derivative_mode=mode, use_observer=use_observer)
                controller = Controller(example2(), logged(schema.controller_params(p)))
                for k in range(2):
                    controller.step(k * TS, (0.3, -0.2, 0.1), 0.1, -2.0, TS)
    assert read == set(schema.CONTROLLER_PARAMS)


@pytest.mark.parametrize('values, message', [
    (dict(params_with()), r'unknown: .*input_limit.*rate_hz'),      # a whole set, unvalidated
    ({**schema.controller_params(params_with()), 'drop_rate': 0.0}, 'unknown: drop_rate$'),
    ({n: v for n, v in schema.controller_params(params_with()).items() if n != 'u_max'},
     'missing: u_max$'),
])
def test_the_controller_refuses_parameters_other_than_its_own(values, message):
    with pytest.raises(ValueError, match=message):
        Controller(example1(), values)
