"""Tracking a reference (docs/theory.md §9): the references' derivatives and continuity,
the offline loop's tracking error on the issue's references, setpoints and live changes
replayed, and regulation untouched."""
import math

import numpy as np
import pytest

from nftsmc_core import params as schema
from nftsmc_core.metrics import compute_metrics
from nftsmc_core.plants import example1, example2
from nftsmc_core.reference import SetpointFilter, Sine, make_reference, reconfigure
from nftsmc_core.sim import simulate


def numeric_derivatives(reference, t, h=1e-5):
    ahead, behind = reference.at(t + h), reference.at(t - h)
    return [(ahead[i] - behind[i]) / (2 * h) for i in range(4)]


@pytest.mark.parametrize('reference', (Sine(0.5, 0.2, 0.1), Sine(2.0, 1.5, -1.0)))
@pytest.mark.parametrize('t', (0.3, 1.7, 4.2))
def test_a_sine_carries_its_four_derivatives(reference, t):
    exact = reference.at(t)
    assert exact[0] == pytest.approx(reference.offset + reference.amplitude
                                     * math.sin(2 * math.pi * reference.frequency * t))
    np.testing.assert_allclose(numeric_derivatives(reference, t), exact[1:], rtol=1e-6,
                               atol=1e-6)


def test_a_step_through_the_filter_is_the_closed_form_with_four_derivatives():
    step = make_reference({'reference': 'step', 'reference_amplitude': 1.0,
                           'reference_frequency': 0.0, 'reference_offset': 0.25,
                           'reference_time_constant': 0.5})
    for t in (0.0, 0.2, 1.0, 3.5):
        at = 2.0 * t
        closed = 0.25 + 1.0 - math.exp(-at) * (1 + at + at * at / 2 + at ** 3 / 6)
        assert step.at(t)[0] == pytest.approx(closed, abs=1e-15)
    np.testing.assert_allclose(numeric_derivatives(step, 0.8), step.at(0.8)[1:], rtol=1e-6,
                               atol=1e-6)
    # from rest: r, r', r'', r''' start at 0, r'''' at a⁴ × the step
    assert step.at(0.0) == pytest.approx((0.25, 0.0, 0.0, 0.0, 16.0))


def test_a_setpoint_steps_only_the_fourth_derivative():
    setpoints = SetpointFilter(0.5, 0.0)
    setpoints.set(0.0, 1.0)
    before = setpoints.at(1.3)
    setpoints.set(1.3, -1.0)
    after = setpoints.at(1.3)
    assert after[:4] == pytest.approx(before[:4], abs=1e-14)
    assert after[4] - before[4] == pytest.approx(2.0 ** 4 * (-1.0 - 1.0))
    assert setpoints.at(40.0)[0] == pytest.approx(-1.0, abs=1e-12)   # it gets there


def test_a_new_time_constant_keeps_r_continuous():
    values = {'reference': 'step', 'reference_amplitude': 1.0, 'reference_frequency': 0.0,
              'reference_offset': 0.0, 'reference_time_constant': 0.5}
    step = make_reference(values)
    before = step.at(0.7)
    retimed = reconfigure(step, {**values, 'reference_time_constant': 0.2}, 0.7)
    assert retimed is step
    assert retimed.at(0.7)[:4] == pytest.approx(before[:4], abs=1e-12)
    assert retimed.at(0.7)[4] != pytest.approx(before[4])      # only r'''' steps
    assert isinstance(reconfigure(step, {**values, 'reference': 'sine'}, 0.7), Sine)
    assert reconfigure(step, {**values, 'reference': 'none'}, 0.7) is None


def tracking_run(example, duration=10.0, **overrides):
    params = schema.validate({**schema.for_example(example), **overrides})
    plant = example1() if example == 1 else example2()
    return simulate(plant, params, duration=duration)


