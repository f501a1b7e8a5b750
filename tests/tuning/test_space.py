"""The search space and the uncertainty set: bounds, their errors, the perturbed plant."""
import numpy as np
import pytest

from nftsmc_core.params import EXAMPLE_PARAMS, SCHEMA, for_example
from nftsmc_core.plants import example1
from nftsmc_tuning import TuningError
from nftsmc_tuning.space import DEFAULT_BOUNDS, DEFAULT_GAINS, SearchSpace, parse_bound
from nftsmc_tuning.uncertainty import (UncertaintySet, draw_batch, perturbed_plant,
                                       plant_factory)

SPECS = {spec.name: spec for spec in SCHEMA}


@pytest.mark.parametrize('name', sorted(DEFAULT_BOUNDS))
def test_default_bounds_lie_in_the_schemas_range(name):
    bound = DEFAULT_BOUNDS[name]
    assert bound.low < bound.high
    assert SPECS[name].check(bound.low) is None and SPECS[name].check(bound.high) is None


@pytest.mark.parametrize('example', sorted(EXAMPLE_PARAMS))
def test_default_bounds_hold_the_papers_gains(example):
    for name in DEFAULT_GAINS:
        bound = DEFAULT_BOUNDS[name]
        assert bound.low <= for_example(example)[name] <= bound.high, name


def test_a_bound_overrides_the_default_and_adds_its_gain():
    space = SearchSpace.build(('kappa',), ['kappa=0.2:5', 'phi=0:0.5'])
    assert space.names == ('kappa', 'phi')
    assert (space.bound('kappa').low, space.bound('kappa').high) == (0.2, 5.0)
    assert not space.bound('phi').log            # a range from 0 is searched linearly


@pytest.mark.parametrize('text, message', [
    ('kappa=5:1', 'LOW < HIGH'),
    ('kappa=2:2', 'LOW < HIGH'),
    ('eta=0.3:0.9', 'outside'),
    ('kappa=-1:2', 'outside'),
    ('kapa=1:2', "unknown parameter 'kapa'"),
    ('u_max=1:200', 'not a tunable gain'),
    ('kappa=a:b', 'must be numbers'),
    ('kappa=1', 'NAME=LOW:HIGH'),
    ('kappa=nan:2', 'LOW < HIGH'),
])
def test_a_bad_bound_is_one_clear_error(text, message):
    with pytest.raises(TuningError, match=message) as caught:
        parse_bound(text)
    assert '\n' not in str(caught.value)


def test_a_gain_bounded_twice_is_an_error_not_the_last_one_silently():
    with pytest.raises(TuningError, match='--bound kappa given twice'):
        SearchSpace.build(bounds=('kappa=0.5:2', 'kappa=1:3'))


def test_a_batch_is_the_same_for_the_same_seed_and_inside_the_set():
    uncertainty = UncertaintySet(x0_spread=0.5, f_scale=0.2, b_scale=0.1)
    first, again = (draw_batch(uncertainty, 50, 7, (-1.0, 1.5, 1.0)) for _ in range(2))
    np.testing.assert_array_equal(first.x0, again.x0)
    assert np.all(np.abs(first.x0 - np.array([[-1.0], [1.5], [1.0]])) <= 0.5)
    assert np.all(np.abs(first.delta_f) <= 0.2) and np.all(np.abs(first.delta_b) <= 0.1)
    assert np.all((first.phase >= 0) & (first.phase < 2 * np.pi))
    assert not np.array_equal(first.x0, draw_batch(uncertainty, 50, 8, (-1, 1.5, 1)).x0)


def test_the_true_plant_has_scaled_f_and_b_in_its_lumped_disturbance():
    factory, takes_phase = plant_factory('example1')
    assert takes_phase
    batch = draw_batch(UncertaintySet(), 5, 0, example1().x0)
    plant = perturbed_plant(factory, batch)
    nominal = factory(batch.phase)
    t, x, u = 0.7, tuple(batch.x0), np.linspace(-3, 3, 5)
    # observer and controller see the nominal f, b; the simulator the true ones
    np.testing.assert_allclose(plant.f(t, x), nominal.f(t, x))
    np.testing.assert_allclose(plant.acceleration(t, x, u),
                               (1 + batch.delta_f) * nominal.f(t, x)
                               + (1 + batch.delta_b) * nominal.b(t, x) * u + nominal.d(t, x, u))
    assert plant.scalar is None


def test_an_uncertainty_of_b_of_100_percent_or_more_is_refused():
    with pytest.raises(TuningError, match='below 1'):
        UncertaintySet(b_scale=1.0)
