"""The compiled batch kernel against the numpy batch path of ``simulate``: the same
samples to 1e-9 on both examples, every law and derivative mode, the shipped parameter
files and drawn gains; the tuner's figures as the numpy path computes them; a plant
without a compiled form on the numpy path; bad input refused."""
from dataclasses import replace
import math
import pathlib

from hypothesis import HealthCheck, given, settings, strategies as st
import numpy as np
import pytest
import yaml

from nftsmc_core import params as schema
from nftsmc_core.kernel import simulate_batch, simulate_candidates
from nftsmc_core.plants import example1, example2
from nftsmc_core.sim import SIGNALS, simulate

EXAMPLES = {1: example1, 2: example2}
CONFIG = pathlib.Path(__file__).resolve().parents[2] / 'src' / 'nftsmc_bringup' / 'config'


def batch(example, runs=6, seed=0, spread=0.5):
    rng = np.random.default_rng(seed)
    x0 = np.asarray(EXAMPLES[example]().x0)[:, None] + rng.uniform(-spread, spread, (3, runs))
    return EXAMPLES[example](phase=rng.uniform(0.0, 2 * np.pi, runs)), x0


def assert_same_samples(plant, params, x0, duration):
    result = simulate_batch(plant, params, duration, x0, record=SIGNALS)
    assert result.compiled
    with np.errstate(all='ignore'):
        reference = simulate(plant, params, duration=duration, x0=x0)
    for name in SIGNALS:
        np.testing.assert_allclose(np.asarray(result.trace[name], dtype=float),
                                   np.asarray(reference[name], dtype=float),
                                   rtol=1e-9, atol=1e-9, err_msg=name)
    np.testing.assert_array_equal(result.trace.t, reference.t)
    return result


@pytest.mark.parametrize('example', (1, 2))
@pytest.mark.parametrize('law', schema.LAWS)
@pytest.mark.parametrize('mode', ('analytic', 'delayed'))
def test_every_law_and_mode_equals_the_numpy_batch(example, law, mode):
    params = schema.validate({**schema.for_example(example), 'law': law,
                              'derivative_mode': mode})
    plant, x0 = batch(example, runs=3)
    assert_same_samples(plant, params, x0, 1.0)


@pytest.mark.parametrize('example', (1, 2))
def test_the_shipped_parameter_files_through_the_transient(example):
    document = yaml.safe_load((CONFIG / f'example{example}.yaml').read_text())
    values = {}
    for node in document.values():
        values.update(node['ros__parameters'])
    params = schema.validate(values)
    plant, x0 = batch(example, runs=3, seed=example)
    assert_same_samples(plant, params, x0, 2.0)


def test_saturation_and_a_smoothed_switch_equal_the_numpy_batch():
    params = schema.validate({**schema.for_example(1), 'u_max': 2.0, 'phi': 0.05,
                              'phi_o': 0.02, 'use_observer': True})
    plant, x0 = batch(1, runs=4, seed=3)
    result = assert_same_samples(plant, params, x0, 1.5)
    assert result.saturated.any()                # the case is exercised


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(example=st.sampled_from((1, 2)), law=st.sampled_from(schema.LAWS),
       kappa=st.floats(0.2, 5.0), gamma=st.floats(0.5, 8.0), eta=st.floats(0.55, 0.95),
       lam=st.floats(2.0, 20.0), k=st.floats(0.5, 5.0), beta=st.floats(0.5, 3.0),
       seed=st.integers(0, 2 ** 16), spread=st.floats(0.0, 1.5))
def test_drawn_gains_and_initial_states_equal_the_numpy_batch(example, law, kappa, gamma, eta,
                                                              lam, k, beta, seed, spread):
    params = schema.validate({**schema.for_example(example), 'law': law, 'kappa': kappa,
                              'gamma': gamma, 'eta': eta, 'lambda': lam, 'k': k,
                              'beta': beta})
    plant, x0 = batch(example, runs=2, seed=seed, spread=spread)
    assert_same_samples(plant, params, x0, 0.3)


