"""Plant models of Eq. 2 and the paper's Examples 1 and 2 (nftsmc_core.plants)."""
import sys
import textwrap

import numpy as np
import pytest

from nftsmc_core.plants import EXAMPLES, Plant, example1, example2, load_plant

# Sample states and times away from the kinks of Example 2's X(x1) at |x1| = 1/P = 2/3.
POINTS = [((-1.0, 1.5, 1.0), 0.0), ((0.3, -0.2, 0.7), 0.25), ((1.2, 2.0, -3.0), 1.7),
          ((-2.5, 0.4, 0.1), 4.0), ((0.05, 0.01, -0.02), 9.3)]


def paper_example1(t, x, phase=0.0):
    """Eq. 33 written out independently: (f, b, Δf + d0)."""
    x1, x2, x3 = x
    f = -3 * x3 - 4 * x2 - 2 * x1 + x1 * x2
    d = 0.39 * np.sin(x1 * x2 + x3 * np.sqrt(t)) + 0.6 * np.sin(10 * t + phase)
    return f, 1.0, d


def paper_example2(t, x, phase=0.0):
    """Eqs. 34-35 written out independently, with the piecewise X(x1) of Eq. 35."""
    x1, x2, x3 = x
    P = 1.5
    X = P * x1 if abs(x1) < 1 / P else np.sign(x1)
    f = -6.8 * x1 - 3.9 * x2 - x3 + 12 * X
    return f, 1.0, -0.8 * np.cos(5 * t + phase)


@pytest.mark.parametrize('factory, reference', [(example1, paper_example1),
                                                (example2, paper_example2)])