def test_example_1_tracks_the_sine_of_the_issue():
    trace = tracking_run(1, reference='sine', reference_amplitude=0.5,
                         reference_frequency=0.2)
    after = trace.t >= 6.0
    assert np.max(np.abs(trace['x1'] - trace['r'])[after]) <= 5e-3
    np.testing.assert_allclose(trace['e1'], trace['x1'] - trace['r'])
    assert np.max(np.abs(trace['u'])) < 3.0
    metrics = compute_metrics(trace)
    assert metrics['settle_time'] is not None and metrics['tracking_error_max'] <= 1e-2


def test_example_1_tracks_the_filtered_step_of_the_issue():
    trace = tracking_run(1, reference='step', reference_amplitude=1.0,
                         reference_time_constant=0.5)
    after = trace.t >= 7.0
    assert np.max(np.abs(trace['x1'] - trace['r'])[after]) <= 5e-3
    assert trace['r'][-1] == pytest.approx(1.0, abs=1e-5)     # e^(-20) (1 + ... + 20³/6)


@pytest.mark.parametrize('law', schema.LAWS)
@pytest.mark.parametrize('reference', ('sine', 'step'))
def test_every_law_tracks(law, reference):
    trace = tracking_run(1, law=law, reference=reference, reference_amplitude=0.5)
    assert np.max(np.abs(trace['e1'])[trace.t >= 8.0]) <= 5e-3, law
    assert np.ptp(trace['r']) > 0.49      # the step is within 2e-6 of its level at 10 s


def test_example_2_tracks_a_sine():
    trace = tracking_run(2, reference='sine', reference_amplitude=0.3,
                         reference_frequency=0.5)
    assert np.max(np.abs(trace['e1'])[trace.t >= 7.0]) <= 5e-3


def test_setpoints_replayed_offline_are_tracked():
    params = schema.validate({**schema.for_example(1), 'reference': 'topic'})
    trace = simulate(example1(), params, duration=13.0, setpoints={2000: 0.5, 8000: -0.3})
    t, e1 = trace.t, trace['e1']
    assert np.all(trace['r'][:2000] == 0.0)                 # the offset until the first
    # within 1e-2 of each setpoint 5 s after it (τ = 0.5 s: the filter has 1 % left)
    assert np.max(np.abs(trace['x1'] - 0.5)[(t >= 7.0) & (t < 8.0)]) < 1e-2
    assert np.max(np.abs(trace['x1'] + 0.3)[t >= 13.0]) < 1e-2
    # u does not jump at a setpoint: at its sample u is within 1e-2 of the u without it
    # (only r'''' steps there, by a⁴ ΔL, and u moves by Ts times that over b)
    without = simulate(example1(), params, duration=2.5)
    assert abs(trace['u'][2000] - without['u'][2000]) < 1e-2
    np.testing.assert_array_equal(trace['u'][:2000], without['u'][:2000])
    assert np.all(np.isfinite(e1))


def test_a_live_change_of_the_amplitude_takes_effect_at_its_sample():
    base = {**schema.for_example(1), 'reference': 'sine', 'reference_amplitude': 0.5}
    plant = example1()
    changed = simulate(plant, schema.validate(base), duration=4.0,
                       schedule={2000: {'reference_amplitude': 0.2}})
    plain = simulate(plant, schema.validate(base), duration=4.0)
    np.testing.assert_array_equal(changed['u'][:2000], plain['u'][:2000])
    assert changed['r'][2000] == pytest.approx(0.2 * math.sin(2 * math.pi * 0.2 * 2.0))


def test_regulation_is_the_reference_zero():
    regulated = tracking_run(1, duration=3.0)
    assert np.all(regulated['r'] == 0.0)
    np.testing.assert_array_equal(regulated['e1'], regulated['x1'])
    # the filtered topic reference with no setpoint holds r = 0: the error system's code
    # gives the regulator's samples to rounding
    held = tracking_run(1, duration=3.0, reference='topic')
    np.testing.assert_allclose(held['u'], regulated['u'], rtol=0, atol=1e-12)
