"""The one-run fast path (Python floats, ``math``) against the numpy path.

A run on floats takes :data:`nftsmc_core.functions.FLOATS`; the same run fed 0-d
arrays takes numpy.  Both must agree to 1e-12 on every published value, sample
after sample, and on the held command of a wild sample.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from nftsmc_core import params as schema
from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_core.plants import example1, example2
from nftsmc_core.sim import rk4_zoh, simulate

PROPERTY = settings(max_examples=200, deadline=None)
CLOSE = {'rtol': 1e-12, 'atol': 1e-12}
PLANTS = {1: example1, 2: example2}

state = st.floats(-5.0, 5.0)
inputs = st.fixed_dictionaries({
    'example': st.sampled_from((1, 2)),
    'law': st.sampled_from(schema.LAWS),
    'derivative_mode': st.sampled_from(schema.DERIVATIVE_MODES),
    'phi': st.sampled_from((0.0, 0.05)),
    'phi_o': st.sampled_from((0.0, 0.02)),
    'x': st.lists(st.tuples(state, state, state), min_size=1, max_size=4),
    'd_hat': st.tuples(st.floats(-3.0, 3.0), st.floats(-50.0, 50.0)),
    't': st.floats(0.0, 20.0),
    'dt': st.floats(1e-4, 1e-2),
    'u': st.floats(-20.0, 20.0),
})


def _params(example, **values):
    return schema.validate({**schema.for_example(example), **values})


def _as_arrays(values):
    return tuple(np.asarray(v) for v in values)


def _controllers(case):
    p = schema.controller_params(_params(case['example'], law=case['law'],
                                         derivative_mode=case['derivative_mode'],
                                         phi=case['phi']))
    plant = PLANTS[case['example']]()
    return Controller(plant, p), Controller(plant, p)


@PROPERTY
@given(inputs)
def test_controller_on_floats_equals_the_numpy_path(case):
    fast, reference = _controllers(case)
    t, dt = case['t'], case['dt']
    for k, x in enumerate(case['x']):
        d_hat_f, d_hat_f_dot = case['d_hat']
        a = fast.step(t + k * dt, x, d_hat_f, d_hat_f_dot, dt)
        b = reference.step(np.asarray(t + k * dt), _as_arrays(x), np.asarray(d_hat_f),
                           np.asarray(d_hat_f_dot), np.asarray(dt))
        assert type(fast.u) is float
        for name in ('u', 'u_dot', 's', 's_dot', 'w', 'sigma', 'saturated', 'held'):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), **CLOSE,
                                       equal_nan=True, err_msg=name)
    np.testing.assert_allclose(fast.v, reference.v, **CLOSE)


@PROPERTY
@given(inputs)
def test_observer_on_floats_equals_the_numpy_path(case):
    p = schema.observer_params(_params(case['example'], phi_o=case['phi_o']))
    plant = PLANTS[case['example']]()
    fast, reference = TSMObserver(plant, p), TSMObserver(plant, p)
    x3 = case['x'][0][2]
    fast.reset(x3)
    reference.reset(np.asarray(x3))
    t, dt = case['t'], case['dt']
    for k, x in enumerate(case['x']):
        a = fast.estimate(t + k * dt, x, dt)
        b = reference.estimate(np.asarray(t + k * dt), _as_arrays(x), np.asarray(dt))
        assert type(a.d_hat) is float and type(b.d_hat) is not float
        for name in ('s_o', 'd_hat', 'd_hat_f', 'd_hat_f_dot'):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), **CLOSE,
                                       err_msg=name)
        fast.update(case['u'])
        reference.update(np.asarray(case['u']))


@PROPERTY
@given(inputs, st.sampled_from((1, 10)))
def test_plant_substeps_on_floats_equal_the_numpy_model(case, substeps):
    plant = PLANTS[case['example']]()
    x = case['x'][0]
    a = rk4_zoh(plant, case['t'], x, case['u'], case['dt'], substeps)
    b = rk4_zoh(plant, np.asarray(case['t']), _as_arrays(x), np.asarray(case['u']),
                case['dt'], substeps)
    assert all(type(v) is float for v in a)
    np.testing.assert_allclose(a, b, **CLOSE)


@pytest.mark.parametrize('wild', [math.nan, math.inf, -math.inf, 1e200, -1e300])
@pytest.mark.parametrize('law', schema.LAWS)
def test_a_wild_sample_ends_as_the_numpy_paths_held_command_and_the_run_stays_on_floats(
        wild, law):
    fast, reference = _controllers({'example': 1, 'law': law, 'derivative_mode': 'delayed',
                                    'phi': 0.05})
    good = (0.1, -0.2, 0.3)
    for x in (good, (wild, 0.0, 0.1), good):
        a = fast.step(0.5, x, 0.2, 0.1, 1e-3)
        b = reference.step(np.asarray(0.5), _as_arrays(x), np.asarray(0.2), np.asarray(0.1),
                           np.asarray(1e-3))
        for name in ('u', 'u_dot', 'held'):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), **CLOSE,
                                       equal_nan=True, err_msg=name)
        assert type(fast.u) is float and math.isfinite(fast.u)


def test_a_plant_sample_beyond_the_floats_is_the_numpy_models():
    # math.sin(inf) raises where numpy returns NaN: the sample falls back, the run stays floats
    plant = example1()
    a = rk4_zoh(plant, 1.0, (1e200, 1e200, 0.0), 0.0, 1e-3, 10)
    with np.errstate(all='ignore'):
        b = rk4_zoh(plant, np.asarray(1.0), _as_arrays((1e200, 1e200, 0.0)), np.asarray(0.0),
                    1e-3, 10)
    assert all(type(v) is float for v in a)
    np.testing.assert_array_equal(a, np.asarray(b, dtype=float))


@pytest.mark.parametrize('example', (1, 2))
def test_a_single_simulation_on_floats_equals_one_run_of_a_batch(example):
    p = _params(example)
    plant = PLANTS[example]()
    single = simulate(plant, p, duration=2.0)
    batch = simulate(plant, p, duration=2.0,
                     x0=np.array(plant.x0, dtype=float).reshape(3, 1))
    for name in ('x1', 'x2', 'x3', 'u', 'd_hat_f'):
        np.testing.assert_allclose(single[name], batch[name][:, 0], rtol=1e-9, atol=1e-9,
                                   err_msg=name)