def test_the_tuners_figures_are_the_numpy_paths():
    params = schema.validate({**schema.for_example(1), 'u_max': 3.0})
    plant, x0 = batch(1, runs=6, seed=5)
    compiled = simulate_batch(plant, params, 3.0, x0)
    numpy_path = simulate_batch(replace(plant, compiled=None), params, 3.0, x0)
    assert compiled.compiled and not numpy_path.compiled and compiled.trace is None
    np.testing.assert_allclose(compiled.settle, numpy_path.settle, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.peak_u, numpy_path.peak_u, rtol=1e-12)
    np.testing.assert_allclose(compiled.variation, numpy_path.variation, rtol=1e-9)
    np.testing.assert_array_equal(compiled.saturated, numpy_path.saturated)
    assert compiled.saturated.any() and not compiled.saturated.all()
    np.testing.assert_allclose(compiled.tracking_rms, numpy_path.tracking_rms, rtol=1e-9)


def test_the_tracking_figure_is_the_numpy_paths_and_the_second_halfs_rms_of_e1():
    params = schema.validate({**schema.for_example(1), 'reference': 'sine',
                              'reference_amplitude': 0.5})
    plant, x0 = batch(1, runs=3, seed=2)
    compiled = simulate_batch(plant, params, 2.0, x0, record=('e1',))
    numpy_path = simulate_batch(replace(plant, compiled=None), params, 2.0, x0)
    np.testing.assert_allclose(compiled.tracking_rms, numpy_path.tracking_rms, rtol=1e-9)
    e1 = compiled.trace['e1'][compiled.trace.t.size // 2:]
    np.testing.assert_allclose(compiled.tracking_rms, np.sqrt(np.mean(e1 ** 2, axis=0)),
                               rtol=1e-9)


def test_a_run_that_does_not_settle_is_nan_and_one_settled_from_the_start_is_zero():
    params = schema.for_example(1)
    plant, _ = batch(1, runs=2)
    x0 = np.array([[0.0, 5.0], [0.0, 0.0], [0.0, 0.0]])
    result = simulate_batch(plant, params, 0.2, x0)
    reference = simulate_batch(replace(plant, compiled=None), params, 0.2, x0)
    assert np.isnan(result.settle[1]) and np.isnan(reference.settle[1])
    assert result.settle[0] == reference.settle[0]


def test_the_uncertain_plant_of_the_tuner_runs_compiled_with_its_own_d():
    from nftsmc_tuning.uncertainty import UncertaintySet, draw_batch, perturbed_plant
    drawn = draw_batch(UncertaintySet(), 4, 7, example1().x0)
    plant = perturbed_plant(example1, drawn)
    assert plant.compiled is not None and np.any(plant.compiled.delta_f != 0)
    assert_same_samples(plant, schema.for_example(1), drawn.x0, 1.0)


@pytest.mark.parametrize('x0, duration, record, reason', [
    (np.zeros(3), 1.0, (), 'shape'),
    (np.zeros((3, 2)), 0.0, (), 'duration'),
    (np.zeros((3, 2)), 1.0, ('x9',), 'not signals'),
    (np.zeros((3, 5)), 1.0, (), 'coefficients for 6 runs'),
])
def test_bad_input_is_refused_with_the_reason(x0, duration, record, reason):
    plant, _ = batch(1, runs=6)
    with pytest.raises(ValueError, match=reason):
        simulate_batch(plant, schema.for_example(1), duration, x0, record)


def test_several_parameter_sets_in_one_call_equal_each_alone():
    plant, x0 = batch(2, runs=4, seed=11)
    sets = [schema.validate({**schema.for_example(2), 'kappa': kappa, 'eta': eta})
            for kappa, eta in ((1.0, 0.6), (3.0, 0.9), (0.2, 0.55))]
    together = simulate_candidates(plant, sets, 2.0, x0)
    for params, result in zip(sets, together):
        alone = simulate_batch(plant, params, 2.0, x0)
        for name in ('settle', 'peak_u', 'variation', 'saturated', 'tracking_rms'):
            np.testing.assert_array_equal(getattr(result, name), getattr(alone, name))
    assert len({float(np.sum(r.variation)) for r in together}) == 3


def test_sets_of_another_law_are_not_mixed_into_one_call():
    plant, x0 = batch(1, runs=3)
    sets = [schema.for_example(1), schema.validate({**schema.for_example(1), 'law': 'smc'})]
    together = simulate_candidates(plant, sets, 1.0, x0)
    for params, result in zip(sets, together):
        np.testing.assert_array_equal(result.variation,
                                      simulate_batch(plant, params, 1.0, x0).variation)


def _user_plant():
    """A plant of a user's own, with a compiled form whose functions are closures (no
    module name to import them by: the kernel compiles them in memory)."""
    from nftsmc_core.kernel import jit
    from nftsmc_core.plants import CompiledModel, Plant

    gain = 2.0

    @jit
    def f(t, x1, x2, x3, c, tt):
        return -x3 - gain * x2 - x1

    @jit
    def b(t, x1, x2, x3, c, tt):
        return 1.5 + 0.5 * math.cos(x1)

    @jit
    def grad_f(t, x1, x2, x3, c, tt):
        return -1.0, -gain, -1.0, 0.0

    @jit
    def grad_b(t, x1, x2, x3, c, tt):
        return -0.5 * math.sin(x1), 0.0, 0.0, 0.0

    @jit
    def d(t, x1, x2, x3, u, c, tt):
        return c[0] * math.sin(3.0 * t)

    def f_np(t, x):
        return -x[2] - gain * x[1] - x[0]

    def b_np(t, x):
        return 1.5 + 0.5 * np.cos(x[0])

    def grad_f_np(t, x):
        ones = np.ones_like(np.asarray(x[0], dtype=float))
        return -1.0 * ones, -gain * ones, -1.0 * ones, 0.0 * ones

    def grad_b_np(t, x):
        zero = np.zeros_like(np.asarray(x[0], dtype=float))
        return -0.5 * np.sin(x[0]), zero, zero, zero

    amplitude = np.array([0.2, 0.5, 0.8])

    def d_np(t, x, u):
        return amplitude * np.sin(3.0 * t)

    return Plant('user', f_np, b_np, d_np, (0.5, 0.0, -0.5), grad_f_np, grad_b_np,
                 compiled=CompiledModel((f, b, grad_f, grad_b, d), amplitude[:, None]))


def test_a_user_plants_compiled_form_without_time_terms_equals_its_numpy_model():
    plant = _user_plant()
    params = schema.validate({**schema.for_example(1), 'x0': list(plant.x0)})
    x0 = np.array([[0.5, -0.3, 1.0], [0.0, 0.4, -0.2], [-0.5, 0.1, 0.3]])
    assert_same_samples(plant, params, x0, 1.0)


def test_a_second_process_loads_the_compiled_loop_from_the_disk_cache(tmp_path):
    import os
    import subprocess
    import sys
    script = (
        'import numpy as np\n'
        'from nftsmc_core import params, kernel\n'
        'from nftsmc_core.plants import example2\n'
        'from nftsmc_core.compiled_examples import EXAMPLE2\n'
        'kernel.simulate_batch(example2(np.zeros(1)), params.for_example(2), 0.01,\n'
        '                      np.array([[0.5], [1.0], [1.0]]))\n'
        'run, table = kernel.kernel_for(EXAMPLE2)\n'
        'print(len(run.stats.cache_hits), len(run.stats.cache_misses))\n')
    env = {**os.environ, 'NFTSMC_KERNEL_CACHE': str(tmp_path),
           'PYTHONPATH': os.pathsep.join(sys.path)}     # this process's packages
    runs = [subprocess.run([sys.executable, '-c', script], env=env, capture_output=True,
                           text=True, timeout=300, check=True).stdout.split()
            for _ in range(2)]
    assert runs == [['0', '1'], ['1', '0']]       # compiled once, then read from the disk
    assert len(list(tmp_path.glob('nftsmc_kernel_*.py'))) == 1


@pytest.mark.parametrize('law', schema.LAWS)
@pytest.mark.parametrize('reference', ('sine', 'step'))
def test_every_law_tracks_as_the_numpy_batch(law, reference):
    params = schema.validate({**schema.for_example(1), 'law': law, 'reference': reference,
                              'reference_amplitude': 0.5, 'reference_offset': 0.1})
    plant, x0 = batch(1, runs=3)
    result = assert_same_samples(plant, params, x0, 1.0)
    assert np.ptp(result.trace['r']) > 0.01      # it tracked something that moves