@pytest.mark.parametrize('x, t', POINTS + [((0.5, 1.0, 1.0), 2.0), ((-0.9, 0.0, 0.0), 0.5)])
@pytest.mark.parametrize('phase', [0.0, 1.3])
def test_example_models_match_the_papers_equations(factory, reference, x, t, phase):
    plant = factory(phase=phase)
    f, b, d = reference(t, x, phase)
    np.testing.assert_allclose(plant.f(t, x), f, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(plant.b(t, x), b, rtol=0, atol=0)
    np.testing.assert_allclose(plant.d(t, x, 0.7), d, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize('x1, expected', [(0.0, 0.0), (0.5, 0.75), (-0.5, -0.75),
                                          (0.66, 0.99), (1.0, 1.0), (-3.0, -1.0)])
def test_example2_lure_nonlinearity_is_p_x1_inside_and_sgn_outside(x1, expected):
    # f(x1, 0, 0) = -6.8 x1 + 12 X(x1)
    plant = example2()
    np.testing.assert_allclose(plant.f(0.0, (x1, 0.0, 0.0)), -6.8 * x1 + 12 * expected,
                               rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize('factory, x0', [(example1, (-1.0, 1.5, 1.0)), (example2, (0.5, 1.0, 1.0))])
def test_examples_start_from_the_papers_initial_state(factory, x0):
    plant = factory()
    assert tuple(plant.x0) == x0
    assert plant.example == EXAMPLES[plant.example]().example


@pytest.mark.parametrize('factory', [example1, example2])
@pytest.mark.parametrize('x, t', POINTS)
def test_rhs_is_the_chain_of_integrators_of_eq_2(factory, x, t):
    plant = factory()
    u = -0.8
    x1_dot, x2_dot, x3_dot = plant.rhs(t, x, u)
    assert (x1_dot, x2_dot) == (x[1], x[2])
    np.testing.assert_allclose(x3_dot, plant.f(t, x) + plant.b(t, x) * u + plant.d(t, x, u),
                               rtol=1e-14)


@pytest.mark.parametrize('factory', [example1, example2])
@pytest.mark.parametrize('x, t', POINTS)
def test_analytic_gradients_agree_with_central_differences(factory, x, t):
    plant = factory()
    h = 1e-6
    expected = []
    for i in range(3):
        hi, lo = list(x), list(x)
        hi[i] += h
        lo[i] -= h
        expected.append((plant.f(t, hi) - plant.f(t, lo)) / (2 * h))
    expected.append((plant.f(t + h, x) - plant.f(t - h, x)) / (2 * h) if t > 0 else 0.0)
    np.testing.assert_allclose(plant.gradient('f', t, x), expected, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(plant.gradient('b', t, x), (0, 0, 0, 0), atol=0)


@pytest.mark.parametrize('factory', [example1, example2])
@pytest.mark.parametrize('x, t', POINTS)
def test_time_derivative_is_the_derivative_along_the_given_flow(factory, x, t):
    plant = factory()
    x3_dot = 0.9
    v = np.array([x[1], x[2], x3_dot])
    h = 1e-6
    ahead, behind = np.array(x) + h * v, np.array(x) - h * v
    expected = (plant.f(t, ahead) - plant.f(t, behind)) / (2 * h)  # ∂f/∂t = 0 for both examples
    np.testing.assert_allclose(plant.time_derivative('f', t, x, x3_dot), expected,
                               rtol=1e-6, atol=1e-6)


def time_varying_plant(with_gradients):
    """f = x1 x3 + sin(2 t) x2, b = 2 + cos(x1): gradients known in closed form."""
    def f(t, x):
        return x[0] * x[2] + np.sin(2 * t) * x[1]

    def b(t, x):
        return 2.0 + np.cos(x[0])

    def grad_f(t, x):
        return x[2], np.sin(2 * t), x[0], 2 * np.cos(2 * t) * x[1]

    def grad_b(t, x):
        return -np.sin(x[0]), 0.0, 0.0, 0.0

    return Plant('tv', f, b, lambda t, x, u: 0.0, (0.0, 0.0, 0.0),
                 grad_f if with_gradients else None, grad_b if with_gradients else None)


@pytest.mark.parametrize('which', ['f', 'b'])
@pytest.mark.parametrize('x, t', POINTS)
def test_a_plant_without_gradients_falls_back_to_numerical_differences(which, x, t):
    exact = time_varying_plant(with_gradients=True).gradient(which, t, x)
    numeric = time_varying_plant(with_gradients=False).gradient(which, t, x)
    # central differences in x (error ~h^2), forward in t (error ~h = 1e-6)
    np.testing.assert_allclose(numeric, exact, rtol=1e-5, atol=1e-5)


def time_first_plant(calls):
    """A plant whose f, b, d record what they are called with: (name, t, x[, u])."""
    def f(t, x):
        calls.append(('f', t, tuple(x)))
        return -x[0] - x[1] - x[2] + 0.1 * np.sin(t)

    def b(t, x):
        calls.append(('b', t, tuple(x)))
        return 1.0 + 0.0 * t

    def d(t, x, u):
        calls.append(('d', t, tuple(x), u))
        return 0.2 * np.cos(t) + 0.0 * u

    return Plant('spy', f, b, d, (0.1, 0.2, 0.3))


def test_every_plant_method_calls_the_model_time_first_then_state_then_input():
    calls = []
    plant = time_first_plant(calls)
    t, x, u = 0.75, (0.1, -0.2, 0.3), -0.4
    plant.rhs(t, x, u)
    plant.gradient('f', t, x)
    plant.time_derivative('b', t, x, 0.9)
    assert {call[0] for call in calls} == {'f', 'b', 'd'}
    for call in calls:
        assert call[1] == pytest.approx(t, abs=1e-5), call     # t, or t + h (∂/∂t)
        assert np.shape(call[2]) == (3,), call
        np.testing.assert_allclose(call[2], x, atol=1e-5)     # x, or x ± h (∂/∂x_i)
    assert [call[3] for call in calls if call[0] == 'd'] == [u]


def test_plant_models_work_elementwise_on_a_batch_of_states():
    phases = np.array([0.0, 0.5, 2.0])
    plant = example1(phase=phases)
    xs = np.array([p[0] for p in POINTS[:3]]).T          # shape (3, N)
    t = 0.6
    f, d = plant.f(t, xs), plant.d(t, xs, 0.0)
    assert f.shape == d.shape == (3,)
    for i, phase in enumerate(phases):
        single = example1(phase=phase)
        column = tuple(xs[:, i])
        np.testing.assert_allclose(f[i], single.f(t, column), rtol=1e-15)
        np.testing.assert_allclose(d[i], single.d(t, column, 0.0), rtol=1e-14)
    assert np.broadcast(plant.b(t, xs), f).shape == (3,)


@pytest.mark.parametrize('x0', [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), ()])
def test_plant_rejects_an_initial_state_without_three_values(x0):
    with pytest.raises(ValueError, match='x0'):
        Plant('bad', lambda t, x: 0.0, lambda t, x: 1.0, lambda t, x, u: 0.0, x0)


@pytest.mark.parametrize('spec, example', [('example1', 1), ('example2', 2), ('1', 1), ('2', 2)])
def test_load_plant_resolves_the_paper_examples(spec, example):
    plant = load_plant(spec)
    assert isinstance(plant, Plant) and plant.example == example


@pytest.fixture
def user_plant_module(tmp_path, monkeypatch):
    """An importable module ``user_plants_for_test`` holding a Plant, a factory and a non-plant."""
    (tmp_path / 'user_plants_for_test.py').write_text(textwrap.dedent('''
        from nftsmc_core.plants import Plant

        def make():
            return Plant('user', lambda t, x: -x[0], lambda t, x: 2.0,
                         lambda t, x, u: 0.0, (0.1, 0.2, 0.3))

        PLANT = make()
        NOT_A_PLANT = 42
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield 'user_plants_for_test'
    sys.modules.pop('user_plants_for_test', None)


@pytest.mark.parametrize('attribute', ['PLANT', 'make'])
def test_load_plant_resolves_a_user_plant_or_factory(user_plant_module, attribute):
    plant = load_plant(f'{user_plant_module}:{attribute}')
    assert plant.name == 'user' and tuple(plant.x0) == (0.1, 0.2, 0.3)


@pytest.mark.parametrize('spec', ['example3', 'nonsense', ':make', 'mod:', 'no_such_module_xyz:P',
                                  'user_plants_for_test:missing',
                                  'user_plants_for_test:NOT_A_PLANT'])
def test_load_plant_rejects_bad_specs_with_value_error(user_plant_module, spec):
    with pytest.raises(ValueError):
        load_plant(spec)
