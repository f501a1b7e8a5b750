"""The controller's reference (nftsmc_controller.tracking.Tracking), in samples without
rclpy: a setpoint or a change applies from the next sample, at that sample's model time, as
the offline simulator applies them; a new run starts the reference again."""
import pytest

from nftsmc_controller.tracking import Tracking
from nftsmc_core import params as schema
from nftsmc_core.reference import SetpointFilter, make_reference

PERIOD = 0.002


def values(**overrides):
    return schema.validate({**schema.for_example(1), **overrides}, node=None)


def test_without_a_reference_nothing_is_tracked():
    tracking = Tracking(values())
    assert tracking.at(0.0) is None and tracking.level is None
    assert tracking.take(0.5, 1e6)           # kept, for when the topic is chosen
    assert tracking.at(PERIOD) is None


def test_a_setpoint_applies_at_the_next_sample_at_its_model_time():
    tracking = Tracking(values(reference='topic'))
    for k in range(5):
        assert tracking.at(k * PERIOD) == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert tracking.take(0.5, 1e6)
    expected = SetpointFilter(0.5, 0.0)
    expected.set(5 * PERIOD, 0.5)
    assert tracking.at(5 * PERIOD) == expected.at(5 * PERIOD)
    assert tracking.at(9 * PERIOD) == expected.at(9 * PERIOD)
    assert tracking.level == 0.5 and tracking.setpoint == 0.5


def test_a_change_of_the_parameters_applies_at_the_next_sample():
    tracking = Tracking(values(reference='sine'))
    first = tracking.at(0.1)
    tracking.configure(values(reference='sine', reference_amplitude=1.0))
    assert tracking.reference.amplitude == 0.5          # not before the next sample
    assert tracking.at(0.1) == pytest.approx(tuple(2 * v for v in first))
    tracking.configure(values(reference='none'))
    assert tracking.at(0.2) is None


def test_a_change_of_something_else_leaves_the_reference_alone():
    tracking = Tracking(values(reference='step'))
    reference = tracking.reference
    tracking.configure(values(reference='step', kappa=2.0))
    tracking.at(0.3)
    assert tracking.reference is reference


def test_a_new_run_starts_the_reference_again_with_the_setpoint_in_force():
    tracking = Tracking(values(reference='topic'))
    tracking.at(0.0)
    assert tracking.take(0.8, 1e6)
    tracking.at(PERIOD)
    tracking.restart()
    again = make_reference(values(reference='topic'), 0.0, 0.8)
    assert tracking.at(0.0) == again.at(0.0) and tracking.at(0.4) == again.at(0.4)


def test_a_setpoint_not_finite_or_beyond_the_limit_is_refused_and_changes_nothing():
    tracking = Tracking(values(reference='topic'))
    for bad in (float('nan'), float('inf'), 2e6):
        assert not tracking.take(bad, 1e6)
    assert tracking.at(0.0) == (0.0, 0.0, 0.0, 0.0, 0.0) and tracking.setpoint is None
